#include "beeloop/flow/image_interpolation.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <map>

#include "test_utilities/flow_cases.hpp"

namespace beeloop::flow {
namespace {

using testing::FlowErrorPx;
using ::testing::HasSubstr;
using testing::ShiftAt;
using testing::ShiftedPair;
using testing::ShiftMagnitudesPx;
using ::testing::ThrowsMessage;
using testing::VerticalStripes;

// Bounds per shift magnitude (px), documented in docs/flow-algorithms.md. II
// linearises over +-1 px, so its error grows with the shift.
double ImageInterpolationBoundPx(double magnitude_px) {
  static const std::map<double, double> bounds = {{0.0, 1e-9}, {0.25, 0.06}, {0.5, 0.1},
                                                  {1.0, 0.1},  {1.5, 0.4},   {2.0, 1.0}};
  return bounds.at(magnitude_px);
}

class ImageInterpolationSizeTest : public ::testing::TestWithParam<int> {};

// Srinivasan's one-shot solve (iterations: 1), whose linearisation error grows
// with the shift.
TEST_P(ImageInterpolationSizeTest, OneShotRecoversSmallShiftsAndDegradesAsDocumented) {
  const int size = GetParam();
  ImageInterpolationOptions one_shot;
  one_shot.iterations = 1;
  ImageInterpolation ii(one_shot);
  double mean_error_at_half = 0.0;
  double mean_error_at_two = 0.0;
  for (const double magnitude : ShiftMagnitudesPx()) {
    for (int direction = 0; direction < 8; ++direction) {
      const auto shift = ShiftAt(magnitude, direction);
      const auto pair = ShiftedPair(size, shift, 100 + direction);
      const FlowResult r = ii.Compute(pair.previous.view(), pair.current.view());
      const double error = FlowErrorPx(r, shift);
      EXPECT_LE(error, ImageInterpolationBoundPx(magnitude))
          << "size " << size << " shift (" << shift.dx_px << ", " << shift.dy_px << ")";
      if (magnitude > 0.0) {
        // Even where it is inaccurate the direction is right.
        EXPECT_GT(r.dx_px * shift.dx_px + r.dy_px * shift.dy_px, 0.0);
      }
      if (magnitude == 0.5) mean_error_at_half += error / 8;
      if (magnitude == 2.0) mean_error_at_two += error / 8;
    }
  }
  EXPECT_GT(mean_error_at_two, 4.0 * mean_error_at_half);
}

// Three solves, each on the frame warped by the estimate: 2 px within 0.05 px.
TEST_P(ImageInterpolationSizeTest, IteratedRecoversShiftsUpToTwoPixels) {
  const int size = GetParam();
  ImageInterpolationOptions iterated;
  iterated.iterations = 3;
  ImageInterpolation ii(iterated);
  for (const double magnitude : ShiftMagnitudesPx()) {
    for (int direction = 0; direction < 8; ++direction) {
      const auto shift = ShiftAt(magnitude, direction);
      const auto pair = ShiftedPair(size, shift, 100 + direction);
      const FlowResult r = ii.Compute(pair.previous.view(), pair.current.view());
      EXPECT_LE(FlowErrorPx(r, shift), magnitude == 0.0 ? 1e-9 : 0.05)
          << "size " << size << " shift (" << shift.dx_px << ", " << shift.dy_px << ")";
    }
  }
}

INSTANTIATE_TEST_SUITE_P(Sizes, ImageInterpolationSizeTest, ::testing::Values(32, 64, 128, 256));

TEST(ImageInterpolationTest, MatchesAStraightforwardImplementationOfSrinivasan1994) {
  // Second implementation: build f1..f4 as images, form the least-squares
  // problem I2 - I1 = (dx/2)(f1 - f2) + (dy/2)(f3 - f4) over the interior,
  // and solve it with Eigen's QR.
  const auto pair = ShiftedPair(33, {0.4, -0.3}, 55);
  const int w = 33;
  const int n = (w - 2) * (w - 2);
  Eigen::MatrixXd regressors(n, 2);
  Eigen::VectorXd target(n);
  int row = 0;
  for (int y = 1; y < w - 1; ++y) {
    for (int x = 1; x < w - 1; ++x) {
      const double f1 = pair.previous.at(x - 1, y);
      const double f2 = pair.previous.at(x + 1, y);
      const double f3 = pair.previous.at(x, y - 1);
      const double f4 = pair.previous.at(x, y + 1);
      regressors(row, 0) = 0.5 * (f1 - f2);
      regressors(row, 1) = 0.5 * (f3 - f4);
      target(row) = static_cast<double>(pair.current.at(x, y)) - pair.previous.at(x, y);
      ++row;
    }
  }
  const Eigen::Vector2d solution = regressors.colPivHouseholderQr().solve(target);
  ImageInterpolationOptions one_shot;  // the paper's algorithm
  one_shot.iterations = 1;
  ImageInterpolation ii(one_shot);
  const FlowResult r = ii.Compute(pair.previous.view(), pair.current.view());
  EXPECT_NEAR(r.dx_px, solution(0), 1e-9);
  EXPECT_NEAR(r.dy_px, solution(1), 1e-9);
  EXPECT_EQ(r.valid_pixels, n);
  // And the sign convention: content moved right/up reads +dx/-dy.
  EXPECT_GT(r.dx_px, 0.3);
  EXPECT_LT(r.dy_px, -0.2);
}

TEST(ImageInterpolationTest, RotationAboutCentreReadsAsItsRotationalResponse) {
  const SyntheticTexture texture(41);
  const Image a = texture.Render(64, 64);
  const Image b = texture.Render(64, 64, 0.0, 0.0, 0.02);
  for (const int iterations : {1, 3}) {
    ImageInterpolationOptions options;
    options.iterations = iterations;
    ImageInterpolation ii(options);
    const FlowResult r = ii.Compute(a.view(), b.view());
    // II weights pixels by gradient energy, so the mean is the energy-weighted
    // mean of the rotational field, not zero: its rotational response says how
    // much. The texture's turn of +0.02 (+u towards +v) is a camera turn of -0.02.
    EXPECT_NEAR(r.dx_px, -0.02 * r.rotation_dx_px_per_rad, 0.01) << iterations;
    EXPECT_NEAR(r.dy_px, -0.02 * r.rotation_dy_px_per_rad, 0.01) << iterations;
    EXPECT_LT(std::hypot(r.dx_px, r.dy_px), 0.04) << iterations;
  }
}

// Of the one-shot solve. Iterated, s = 2 does not help (its regressor
// vanishes for 4 px periods), so the default keeps s = 1.
TEST(ImageInterpolationTest, LargerReferenceShiftExtendsTheOneShotRange) {
  ImageInterpolationOptions wide;
  wide.shift_px = 2;
  wide.iterations = 1;
  ImageInterpolationOptions one_shot;
  one_shot.iterations = 1;
  ImageInterpolation classic(one_shot);
  ImageInterpolation extended(wide);
  double classic_error = 0.0;
  double extended_error = 0.0;
  for (int direction = 0; direction < 8; ++direction) {
    const auto shift = ShiftAt(2.0, direction);
    const auto pair = ShiftedPair(64, shift, 300 + direction);
    classic_error += FlowErrorPx(classic.Compute(pair.previous.view(), pair.current.view()), shift);
    extended_error +=
        FlowErrorPx(extended.Compute(pair.previous.view(), pair.current.view()), shift);
  }
  EXPECT_LT(extended_error, classic_error);
}

TEST(ImageInterpolationTest, EdgeOnlyImageHasZeroConfidence) {
  const Image stripes = VerticalStripes(48, 48);
  ImageInterpolation ii;
  const FlowResult r = ii.Compute(stripes.view(), stripes.view());
  EXPECT_EQ(r.confidence, 0.0);
  EXPECT_EQ(r.valid_pixels, 0);
}

// A later iteration solves over a smaller region than the first (its warp
// keeps the Lanczos taps inside the frame). Where that region has texture
// along one axis only, its normal matrix is singular: the iteration must stop
// at the estimate it has, not solve. Here the frame varies along y only in
// columns 0-2, which the first warp's region (from column 3) leaves out.
TEST(ImageInterpolationTest, ALaterIterationOverATexturelessRegionKeepsTheFirstEstimate) {
  const int size = 48;
  auto frame = [size](double shift_px) {
    Image image(size, size, 1);
    for (int y = 0; y < size; ++y) {
      for (int x = 0; x < size; ++x) {
        const double u = x - shift_px;  // content moving right by shift_px
        const double across = u < 3.0 ? 50.0 * std::sin(1.3 * y) : 0.0;
        image.at(x, y) =
            static_cast<std::uint8_t>(std::lround(120.0 + 90.0 * std::sin(0.9 * u) + across));
      }
    }
    return image;
  };
  const Image previous = frame(0.0), current = frame(0.5);
  ImageInterpolationOptions options;
  options.iterations = 1;
  const FlowResult one_shot = ImageInterpolation(options).Compute(previous.view(), current.view());
  ASSERT_GT(one_shot.confidence, 0.0) << "the whole frame is textured along both axes";
  options.iterations = 3;
  const FlowResult iterated = ImageInterpolation(options).Compute(previous.view(), current.view());
  ASSERT_TRUE(std::isfinite(iterated.dx_px) && std::isfinite(iterated.dy_px));
  EXPECT_EQ(iterated.dx_px, one_shot.dx_px);
  EXPECT_EQ(iterated.dy_px, one_shot.dy_px);
  EXPECT_EQ(iterated.valid_pixels, one_shot.valid_pixels);
}

// The conditioning threshold is on the smaller eigenvalue: stripes along x
// with one row a code brighter are textured along y only faintly (smaller
// eigenvalue about 0.01 per pixel against min_eigenvalue 0.05, the larger
// thousands), and are refused; with the threshold below it they are solved.
TEST(ImageInterpolationTest, AFrameBelowTheSmallerEigenvalueThresholdIsRefused) {
  Image image = VerticalStripes(48, 48);
  for (int x = 0; x < 48; ++x) image.at(x, 20) = static_cast<std::uint8_t>(image.at(x, 20) + 1);
  const FlowResult refused = ImageInterpolation().Compute(image.view(), image.view());
  EXPECT_EQ(refused.valid_pixels, 0);
  EXPECT_EQ(refused.confidence, 0.0);
  ImageInterpolationOptions lenient;
  lenient.min_eigenvalue = 0.001;
  const FlowResult solved = ImageInterpolation(lenient).Compute(image.view(), image.view());
  EXPECT_GT(solved.valid_pixels, 0);
  EXPECT_GT(solved.confidence, 0.0);
  EXPECT_LT(solved.confidence, 1e-4);
}

TEST(ImageInterpolationTest, RejectsBadOptionsNamingTheField) {
  ImageInterpolationOptions o;
  o.shift_px = 0;
  EXPECT_THAT([&] { ImageInterpolation{o}; },
              ThrowsMessage<std::invalid_argument>(HasSubstr("shift_px in 1..4, found 0")));
  o = {};
  o.border_px = -1;
  EXPECT_THAT([&] { ImageInterpolation{o}; },
              ThrowsMessage<std::invalid_argument>(HasSubstr("border_px >= 0, found -1")));
  o = {};
  o.min_eigenvalue = -1.0;
  EXPECT_THAT([&] { ImageInterpolation{o}; },
              ThrowsMessage<std::invalid_argument>(HasSubstr("min_eigenvalue > 0")));
  o = {};
  o.iterations = 0;
  EXPECT_THAT([&] { ImageInterpolation{o}; },
              ThrowsMessage<std::invalid_argument>(HasSubstr("iterations in 1..10, found 0")));
}

// Three differences and five multiply-adds a pixel inside the shift margin,
// five adds a row, and the 2 x 2 solve (docs/cost-models.md).
TEST(ImageInterpolationCost, OperationsAreThirteenAPixel) {
  ImageInterpolationOptions one_shot;
  one_shot.iterations = 1;
  const ImageInterpolation ii(one_shot);
  EXPECT_EQ(ii.OperationsPerFrame(64, 64), 13.0 * 62 * 62 + 5 * 62 + 30);
  // Each further iteration: the 6 + 6 tap warp (22), the difference and the
  // regressors (3) and five multiply-adds (10) a pixel, five adds a row.
  ImageInterpolationOptions three;
  three.iterations = 3;
  EXPECT_EQ(ImageInterpolation(three).OperationsPerFrame(64, 64),
            13.0 * 62 * 62 + 5 * 62 + 30 + 2 * (35.0 * 62 * 62 + 5 * 62 + 30));
  ImageInterpolationOptions wide;
  wide.iterations = 1;
  wide.shift_px = 2;
  wide.border_px = 3;
  EXPECT_EQ(ImageInterpolation(wide).OperationsPerFrame(64, 32), 13.0 * 54 * 22 + 5 * 22 + 30);
}

}  // namespace
}  // namespace beeloop::flow
