#include "beeloop/sensors/firefly_model.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <string>
#include <vector>

namespace beeloop::sensors {
namespace {

using ::testing::AllOf;
using ::testing::HasSubstr;
using ::testing::ThrowsMessage;

// A LUT whose response is known in closed form: r + g/256 codes (capped at 255).
std::shared_ptr<const IntensityLut> AnalyticLut() {
  static const std::shared_ptr<const IntensityLut> lut = [] {
    std::vector<std::uint16_t> table(IntensityLut::kEntryCount);
    for (std::size_t i = 0; i < table.size(); ++i) {
      const std::size_t r = i >> 16, g = (i >> 8) & 0xFF;
      table[i] =
          static_cast<std::uint16_t>(std::min<std::size_t>(r * 256 + g, IntensityLut::kMaxRaw));
    }
    return std::make_shared<const IntensityLut>(std::move(table), 0, "analytic r + g/256");
  }();
  return lut;
}

FireflyConfig Square(int resolution_px, int bin_rows = 1, int bin_cols = 1) {
  FireflyConfig c;
  c.square_resolution_px = resolution_px;
  c.bin_rows = bin_rows;
  c.bin_cols = bin_cols;
  return c;
}

// Sets pixel (x, y) so that the analytic LUT reads `response_units`/256 codes.
void SetResponse(Image* rgb, int x, int y, int response_units) {
  rgb->at(x, y, 0) = static_cast<std::uint8_t>(response_units / 256);
  rgb->at(x, y, 1) = static_cast<std::uint8_t>(response_units % 256);
  rgb->at(x, y, 2) = 0;
}

TEST(FireflyModel, TwoByTwoBinningAveragesSubCodeResponses) {
  FireflyModel model(AnalyticLut(), Square(4, 2, 2));
  Image rgb(4, 4, 3), out;
  // Top-left superpixel: 10.625, 10.625, 10.125, 10.125 -> mean 10.375 -> 10.
  // (Rounding each pixel to whole codes first would give 11, 11, 10, 10 -> 10.5 -> 11.)
  SetResponse(&rgb, 0, 0, 10 * 256 + 160);
  SetResponse(&rgb, 1, 0, 10 * 256 + 160);
  SetResponse(&rgb, 0, 1, 10 * 256 + 32);
  SetResponse(&rgb, 1, 1, 10 * 256 + 32);
  // Top-right: 20, 21, 22, 23 -> 21.5 -> 22 (half up).
  SetResponse(&rgb, 2, 0, 20 * 256);
  SetResponse(&rgb, 3, 0, 21 * 256);
  SetResponse(&rgb, 2, 1, 22 * 256);
  SetResponse(&rgb, 3, 1, 23 * 256);
  // Bottom-left: 100 x 3 and 101.99 -> 100.4975 -> 100.
  SetResponse(&rgb, 0, 2, 100 * 256);
  SetResponse(&rgb, 1, 2, 100 * 256);
  SetResponse(&rgb, 0, 3, 100 * 256);
  SetResponse(&rgb, 1, 3, 101 * 256 + 253);
  // Bottom-right: 255 everywhere.
  for (int y = 2; y < 4; ++y) {
    for (int x = 2; x < 4; ++x) SetResponse(&rgb, x, y, 255 * 256);
  }
  model.Process(rgb, &out);
  ASSERT_EQ(out.width(), 2);
  ASSERT_EQ(out.height(), 2);
  ASSERT_EQ(out.channels(), 1);
  EXPECT_EQ(out.at(0, 0), 10);
  EXPECT_EQ(out.at(1, 0), 22);
  EXPECT_EQ(out.at(0, 1), 100);
  EXPECT_EQ(out.at(1, 1), 255);
}

TEST(FireflyModel, FourByEightBinningMatchesClosedForm) {
  // bin_rows M = 4, bin_cols N = 8 on a 16 x 16 array -> 4 rows x 2 columns.
  FireflyModel model(AnalyticLut(), Square(16, 4, 8));
  EXPECT_EQ(model.output_width_px(), 2);
  EXPECT_EQ(model.output_height_px(), 4);
  Image rgb(16, 16, 3), out;
  for (int y = 0; y < 16; ++y) {
    for (int x = 0; x < 16; ++x) SetResponse(&rgb, x, y, (x + 10 * y) * 256);
  }
  model.Process(rgb, &out);
  // Mean of x + 10 y over columns 8 ox..8 ox+7 and rows 4 oy..4 oy+3:
  // (8 ox + 3.5) + 10 (4 oy + 1.5) = 8 ox + 40 oy + 18.5 -> rounds half up.
  for (int oy = 0; oy < 4; ++oy) {
    for (int ox = 0; ox < 2; ++ox) EXPECT_EQ(out.at(ox, oy), 8 * ox + 40 * oy + 19);
  }
}

// The noisy path (any noise configured) bins the same superpixels as the
// exact one: with more rows than columns, a superpixel's rows step by
// bin_rows, its columns by bin_cols.
TEST(FireflyModel, NoisyPathBinsFourByTwoToTheClosedForm) {
  FireflyConfig config = Square(16, 4, 2);
  config.temporal_noise_sigma_codes = 1e-6;  // selects the noisy path, moves nothing
  FireflyModel model(AnalyticLut(), config);
  ASSERT_EQ(model.output_width_px(), 8);
  ASSERT_EQ(model.output_height_px(), 4);
  Image rgb(16, 16, 3), out;
  for (int y = 0; y < 16; ++y) {
    for (int x = 0; x < 16; ++x) SetResponse(&rgb, x, y, (x + 10 * y) * 256 + 64);
  }
  model.Process(rgb, &out);
  // Mean of x + 10 y + 1/4 over columns 2 ox, 2 ox + 1 and rows 4 oy..4 oy + 3:
  // 2 ox + 40 oy + 15.75 -> 2 ox + 40 oy + 16.
  for (int oy = 0; oy < 4; ++oy) {
    for (int ox = 0; ox < 8; ++ox)
      EXPECT_EQ(out.at(ox, oy), 2 * ox + 40 * oy + 16) << ox << ", " << oy;
  }
}

TEST(FireflyModel, AdcRoundsHalfUpWithoutBinning) {
  FireflyModel model(AnalyticLut(), Square(kMinSquareResolutionPx));
  Image rgb(4, 4, 3), out;
  for (int y = 0; y < 4; ++y) {
    for (int x = 0; x < 4; ++x) SetResponse(&rgb, x, y, 0);
  }
  SetResponse(&rgb, 0, 0, 10 * 256 + 128);  // 10.5 -> 11
  SetResponse(&rgb, 1, 0, 10 * 256 + 127);  // 10.496 -> 10
  SetResponse(&rgb, 0, 1, 0);
  SetResponse(&rgb, 1, 1, 254 * 256 + 200);  // 254.78 -> 255
  model.Process(rgb, &out);
  EXPECT_EQ(out.at(0, 0), 11);
  EXPECT_EQ(out.at(1, 0), 10);
  EXPECT_EQ(out.at(0, 1), 0);
  EXPECT_EQ(out.at(1, 1), 255);
}

// The response before the ADC is the closed form itself, in every path:
// unbinned (the LUT's 1/256 codes), binned (the superpixel mean) and noisy
// (the mean, clipped at the rails like the ADC, not rounded).
TEST(FireflyModel, ResponseIsTheValueTheAdcRounds) {
  {
    FireflyModel model(AnalyticLut(), Square(kMinSquareResolutionPx));
    Image rgb(4, 4, 3), out;
    for (int y = 0; y < 4; ++y) {
      for (int x = 0; x < 4; ++x) SetResponse(&rgb, x, y, (x + 4 * y) * 300 + 77);
    }
    std::vector<float> response;
    model.Process(rgb, &out, &response);
    ASSERT_EQ(response.size(), 16U);
    for (int i = 0; i < 16; ++i) {
      EXPECT_EQ(response[i], (i * 300 + 77) / 256.0F);
      EXPECT_EQ(out.data()[i], static_cast<int>(std::floor(response[i] + 0.5F)));
    }
  }
  {
    FireflyModel model(AnalyticLut(), Square(16, 4, 8));
    Image rgb(16, 16, 3), out;
    for (int y = 0; y < 16; ++y) {
      for (int x = 0; x < 16; ++x) SetResponse(&rgb, x, y, (x + 10 * y) * 256 + 64);
    }
    std::vector<float> response;
    model.Process(rgb, &out, &response);
    ASSERT_EQ(response.size(), 8U);
    // 8 ox + 40 oy + 18.5 + 1/4 (the closed form above, plus 64/256).
    for (int oy = 0; oy < 4; ++oy) {
      for (int ox = 0; ox < 2; ++ox) {
        EXPECT_FLOAT_EQ(response[static_cast<std::size_t>(oy) * 2 + ox], 8 * ox + 40 * oy + 18.75F);
      }
    }
  }
  {
    FireflyConfig config = Square(32);
    config.fpn_offset_sigma_codes = 20.0;  // pushes pixels past both rails
    config.noise_seed = 3;
    FireflyModel model(AnalyticLut(), config);
    Image rgb(32, 32, 3), out;
    for (int y = 0; y < 32; ++y) {
      for (int x = 0; x < 32; ++x) SetResponse(&rgb, x, y, (x < 16 ? 5 : 250) * 256 + 40);
    }
    std::vector<float> response;
    model.Process(rgb, &out, &response);
    int fractional = 0, inside = 0, at_zero = 0, at_top = 0;
    for (std::size_t i = 0; i < response.size(); ++i) {
      const float v = response[i];
      EXPECT_GE(v, 0.0F);
      EXPECT_LE(v, 255.0F);
      const double codes = ((i % 32 < 16 ? 5 : 250) * 256 + 40) / 256.0;
      EXPECT_EQ(v, static_cast<float>(std::clamp(codes + model.fpn_offset_codes()[i], 0.0, 255.0)))
          << i;
      EXPECT_LE(std::abs(v - out.data()[i]), 0.5F + 1e-4F) << i;
      fractional += v != std::floor(v) ? 1 : 0;
      inside += v > 0.0F && v < 255.0F ? 1 : 0;
      at_zero += v == 0.0F ? 1 : 0;
      at_top += v == 255.0F ? 1 : 0;
    }
    EXPECT_EQ(fractional, inside);  // between the rails, not whole codes
    EXPECT_GT(at_zero, 0);          // and the rails reached on both sides
    EXPECT_GT(at_top, 0);
  }
}

TEST(FireflyModel, AdcClipsBelowZeroAndAbove255) {
  FireflyConfig config = Square(32);
  config.fpn_offset_sigma_codes = 20.0;  // pushes many dark pixels below 0 and bright above 255
  config.noise_seed = 3;
  FireflyModel model(AnalyticLut(), config);
  Image rgb(32, 32, 3), out;
  for (int y = 0; y < 32; ++y) {
    for (int x = 0; x < 32; ++x) SetResponse(&rgb, x, y, (x < 16 ? 5 : 250) * 256 + 64);
  }
  model.Process(rgb, &out);
  int low_clipped = 0, high_clipped = 0;
  for (int y = 0; y < 32; ++y) {
    for (int x = 0; x < 32; ++x) {
      const double v = (x < 16 ? 5.25 : 250.25) + model.fpn_offset_codes()[y * 32 + x];
      const int expected = static_cast<int>(std::clamp(std::floor(v + 0.5), 0.0, 255.0));
      EXPECT_EQ(out.at(x, y), expected) << x << "," << y;
      low_clipped += v < -0.5;
      high_clipped += v > 255.5;
    }
  }
  EXPECT_GT(low_clipped, 50);  // the clip is really exercised on both rails
  EXPECT_GT(high_clipped, 50);
}

Image FlatImage(int size, std::uint8_t r, std::uint8_t g) {
  Image rgb(size, size, 3);
  for (int y = 0; y < size; ++y) {
    for (int x = 0; x < size; ++x) {
      rgb.at(x, y, 0) = r;
      rgb.at(x, y, 1) = g;
    }
  }
  return rgb;
}

TEST(FireflyModel, SameSeedSameNoisyFramesDifferentSeedDifferent) {
  FireflyConfig config = Square(16);
  config.temporal_noise_sigma_codes = 2.0;
  config.fpn_offset_sigma_codes = 1.0;
  config.fpn_gain_sigma = 0.01;
  config.noise_seed = 99;
  FireflyModel a(AnalyticLut(), config), b(AnalyticLut(), config);
  config.noise_seed = 100;
  FireflyModel c(AnalyticLut(), config);
  const Image rgb = FlatImage(16, 120, 0);
  Image out_a, out_b, out_c;
  std::vector<std::vector<std::uint8_t>> frames;
  for (int frame = 0; frame < 5; ++frame) {
    a.Process(rgb, &out_a);
    b.Process(rgb, &out_b);
    c.Process(rgb, &out_c);
    const std::vector<std::uint8_t> fa(out_a.data(), out_a.data() + out_a.size_bytes());
    EXPECT_EQ(fa, std::vector<std::uint8_t>(out_b.data(), out_b.data() + out_b.size_bytes()));
    EXPECT_NE(fa, std::vector<std::uint8_t>(out_c.data(), out_c.data() + out_c.size_bytes()));
    if (!frames.empty()) {
      EXPECT_NE(fa, frames.back());  // temporal noise changes per frame
    }
    frames.push_back(fa);
  }
  a.ResetNoise();
  for (const auto& expected : frames) {
    a.Process(rgb, &out_a);
    EXPECT_EQ(std::vector<std::uint8_t>(out_a.data(), out_a.data() + out_a.size_bytes()), expected);
  }
}

TEST(FireflyModel, FixedPatternIsFixedAcrossFrames) {
  FireflyConfig config = Square(16);
  config.fpn_offset_sigma_codes = 3.0;
  FireflyModel model(AnalyticLut(), config);
  const Image rgb = FlatImage(16, 100, 0);
  Image first, second;
  model.Process(rgb, &first);
  model.Process(rgb, &second);
  EXPECT_EQ(std::vector<std::uint8_t>(first.data(), first.data() + first.size_bytes()),
            std::vector<std::uint8_t>(second.data(), second.data() + second.size_bytes()));
  EXPECT_GT(*std::max_element(first.data(), first.data() + first.size_bytes()),
            *std::min_element(first.data(), first.data() + first.size_bytes()));
}

struct Stats {
  double mean = 0;
  double sigma = 0;
};
Stats Measure(const std::vector<double>& v) {
  Stats s;
  for (const double x : v) s.mean += x;
  s.mean /= static_cast<double>(v.size());
  for (const double x : v) s.sigma += (x - s.mean) * (x - s.mean);
  s.sigma = std::sqrt(s.sigma / static_cast<double>(v.size() - 1));
  return s;
}

TEST(FireflyModel, TemporalNoiseSigmaMatchesConfiguration) {
  FireflyConfig config = Square(16);
  config.temporal_noise_sigma_codes = 3.0;
  config.noise_seed = 5;
  FireflyModel model(AnalyticLut(), config);
  const Image rgb = FlatImage(16, 128, 64);  // 128.25 codes
  Image out;
  std::vector<double> values;
  for (int frame = 0; frame < 200; ++frame) {
    model.Process(rgb, &out);
    values.insert(values.end(), out.data(), out.data() + out.size_bytes());
  }
  const Stats s = Measure(values);
  // ADC rounding adds about 1/12 code^2 of variance (Sheppard's correction);
  // standard error of sigma over 51,200 values is 3/sqrt(2 n) = 0.0094.
  EXPECT_NEAR(s.sigma, std::sqrt(9.0 + 1.0 / 12.0), 0.05);
  EXPECT_NEAR(s.mean, 128.25, 0.05);
}

TEST(FireflyModel, FixedPatternOffsetAveragesDownWithBinning) {
  for (const int bin : {1, 2}) {
    SCOPED_TRACE(bin);
    FireflyConfig config = Square(128, bin, bin);
    config.fpn_offset_sigma_codes = 4.0;
    config.noise_seed = 8;
    FireflyModel model(AnalyticLut(), config);
    Image out;
    model.Process(FlatImage(128, 100, 128), &out);  // 100.5 codes
    const Stats s = Measure(std::vector<double>(out.data(), out.data() + out.size_bytes()));
    // Shorting bin x bin pixels averages bin^2 independent offsets: sigma / bin.
    const double sigma = 4.0 / bin;
    const double n = static_cast<double>(out.size_bytes());
    EXPECT_NEAR(s.sigma, std::sqrt(sigma * sigma + 1.0 / 12.0), 5.0 * sigma / std::sqrt(2.0 * n));
    EXPECT_NEAR(s.mean, 100.5, 5.0 * sigma / std::sqrt(n) + 0.05);
  }
}

// Each superpixel shorts its own bin x bin pixel circuits: neighbouring
// superpixels share none, so their fixed-pattern offsets are uncorrelated
// (a superpixel reading a neighbour's circuits would correlate them by 0.5).
// Over 64 x 64 superpixels the correlation's scatter is about 0.02.
TEST(FireflyModel, BinnedFixedPatternIsUncorrelatedBetweenNeighbouringSuperpixels) {
  for (const int bin : {2, 4}) {
    SCOPED_TRACE(bin);
    FireflyConfig config = Square(64 * bin, bin, bin);
    config.fpn_offset_sigma_codes = 8.0;
    config.noise_seed = 3;
    FireflyModel model(AnalyticLut(), config);
    Image out;
    model.Process(FlatImage(64 * bin, 100, 128), &out);
    ASSERT_EQ(out.width(), 64);
    double mean = 0;
    for (std::size_t i = 0; i < out.size_bytes(); ++i) mean += out.data()[i];
    mean /= static_cast<double>(out.size_bytes());
    double across = 0, down = 0, var = 0;
    int pairs = 0;
    for (int y = 0; y + 1 < out.height(); ++y) {
      for (int x = 0; x + 1 < out.width(); ++x) {
        const double d = out.at(x, y) - mean;
        across += d * (out.at(x + 1, y) - mean);
        down += d * (out.at(x, y + 1) - mean);
        var += d * d;
        ++pairs;
      }
    }
    EXPECT_NEAR(across / var, 0.0, 0.1) << "horizontal neighbours";
    EXPECT_NEAR(down / var, 0.0, 0.1) << "vertical neighbours";
    EXPECT_GT(var / pairs, 1.0) << "the pattern is there to correlate";
  }
}

TEST(FireflyModel, GainMismatchScalesWithResponse) {
  FireflyConfig config = Square(128);
  config.fpn_gain_sigma = 0.01;
  FireflyModel model(AnalyticLut(), config);
  Image out;
  model.Process(FlatImage(128, 200, 0), &out);
  const Stats s = Measure(std::vector<double>(out.data(), out.data() + out.size_bytes()));
  // 1 % of 200 codes = 2 codes; standard error 2/sqrt(2*16384) = 0.011.
  EXPECT_NEAR(s.sigma, std::sqrt(4.0 + 1.0 / 12.0), 0.06);
}

TEST(FireflyModel, ChipAndSquareGeometry) {
  FireflyConfig chip;
  chip.array_mode = PixelArrayMode::kChip;
  chip.bin_rows = 4;
  chip.bin_cols = 8;
  FireflyModel c(AnalyticLut(), chip);
  EXPECT_EQ(c.input_width_px(), 256);
  EXPECT_EQ(c.input_height_px(), 128);
  EXPECT_EQ(c.output_width_px(), 32);
  EXPECT_EQ(c.output_height_px(), 32);
  EXPECT_DOUBLE_EQ(c.focal_length_px(), 128.0);  // 90 deg across 256 px
  EXPECT_NEAR(c.vertical_field_of_view_deg(), 2.0 * std::atan(0.5) * 180.0 / std::numbers::pi,
              1e-12);
  EXPECT_NEAR(kChipRows * kPixelPitch_um * 1e-3, 2.34, 0.01);  // the paper's 2.4 mm
  for (const int r : {32, 64, 128, 256}) {
    FireflyModel s(AnalyticLut(), Square(r));
    EXPECT_EQ(s.output_width_px(), r);
    EXPECT_EQ(s.output_height_px(), r);
  }
}

constexpr int kChipBinnings[] = {1, 2, 4, 8};

FireflyConfig Chip(int bin_rows, int bin_cols, double fov_deg = kDefaultFovDeg) {
  FireflyConfig c;
  c.array_mode = PixelArrayMode::kChip;
  c.bin_rows = bin_rows;
  c.bin_cols = bin_cols;
  c.field_of_view_deg = fov_deg;
  return c;
}

double Deg(double rad) { return rad * 180.0 / std::numbers::pi; }

// Every M x N mode of the real chip (M, N in {1, 2, 4, 8}): the output is
// (256/N) x (128/M) superpixels, N pixels wide and M high, so the output's
// focal lengths are f/N and f/M in its own pixels, and each axis still sees
// the whole array's field of view: fov across the columns, and across the
// rows the angle the square physical pixels give.
TEST(FireflyModel, AllSixteenChipModesHaveTheirGeometry) {
  for (const double fov : {70.0, 90.0, 110.0}) {
    const double half = fov * std::numbers::pi / 360.0;
    const double f = 128.0 / std::tan(half);  // 256 columns across fov
    const double fov_y = Deg(2.0 * std::atan(std::tan(half) * 128.0 / 256.0));
    for (const int m : kChipBinnings) {
      for (const int n : kChipBinnings) {
        const FireflyModel model(AnalyticLut(), Chip(m, n, fov));
        const std::string what =
            "M " + std::to_string(m) + " N " + std::to_string(n) + " fov " + std::to_string(fov);
        EXPECT_EQ(model.input_width_px(), kChipColumns) << what;
        EXPECT_EQ(model.input_height_px(), kChipRows) << what;
        EXPECT_EQ(model.output_width_px(), 256 / n) << what;
        EXPECT_EQ(model.output_height_px(), 128 / m) << what;
        EXPECT_NEAR(model.focal_length_px(), f, 1e-9) << what;
        EXPECT_NEAR(model.output_focal_x_px(), f / n, 1e-9) << what;
        EXPECT_NEAR(model.output_focal_y_px(), f / m, 1e-9) << what;
        // Pixel aspect of the output: a superpixel is N / M times as wide as high.
        EXPECT_NEAR(model.output_focal_y_px() / model.output_focal_x_px(), double(n) / m, 1e-12)
            << what;
        // The fields of view, from the output image's own size and focal lengths.
        EXPECT_NEAR(Deg(2.0 * std::atan(0.5 * model.output_width_px() / model.output_focal_x_px())),
                    fov, 1e-9)
            << what;
        EXPECT_NEAR(
            Deg(2.0 * std::atan(0.5 * model.output_height_px() / model.output_focal_y_px())), fov_y,
            1e-9)
            << what;
        EXPECT_NEAR(model.vertical_field_of_view_deg(), fov_y, 1e-9) << what;
      }
    }
  }
  // The paper's numbers: 90 deg across the columns is 53.13 deg across the rows.
  EXPECT_NEAR(FireflyModel(AnalyticLut(), Chip(1, 1)).vertical_field_of_view_deg(), 53.1301, 1e-4);
}

// Binning in every mode is the superpixel mean of the LUT responses (1/256
// code), rounded half up, computed here directly on a 256 x 128 frame.
TEST(FireflyModel, AllSixteenChipModesBinToTheSuperpixelMean) {
  Image rgb(kChipColumns, kChipRows, 3);
  std::uint32_t state = 12345;
  std::vector<int> units(static_cast<std::size_t>(kChipColumns) * kChipRows);
  for (int y = 0; y < kChipRows; ++y) {
    for (int x = 0; x < kChipColumns; ++x) {
      state = state * 1664525u + 1013904223u;  // LCG: a fixed, irregular scene
      const int u = static_cast<int>((state >> 8) % (200 * 256));
      units[static_cast<std::size_t>(y) * kChipColumns + x] = u;
      SetResponse(&rgb, x, y, u);
    }
  }
  for (const int m : kChipBinnings) {
    for (const int n : kChipBinnings) {
      FireflyModel model(AnalyticLut(), Chip(m, n));
      Image out;
      model.Process(rgb, &out);
      ASSERT_EQ(out.width(), 256 / n);
      ASSERT_EQ(out.height(), 128 / m);
      int mismatches = 0;
      for (int oy = 0; oy < out.height(); ++oy) {
        for (int ox = 0; ox < out.width(); ++ox) {
          double sum = 0;
          for (int dy = 0; dy < m; ++dy) {
            for (int dx = 0; dx < n; ++dx) {
              sum += units[static_cast<std::size_t>(oy * m + dy) * kChipColumns + ox * n + dx];
            }
          }
          const double codes = sum / (m * n * 256.0);
          mismatches += out.at(ox, oy) != static_cast<int>(std::floor(codes + 0.5));
        }
      }
      EXPECT_EQ(mismatches, 0) << "M " << m << " N " << n;
    }
  }
}

// The chip has no other binning: 3, 5, 6, 7 (inside the schema's integer
// range) and 0, 16 are refused, naming the field, the allowed values and the value.
TEST(FireflyModel, ChipRefusesBinningsItDoesNotHave) {
  for (const int bad : {0, 3, 5, 6, 7, 16}) {
    EXPECT_THAT(
        [&] { FireflyModel m(AnalyticLut(), Chip(bad, 1)); },
        ThrowsMessage<std::invalid_argument>(AllOf(HasSubstr("bin_rows"), HasSubstr("1, 2, 4, 8"),
                                                   HasSubstr("got " + std::to_string(bad)))))
        << bad;
    EXPECT_THAT(
        [&] { FireflyModel m(AnalyticLut(), Chip(1, bad)); },
        ThrowsMessage<std::invalid_argument>(AllOf(HasSubstr("bin_cols"), HasSubstr("1, 2, 4, 8"),
                                                   HasSubstr("got " + std::to_string(bad)))))
        << bad;
  }
}

TEST(FireflyModel, ReusedOutputIsNotReallocated) {
  FireflyModel model(AnalyticLut(), Square(64));
  const Image rgb = FlatImage(64, 30, 0);
  Image out;
  model.Process(rgb, &out);
  const std::uint8_t* buffer = out.data();
  model.Process(rgb, &out);
  EXPECT_EQ(out.data(), buffer);
  EXPECT_EQ(out.at(5, 5), 30);
}

// The model's limits are the schema's (virtual_firefly's ParamSpec ranges are
// made of the same constants): both ends are taken, one step past is refused.
// Before, the model took 1..3 px and fields of view in (0, 1) and (170, 180)
// that the schema refused.
TEST(FireflyModel, TakesExactlyTheSchemasRanges) {
  for (const int r : {kMinSquareResolutionPx, kMaxSquareResolutionPx}) {
    EXPECT_NO_THROW({ FireflyModel m(AnalyticLut(), Square(r)); }) << r;
  }
  EXPECT_THAT([] { FireflyModel m(AnalyticLut(), Square(kMinSquareResolutionPx - 1)); },
              ThrowsMessage<std::invalid_argument>(
                  AllOf(HasSubstr("square_resolution_px"), HasSubstr("[4, 1024]"))));
  EXPECT_THAT([] { FireflyModel m(AnalyticLut(), Square(kMaxSquareResolutionPx + 1)); },
              ThrowsMessage<std::invalid_argument>(HasSubstr("square_resolution_px")));
  for (const double deg : {beeloop::kMinFovDeg, beeloop::kMaxFovDeg}) {
    FireflyConfig c = Square(64);
    c.field_of_view_deg = deg;
    EXPECT_NO_THROW({ FireflyModel m(AnalyticLut(), c); }) << deg;
  }
  for (const double deg : {0.5, 175.0}) {
    FireflyConfig c = Square(64);
    c.field_of_view_deg = deg;
    EXPECT_THAT([&] { FireflyModel m(AnalyticLut(), c); },
                ThrowsMessage<std::invalid_argument>(
                    AllOf(HasSubstr("field_of_view_deg"), HasSubstr("[1, 170]"))))
        << deg;
  }
  for (int f = 0; f <= kMaxBinning + 1; ++f) {
    if (IsBinningFactor(f)) {
      EXPECT_NO_THROW({ FireflyModel m(AnalyticLut(), Square(64, f, f)); }) << f;
    } else {
      EXPECT_THROW({ FireflyModel m(AnalyticLut(), Square(64, f, f)); }, InvalidConfigField) << f;
    }
  }
  FireflyConfig noise = Square(64);
  noise.temporal_noise_sigma_codes = kMaxNoiseSigmaCodes;
  noise.fpn_offset_sigma_codes = kMaxNoiseSigmaCodes;
  noise.fpn_gain_sigma = kMaxFpnGainSigma;
  EXPECT_NO_THROW({ FireflyModel m(AnalyticLut(), noise); });
  noise.fpn_gain_sigma = kMaxFpnGainSigma * 1.01;
  EXPECT_THROW({ FireflyModel m(AnalyticLut(), noise); }, InvalidConfigField);
}

TEST(FireflyModel, RejectsBadConfigurationAndInput) {
  EXPECT_THAT([] { FireflyModel m(nullptr, FireflyConfig{}); },
              ThrowsMessage<std::invalid_argument>(HasSubstr("got null")));
  EXPECT_THAT([] { FireflyModel m(AnalyticLut(), Square(64, 3, 1)); },
              ThrowsMessage<std::invalid_argument>(
                  AllOf(HasSubstr("bin_rows"), HasSubstr("1, 2, 4, 8"), HasSubstr("got 3"))));
  EXPECT_THAT([] { FireflyModel m(AnalyticLut(), Square(100, 1, 8)); },
              ThrowsMessage<std::invalid_argument>(HasSubstr("divisible")));
  EXPECT_THAT([] { FireflyModel m(AnalyticLut(), Square(0)); },
              ThrowsMessage<std::invalid_argument>(HasSubstr("square_resolution_px")));
  FireflyConfig fov = Square(64);
  fov.field_of_view_deg = 180.0;
  EXPECT_THAT([&] { FireflyModel m(AnalyticLut(), fov); },
              ThrowsMessage<std::invalid_argument>(HasSubstr("field_of_view_deg")));
  FireflyConfig nan_fov = Square(64);
  nan_fov.field_of_view_deg = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THAT([&] { FireflyModel m(AnalyticLut(), nan_fov); },
              ThrowsMessage<std::invalid_argument>(HasSubstr("field_of_view_deg")));
  FireflyConfig noise = Square(64);
  noise.temporal_noise_sigma_codes = -1.0;
  EXPECT_THAT([&] { FireflyModel m(AnalyticLut(), noise); },
              ThrowsMessage<std::invalid_argument>(HasSubstr("temporal_noise_sigma_codes")));
  FireflyModel model(AnalyticLut(), Square(64));
  Image out;
  EXPECT_THAT([&] { model.Process(Image(32, 64, 3), &out); },
              ThrowsMessage<std::invalid_argument>(
                  AllOf(HasSubstr("expected an RGB image 64x64x3"), HasSubstr("got 32x64x3"))));
  EXPECT_THAT([&] { model.Process(Image(64, 64, 1), &out); },
              ThrowsMessage<std::invalid_argument>(HasSubstr("got 64x64x1")));
  EXPECT_THAT([&] { model.Process(Image(64, 64, 3), nullptr); },
              ThrowsMessage<std::invalid_argument>(HasSubstr("null")));
}

}  // namespace
}  // namespace beeloop::sensors
