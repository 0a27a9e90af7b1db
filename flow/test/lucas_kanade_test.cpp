#include "beeloop/flow/lucas_kanade.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "beeloop/flow/lucas_kanade_opencv.hpp"
#include "gaussian_kernel.hpp"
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

// Bounds documented in docs/flow-algorithms.md ("Accuracy bounds").
double LucasKanadeBoundPx(int size_px) { return size_px <= 32 ? 0.03 : 0.02; }

class LucasKanadeSizeTest : public ::testing::TestWithParam<int> {};

/// Every shift magnitude of ShiftMagnitudesPx() in 8 directions, each within
/// the documented bound and with nearly every pixel valid.
void ExpectRecoversTranslations(LucasKanade& lk, int size) {
  for (const double magnitude : ShiftMagnitudesPx()) {
    for (int direction = 0; direction < 8; ++direction) {
      const auto shift = ShiftAt(magnitude, direction);
      const auto pair = ShiftedPair(size, shift, 100 + direction);
      const FlowResult r = lk.Compute(pair.previous.view(), pair.current.view());
      EXPECT_LE(FlowErrorPx(r, shift), LucasKanadeBoundPx(size))
          << "size " << size << " shift (" << shift.dx_px << ", " << shift.dy_px << ") got ("
          << r.dx_px << ", " << r.dy_px << ")";
      EXPECT_GT(r.confidence, 0.9);
    }
  }
}

TEST_P(LucasKanadeSizeTest, RecoversExactSubpixelTranslationsUpToTwoPixels) {
  LucasKanade lk;
  ExpectRecoversTranslations(lk, GetParam());
}

// A Gaussian commutes with a uniform shift, so the prefilter must leave the
// shift as it was (only the frame's edge, where it replicates, differs).
TEST_P(LucasKanadeSizeTest, WithThePrefilterRecoversTheSameTranslations) {
  LucasKanadeOptions options;
  options.presmooth_sigma_px = 0.7;
  LucasKanade lk(options);
  ExpectRecoversTranslations(lk, GetParam());
}

TEST_P(LucasKanadeSizeTest, AgreesWithOpenCvPyramidalLk) {
  const int size = GetParam();
  LucasKanade ours;
  LucasKanadeOpenCvOptions options;
  options.grid_step_px = size >= 256 ? 2 : 1;  // keeps the test quick; same estimator
  LucasKanadeOpenCv reference(options);
  // Ours is within 0.03 px of the truth; OpenCV's error reaches 0.08 px on
  // these pairs (its bilinear patch interpolation), so the two agree within 0.1.
  const double tolerance = 0.1;
  double our_total_error = 0.0;
  double reference_total_error = 0.0;
  for (const double magnitude : {0.3, 1.0, 2.0}) {
    for (int direction = 0; direction < 8; direction += 3) {
      const auto shift = ShiftAt(magnitude, direction);
      const auto pair = ShiftedPair(size, shift, 200 + direction);
      const FlowResult a = ours.Compute(pair.previous.view(), pair.current.view());
      const FlowResult b = reference.Compute(pair.previous.view(), pair.current.view());
      EXPECT_NEAR(a.dx_px, b.dx_px, tolerance) << "size " << size << " |d| " << magnitude;
      EXPECT_NEAR(a.dy_px, b.dy_px, tolerance) << "size " << size << " |d| " << magnitude;
      our_total_error += FlowErrorPx(a, shift);
      reference_total_error += FlowErrorPx(b, shift);
    }
  }
  // The aim: mean-flow error no worse than OpenCV's pyramidal LK.
  EXPECT_LE(our_total_error, reference_total_error);
}

INSTANTIATE_TEST_SUITE_P(Sizes, LucasKanadeSizeTest, ::testing::Values(32, 64, 128, 256));

TEST(LucasKanadeTest, SignConventionContentMovingRightAndDownIsPositive) {
  LucasKanade lk;
  const auto right = ShiftedPair(64, {0.8, 0.0}, 5);
  const FlowResult r = lk.Compute(right.previous.view(), right.current.view());
  EXPECT_NEAR(r.dx_px, 0.8, 0.05);
  EXPECT_NEAR(r.dy_px, 0.0, 0.05);
  const auto up = ShiftedPair(64, {0.0, -1.2}, 5);
  const FlowResult u = lk.Compute(up.previous.view(), up.current.view());
  EXPECT_NEAR(u.dx_px, 0.0, 0.05);
  EXPECT_NEAR(u.dy_px, -1.2, 0.05);
}

TEST(LucasKanadeTest, RotationAboutCentreAveragesToZeroAndDenseFieldShowsTheRotation) {
  // Rendered exactly: flow at p is (R(angle) - I)(p - c).
  const double angle_rad = 0.02;
  const SyntheticTexture texture(41);
  for (const int size : {64, 128}) {
    const Image a = texture.Render(size, size);
    const Image b = texture.Render(size, size, 0.0, 0.0, angle_rad);
    LucasKanade lk;
    LucasKanadeOpenCv reference;
    DenseField field;
    const FlowResult r = lk.ComputeDense(a.view(), b.view(), &field);
    EXPECT_NEAR(r.dx_px, 0.0, 0.03) << size;
    EXPECT_NEAR(r.dy_px, 0.0, 0.03) << size;
    const FlowResult ref = reference.Compute(a.view(), b.view());
    EXPECT_NEAR(ref.dx_px, 0.0, 0.03) << size;
    EXPECT_NEAR(ref.dy_px, 0.0, 0.03) << size;
    // Least-squares rotation rate from the dense field: omega = sum(r x f) / sum |r|^2.
    const double c = 0.5 * (size - 1);
    double cross = 0.0;
    double radius2 = 0.0;
    for (int y = 0; y < size; ++y) {
      for (int x = 0; x < size; ++x) {
        const auto i = static_cast<std::size_t>(y * size + x);
        if (field.valid[i] == 0) continue;
        cross += (x - c) * field.v_px[i] - (y - c) * field.u_px[i];
        radius2 += (x - c) * (x - c) + (y - c) * (y - c);
      }
    }
    // The warp is global, so where the local flow differs from the mean the
    // per-pixel estimate keeps the one-step gradient bias (over-estimate of
    // 10-25 % here; docs/flow-algorithms.md).
    EXPECT_NEAR(cross / radius2, std::sin(angle_rad), 0.3 * angle_rad) << size;
    EXPECT_GT(cross / radius2, std::sin(angle_rad) * 0.9) << size;
  }
}

TEST(LucasKanadeTest, DenseFieldMatchesTranslationPerPixel) {
  LucasKanade lk;
  const testing::Shift shift{0.7, -0.4};
  const auto pair = ShiftedPair(64, shift, 9);
  DenseField field;
  (void)lk.ComputeDense(pair.previous.view(), pair.current.view(), &field);
  int valid = 0;
  int close = 0;
  for (std::size_t i = 0; i < field.valid.size(); ++i) {
    if (field.valid[i] == 0) continue;
    ++valid;
    close += std::hypot(field.u_px[i] - shift.dx_px, field.v_px[i] - shift.dy_px) < 0.2 ? 1 : 0;
  }
  EXPECT_GT(valid, 2500);  // most of the 58 x 58 candidates
  EXPECT_GT(close, 0.95 * valid);
}

// Frames textured in their top half only (rows below `rows` a flat grey).
testing::FramePair TopTextured(testing::Shift shift, int rows) {
  auto pair = ShiftedPair(64, shift, 21);
  for (Image* image : {&pair.previous, &pair.current}) {
    for (int y = rows; y < 64; ++y) {
      for (int x = 0; x < 64; ++x) image->at(x, y) = 128;
    }
  }
  return pair;
}

// Each pixel's window is its own 5 x 5 rows and columns: a pixel is valid only
// where its window reaches texture. With the gradient's one row, that is at
// most 3 rows below the texture's last.
TEST(LucasKanadeTest, APixelsWindowIsItsOwnFiveRows) {
  LucasKanade lk;
  const auto pair = TopTextured({0.4, 0.3}, 32);
  DenseField field;
  const FlowResult r = lk.ComputeDense(pair.previous.view(), pair.current.view(), &field);
  ASSERT_GT(r.valid_pixels, 1000);
  int lowest = -1;
  for (int y = 0; y < field.height; ++y) {
    for (int x = 0; x < field.width; ++x) {
      if (field.valid[static_cast<std::size_t>(y) * field.width + x] != 0)
        lowest = std::max(lowest, y);
    }
  }
  EXPECT_GE(lowest, 31);
  EXPECT_LE(lowest, 31 + 3);
}

// A turn prior too small to warp by (it moves the frame's edge by less than
// half a pixel) leaves the solve as it is without one, and adds nothing: the
// estimate is bit for bit the one without the prior. The texture's top-half
// region makes the rotational response far from zero, so a turn wrongly
// added would show.
TEST(LucasKanadeTest, ATurnPriorTooSmallToWarpByChangesNothing) {
  const auto pair = TopTextured({0.4, 0.3}, 32);
  LucasKanade plain, primed;
  primed.SetTurnPrior(0.005);  // 0.5 * 0.005 * 64 = 0.16 px at the edge
  const FlowResult a = plain.Compute(pair.previous.view(), pair.current.view());
  const FlowResult b = primed.Compute(pair.previous.view(), pair.current.view());
  ASSERT_GT(std::abs(0.005 * b.rotation_dx_px_per_rad), 0.01) << "a wrongly added turn would show";
  EXPECT_EQ(a.dx_px, b.dx_px);
  EXPECT_EQ(a.dy_px, b.dy_px);
}

// The prefilter's kernel is the Gaussian of the configured sigma: its second
// moment is sigma^2 (sampling changes it by 1.2 % at 0.7 px, less when wider).
TEST(LucasKanadeTest, ThePrefiltersKernelHasTheConfiguredSigma) {
  for (const double sigma : {0.7, 1.0, 2.0}) {
    const std::vector<float> k = detail::SampledGaussian(sigma);
    const int r = static_cast<int>(k.size() / 2);
    EXPECT_EQ(r, static_cast<int>(std::ceil(3 * sigma)));
    double sum = 0, second = 0;
    for (int i = -r; i <= r; ++i) {
      sum += k[static_cast<std::size_t>(i + r)];
      second += i * i * k[static_cast<std::size_t>(i + r)];
    }
    EXPECT_NEAR(sum, 1.0, 1e-6);
    EXPECT_NEAR(second / (sigma * sigma), 1.0, 0.02) << sigma;
  }
}

TEST(LucasKanadeTest, EdgeOnlyImageIsRejectedByTheEigenvalueTest) {
  // Vertical stripes: gradient only along u, so every window fails the
  // smaller-eigenvalue test (aperture problem) and nothing is averaged.
  const Image stripes = VerticalStripes(48, 48);
  LucasKanade lk;
  const FlowResult r = lk.Compute(stripes.view(), stripes.view());
  EXPECT_EQ(r.valid_pixels, 0);
  EXPECT_EQ(r.confidence, 0.0);
}

TEST(LucasKanadeTest, SingleLevelSingleStepUnderestimatesLargeShiftsWhichThePyramidFixes) {
  // Documents why the default is a pyramid with 2 iterations per level.
  LucasKanadeOptions plain;
  plain.pyramid_levels = 1;
  plain.iterations = 1;
  LucasKanade single(plain);
  LucasKanade pyramid;
  const testing::Shift shift{1.8, 0.6};
  const auto pair = ShiftedPair(64, shift, 77);
  EXPECT_GT(FlowErrorPx(single.Compute(pair.previous.view(), pair.current.view()), shift), 0.2);
  EXPECT_LT(FlowErrorPx(pyramid.Compute(pair.previous.view(), pair.current.view()), shift), 0.05);
}

TEST(LucasKanadeTest, RejectsBadOptionsNamingTheField) {
  LucasKanadeOptions o;
  o.window_px = 4;
  EXPECT_THAT([&] { LucasKanade{o}; },
              ThrowsMessage<std::invalid_argument>(HasSubstr("window_px odd in 3..31, found 4")));
  o = {};
  o.min_eigenvalue = 0.0;
  EXPECT_THAT([&] { LucasKanade{o}; },
              ThrowsMessage<std::invalid_argument>(HasSubstr("min_eigenvalue > 0")));
  o = {};
  o.pyramid_levels = 0;
  EXPECT_THAT([&] { LucasKanade{o}; },
              ThrowsMessage<std::invalid_argument>(HasSubstr("pyramid_levels in 1..6, found 0")));
  o = {};
  o.iterations = 11;
  EXPECT_THAT([&] { LucasKanade{o}; },
              ThrowsMessage<std::invalid_argument>(HasSubstr("iterations in 1..10, found 11")));
  for (const double sigma : {-0.1, 3.5, std::nan("")}) {
    o = {};
    o.presmooth_sigma_px = sigma;
    EXPECT_THAT([&] { LucasKanade{o}; }, ThrowsMessage<std::invalid_argument>(
                                             HasSubstr("presmooth_sigma_px in [0, 3] px, found")));
  }
}

// The operation count by hand for 64 x 64, window 5, 3 levels, 2 iterations
// (docs/cost-models.md): 82 operations a pixel and iteration (11 + 13 + 9 +
// 10 + 2 x 2 x 5 + 16 + 3); levels of 4096, 1024 and 256 pixels; two
// downsamplings of 14 x 3072 and 14 x 768; conversion 2 x 4096.
TEST(LucasKanadeCost, OperationsAreCountedLevelByLevel) {
  const LucasKanade lk(LucasKanadeOptions{});
  const double by_hand = 2 * 4096 + 2 * 82 * (4096 + 1024 + 256) + 14 * 3072 + 14 * 768;
  EXPECT_EQ(lk.OperationsPerFrame(64, 64), by_hand);
  EXPECT_EQ(by_hand, 943616);
  // 16 x 16: a second level of 8 x 8 (at least window + 2 = 7 px), no third (4 x 4).
  EXPECT_EQ(lk.OperationsPerFrame(16, 16), 2 * 256 + 2 * 82 * (256 + 64) + 14 * (16 * 8 + 8 * 8));
  // The prefilter at 0.7 px: taps to 3 sigma, r = 3, so 7 taps; two passes
  // over two frames at full resolution.
  LucasKanadeOptions filtered;
  filtered.presmooth_sigma_px = 0.7;
  EXPECT_EQ(LucasKanade(filtered).OperationsPerFrame(64, 64), by_hand + 2 * 2 * 7 * 4096);
}

}  // namespace
}  // namespace beeloop::flow
