// The board's fixed-point flow (firmware/fixed_flow.hpp) against the host's
// float flow library on the flow suite's photographic textures, moved by
// exact Fourier subpixel shifts (flow/test/test_utilities). Two questions:
//   - quantisation: against the host algorithm it ports (one-shot II; LK on
//     one level with one solve), how far apart are the two per frame pair?
//   - what the board's LK gives up: its error against the truth beside the
//     host's default pyramidal LK's.
// Prints the table of docs/hardware.md ("Flow on the board"):
//   build/release/tests/fixed_flow_accuracy_test

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <string>
#include <vector>

#include "beeloop/firmware/fixed_flow.hpp"
#include "beeloop/flow/image_interpolation.hpp"
#include "beeloop/flow/lucas_kanade.hpp"
#include "test_utilities/natural_textures.hpp"

namespace beeloop::firmware {
namespace {

using flow::testing::FourierPatch;
using flow::testing::ReadPgm;
using flow::testing::TextureDirectory;

constexpr int kSizes[] = {32, 64, 128};
constexpr const char* kTextures[] = {"brick", "grass", "gravel", "camera"};
constexpr int kMarginPx = 32;
constexpr int kCases = 24;

double Q16(std::int32_t v) { return v / 65536.0; }

GrayView View(const Image& image) {
  return {image.data(), static_cast<std::uint16_t>(image.width()),
          static_cast<std::uint16_t>(image.height()), static_cast<std::uint32_t>(image.width())};
}

FlowConfig BoardConfig(FlowAlgorithmId id, double focal_ratio = 1.0) {
  FlowConfig c;
  c.algorithm = id;
  // The host plugins' defaults: II 0.05 (levels/px)^2, LK 1.0.
  c.min_eigenvalue_q16 = id == FlowAlgorithmId::kLucasKanade ? kQ16One : kQ16One / 20;
  c.focal_ratio_q16 = static_cast<std::uint32_t>(std::lround(focal_ratio * 65536.0));
  return c;
}

flow::LucasKanadeOptions OneLevelLk() {
  flow::LucasKanadeOptions o;
  o.pyramid_levels = 1;
  o.iterations = 1;
  return o;
}

double Percentile(std::vector<double> v, double p) {
  std::sort(v.begin(), v.end());
  const double rank = p * static_cast<double>(v.size() - 1);
  const auto lo = static_cast<std::size_t>(rank);
  const std::size_t hi = std::min(lo + 1, v.size() - 1);
  return v[lo] + (rank - static_cast<double>(lo)) * (v[hi] - v[lo]);
}

struct Pair {
  Image previous;
  Image current;
  double dx_px = 0;
  double dy_px = 0;
};

// Per texture and size, kCases shifts spread over the disc of radius 2 px.
std::vector<Pair> Pairs(const std::string& texture_name, int size) {
  const Image texture = ReadPgm(TextureDirectory() + "/" + texture_name + ".pgm");
  const int side = size + 2 * kMarginPx;
  std::vector<FourierPatch> patches;
  for (int py = 0; py + side <= texture.height(); py += side) {
    for (int px = 0; px + side <= texture.width(); px += side) {
      patches.emplace_back(texture, px, py, side);
    }
  }
  std::vector<Pair> pairs;
  constexpr double kGoldenAngle = 2.399963229728653;
  for (int i = 0; i < kCases; ++i) {
    const FourierPatch& patch = patches[static_cast<std::size_t>(i) % patches.size()];
    Pair p;
    const double magnitude = 2.0 * (i + 0.5) / kCases;
    p.dx_px = magnitude * std::cos(kGoldenAngle * i);
    p.dy_px = magnitude * std::sin(kGoldenAngle * i);
    p.previous = patch.Render(size, 0, 0, 0);
    p.current = patch.Render(size, p.dx_px, p.dy_px, 0);
    pairs.push_back(std::move(p));
  }
  return pairs;
}

struct Errors {
  std::vector<double> board_vs_host_px;  // |board - host float| per pair
  std::vector<double> board_vs_truth_px;
  std::vector<double> host_vs_truth_px;
  std::vector<double> default_vs_truth_px;  // the host's default (LK: 3 levels, 2 solves)
  double worst_rotation_px_per_rad = 0;     // |board - host| of the rotational response
  double worst_confidence = 0;
  long long worst_valid = 0;  // |board - host| valid pixels
};

Errors Measure(FlowAlgorithmId id, int size) {
  Errors e;
  flow::ImageInterpolation ii;
  flow::LucasKanade lk_one(OneLevelLk());
  flow::LucasKanade lk_default;
  flow::FlowAlgorithm& host = id == FlowAlgorithmId::kLucasKanade
                                  ? static_cast<flow::FlowAlgorithm&>(lk_one)
                                  : static_cast<flow::FlowAlgorithm&>(ii);
  flow::FlowAlgorithm& host_default = id == FlowAlgorithmId::kLucasKanade
                                          ? static_cast<flow::FlowAlgorithm&>(lk_default)
                                          : static_cast<flow::FlowAlgorithm&>(ii);
  std::vector<std::int32_t> scratch(FlowScratchWords(id, size));
  for (const char* texture : kTextures) {
    for (const Pair& p : Pairs(texture, size)) {
      const flow::FlowResult h = host.Compute(p.previous.view(), p.current.view());
      const flow::FlowResult hd = host_default.Compute(p.previous.view(), p.current.view());
      FixedFlowResult b;
      EXPECT_EQ(ComputeFixedFlow(BoardConfig(id), View(p.previous), View(p.current), scratch.data(),
                                 scratch.size(), &b),
                FlowConfigStatus::kOk);
      e.board_vs_host_px.push_back(std::hypot(Q16(b.dx_q16) - h.dx_px, Q16(b.dy_q16) - h.dy_px));
      e.board_vs_truth_px.push_back(std::hypot(Q16(b.dx_q16) - p.dx_px, Q16(b.dy_q16) - p.dy_px));
      e.host_vs_truth_px.push_back(std::hypot(h.dx_px - p.dx_px, h.dy_px - p.dy_px));
      e.default_vs_truth_px.push_back(std::hypot(hd.dx_px - p.dx_px, hd.dy_px - p.dy_px));
      EXPECT_TRUE(b.rotation_known);
      e.worst_rotation_px_per_rad = std::max(
          {e.worst_rotation_px_per_rad, std::abs(Q16(b.rotation_dx_q16) - h.rotation_dx_px_per_rad),
           std::abs(Q16(b.rotation_dy_q16) - h.rotation_dy_px_per_rad)});
      e.worst_confidence =
          std::max(e.worst_confidence, std::abs(b.confidence_q16 / 65536.0 - h.confidence));
      e.worst_valid = std::max(e.worst_valid,
                               std::llabs(static_cast<long long>(b.valid_pixels) - h.valid_pixels));
    }
  }
  return e;
}

// Srinivasan's solve has exact integer sums on both sides: the two differ
// only by the final divisions' rounding (2^-17 px) and the host's doubles.
TEST(FixedFlowAccuracy, ImageInterpolationMatchesTheHostsToTheQ16Rounding) {
  for (const int size : kSizes) {
    const Errors e = Measure(FlowAlgorithmId::kImageInterpolation, size);
    EXPECT_LT(Percentile(e.board_vs_host_px, 1.0), 2e-5) << size;
    EXPECT_LT(e.worst_rotation_px_per_rad, 1e-3) << size;
    EXPECT_LT(e.worst_confidence, 2e-5) << size;
    EXPECT_EQ(e.worst_valid, 0) << size;
  }
}

// LK's per-pixel solves round each pixel's flow to 2^-16 px and the host sums
// floats: the means agree to 2e-5 px, a pixel at the eigenvalue threshold may
// go either way.
TEST(FixedFlowAccuracy, LucasKanadeMatchesTheHostsOneLevelSolve) {
  for (const int size : kSizes) {
    const Errors e = Measure(FlowAlgorithmId::kLucasKanade, size);
    EXPECT_LT(Percentile(e.board_vs_host_px, 1.0), 2e-5) << size;
    EXPECT_LT(e.worst_rotation_px_per_rad, 1e-3) << size;
    EXPECT_LE(e.worst_valid, 2) << size;
  }
}

// The whole chip (128 x 256) at full contrast, moved by a pixel: random 0/255
// noise puts II's sums at half of 2^31, a period-4 checkerboard (the largest
// differences at every pixel) at 97 %, and the rotational moments near 2^40:
// the ranges the integer formats were sized for.
class FullChip : public ::testing::TestWithParam<bool> {};
INSTANTIATE_TEST_SUITE_P(NoiseAndCheckerboard, FullChip, ::testing::Bool());
TEST_P(FullChip, AFrameOfFullContrastStaysInRange) {
  const int w = 256;
  const int h = 128;
  std::mt19937 rng(5);
  Image previous(w, h, 1);
  Image current(w, h, 1);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      const bool checker = ((x / 2) + (y / 2)) % 2 == 0;
      previous.data()[y * w + x] = (GetParam() ? checker : (rng() & 1) != 0) ? 255 : 0;
    }
  }
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x)
      current.data()[y * w + x] = previous.data()[y * w + (x + w - 1) % w];
  }
  for (const double ratio : {1.0, 0.5, 2.0}) {
    flow::ImageInterpolation ii;
    ii.SetFocalRatio(ratio);
    flow::LucasKanade lk(OneLevelLk());
    lk.SetFocalRatio(ratio);
    for (const FlowAlgorithmId id :
         {FlowAlgorithmId::kImageInterpolation, FlowAlgorithmId::kLucasKanade}) {
      flow::FlowAlgorithm& host = id == FlowAlgorithmId::kLucasKanade
                                      ? static_cast<flow::FlowAlgorithm&>(lk)
                                      : static_cast<flow::FlowAlgorithm&>(ii);
      const flow::FlowResult hr = host.Compute(previous.view(), current.view());
      std::vector<std::int32_t> scratch(FlowScratchWords(id, w));
      FixedFlowResult b;
      ASSERT_EQ(ComputeFixedFlow(BoardConfig(id, ratio), View(previous), View(current),
                                 scratch.data(), scratch.size(), &b),
                FlowConfigStatus::kOk);
      EXPECT_NEAR(Q16(b.dx_q16), hr.dx_px, 1e-4) << ToString(id) << " " << ratio;
      EXPECT_NEAR(Q16(b.dy_q16), hr.dy_px, 1e-4) << ToString(id) << " " << ratio;
      EXPECT_NEAR(Q16(b.rotation_dx_q16), hr.rotation_dx_px_per_rad, 1e-3) << ToString(id);
      EXPECT_NEAR(Q16(b.rotation_dy_q16), hr.rotation_dy_px_per_rad, 1e-3) << ToString(id);
      EXPECT_NEAR(b.confidence_q16 / 65536.0, hr.confidence, 1e-4) << ToString(id);
    }
  }
}

// II's rotational response when its two right-hand sides differ by orders
// of magnitude (stripes whose contrast fades with y in the left half only, a
// focal ratio of 16): each product keeps its own bits, so the response stays
// within a few Q16 units of the host's double arithmetic.
TEST(FixedFlowAccuracy, TheRotationalResponseKeepsItsPrecisionWhenItsMomentsDiffer) {
  const int w = 256;
  const int h = 128;
  Image previous(w, h, 1);
  Image current(w, h, 1);
  for (Image* image : {&previous, &current}) {
    const double shift = image == &current ? 0.3 : 0.0;
    for (int y = 0; y < h; ++y) {
      for (int x = 0; x < w; ++x) {
        const double contrast = x < w / 2 ? 100.0 * y / h : 2.0;
        image->data()[y * w + x] = static_cast<std::uint8_t>(
            std::lround(128 + contrast * std::sin(0.8 * (x - shift)) + 0.4 * std::sin(0.05 * y)));
      }
    }
  }
  for (const double ratio : {1.0, 16.0, 1.0 / 16}) {
    flow::ImageInterpolation ii;
    ii.SetFocalRatio(ratio);
    const flow::FlowResult host = ii.Compute(previous.view(), current.view());
    FixedFlowResult board;
    ASSERT_EQ(ComputeFixedFlow(BoardConfig(FlowAlgorithmId::kImageInterpolation, ratio),
                               View(previous), View(current), nullptr, 0, &board),
              FlowConfigStatus::kOk);
    ASSERT_TRUE(board.rotation_known);
    EXPECT_NEAR(Q16(board.rotation_dx_q16), host.rotation_dx_px_per_rad, 1e-4) << ratio;
    EXPECT_NEAR(Q16(board.rotation_dy_q16), host.rotation_dy_px_per_rad, 1e-4) << ratio;
  }
}

TEST(FixedFlowAccuracy, PrintsTheTable) {
  std::printf(
      "| board flow | size px | board - host p50 px | board - host max px | board error p50 px "
      "| p90 px | host default error p50 px | p90 px |\n|---|---|---|---|---|---|---|---|\n");
  for (const FlowAlgorithmId id :
       {FlowAlgorithmId::kImageInterpolation, FlowAlgorithmId::kLucasKanade}) {
    for (const int size : kSizes) {
      const Errors e = Measure(id, size);
      std::printf("| %s | %d | %.1e | %.1e | %.3f | %.3f | %.3f | %.3f |\n", ToString(id), size,
                  Percentile(e.board_vs_host_px, 0.5), Percentile(e.board_vs_host_px, 1.0),
                  Percentile(e.board_vs_truth_px, 0.5), Percentile(e.board_vs_truth_px, 0.9),
                  Percentile(e.default_vs_truth_px, 0.5), Percentile(e.default_vs_truth_px, 0.9));
    }
  }
}

}  // namespace
}  // namespace beeloop::firmware
