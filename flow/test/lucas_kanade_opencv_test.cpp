#include "beeloop/flow/lucas_kanade_opencv.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>

#include "test_utilities/flow_cases.hpp"

namespace beeloop::flow {
namespace {

using testing::FlowErrorPx;
using ::testing::HasSubstr;
using testing::ShiftAt;
using testing::ShiftedPair;
using ::testing::ThrowsMessage;

class LucasKanadeOpenCvSizeTest : public ::testing::TestWithParam<int> {};

TEST_P(LucasKanadeOpenCvSizeTest, RecoversExactSubpixelTranslations) {
  const int size = GetParam();
  LucasKanadeOpenCvOptions options;
  options.grid_step_px = size >= 256 ? 2 : 1;  // keeps the test quick
  LucasKanadeOpenCv lk(options);
  const double bound = size <= 32 ? 0.1 : 0.05;
  for (const double magnitude : {0.0, 0.25, 1.0, 2.0}) {
    for (int direction = 0; direction < 8; direction += 2) {
      const auto shift = ShiftAt(magnitude, direction);
      const auto pair = ShiftedPair(size, shift, 100 + direction);
      const FlowResult r = lk.Compute(pair.previous.view(), pair.current.view());
      EXPECT_LE(FlowErrorPx(r, shift), bound) << "size " << size << " |d| " << magnitude;
      EXPECT_GT(r.confidence, 0.9);
    }
  }
}

INSTANTIATE_TEST_SUITE_P(Sizes, LucasKanadeOpenCvSizeTest, ::testing::Values(32, 64, 128, 256));

TEST(LucasKanadeOpenCvTest, GridStepSetsTheNumberOfTrackedPointsAndTheDenseMask) {
  LucasKanadeOpenCvOptions options;
  options.grid_step_px = 4;
  options.margin_px = 2;
  LucasKanadeOpenCv lk(options);
  const auto pair = ShiftedPair(32, {0.5, 0.25}, 6);
  DenseField field;
  const FlowResult r = lk.ComputeDense(pair.previous.view(), pair.current.view(), &field);
  // Points at 2, 6, ..., 26 (7 per axis).
  EXPECT_LE(r.valid_pixels, 49);
  EXPECT_GT(r.valid_pixels, 40);
  for (int y = 0; y < 32; ++y) {
    for (int x = 0; x < 32; ++x) {
      if ((x - 2) % 4 != 0 || (y - 2) % 4 != 0 || x > 26 || y > 26) {
        ASSERT_EQ(field.valid[static_cast<std::size_t>(y * 32 + x)], 0) << x << "," << y;
      }
    }
  }
  EXPECT_NEAR(r.dx_px, 0.5, 0.1);
  EXPECT_NEAR(r.dy_px, 0.25, 0.1);
}

// grid_points tracks the same grid at every size: N x N points, spaced
// size / N, the grid grid_step_px = size / N gives, with the same result.
TEST(LucasKanadeOpenCvTest, GridPointsTracksAsManyPointsAtEverySize) {
  for (const int size : {32, 64, 128}) {
    LucasKanadeOpenCvOptions by_count;
    by_count.grid_points = 8;
    LucasKanadeOpenCvOptions by_step;
    by_step.grid_step_px = size / 8;
    const auto pair = ShiftedPair(size, {0.5, -0.25}, 8);
    DenseField a, b;
    const FlowResult ra =
        LucasKanadeOpenCv(by_count).ComputeDense(pair.previous.view(), pair.current.view(), &a);
    const FlowResult rb =
        LucasKanadeOpenCv(by_step).ComputeDense(pair.previous.view(), pair.current.view(), &b);
    EXPECT_EQ(std::count(a.valid.begin(), a.valid.end(), 1) +
                  std::count(a.valid.begin(), a.valid.end(), 0),
              size * size);
    EXPECT_EQ(a.valid, b.valid) << size;
    EXPECT_EQ(ra.dx_px, rb.dx_px) << size;
    EXPECT_LE(ra.valid_pixels, 64);
    EXPECT_GT(ra.valid_pixels, 48) << size;
    EXPECT_EQ(LucasKanadeOpenCv(by_count).OperationsPerFrame(size, size),
              LucasKanadeOpenCv(by_step).OperationsPerFrame(size, size));
  }
  LucasKanadeOpenCvOptions o;
  o.grid_points = 2000;
  EXPECT_THAT([&] { LucasKanadeOpenCv{o}; },
              ThrowsMessage<std::invalid_argument>(HasSubstr("grid_points in 0..1024")));
}

TEST(LucasKanadeOpenCvTest, ErrorLimitDropsPoints) {
  LucasKanadeOpenCvOptions strict;
  strict.max_error_level = 1e-6;  // cv err is > 0 for any real subpixel shift
  LucasKanadeOpenCv lk(strict);
  LucasKanadeOpenCv loose;
  const auto pair = ShiftedPair(32, {0.5, 0.0}, 7);
  EXPECT_LT(lk.Compute(pair.previous.view(), pair.current.view()).valid_pixels,
            loose.Compute(pair.previous.view(), pair.current.view()).valid_pixels);
}

TEST(LucasKanadeOpenCvTest, RejectsBadOptionsNamingTheField) {
  LucasKanadeOpenCvOptions o;
  o.window_px = 20;
  EXPECT_THAT([&] { LucasKanadeOpenCv{o}; },
              ThrowsMessage<std::invalid_argument>(HasSubstr("window_px odd in 3..63")));
  o = {};
  o.grid_step_px = 0;
  EXPECT_THAT([&] { LucasKanadeOpenCv{o}; },
              ThrowsMessage<std::invalid_argument>(HasSubstr("grid_step_px in 1..64")));
  o = {};
  o.pyramid_levels = 9;
  EXPECT_THAT([&] { LucasKanadeOpenCv{o}; },
              ThrowsMessage<std::invalid_argument>(HasSubstr("pyramid_levels in 0..8")));
  o = {};
  o.epsilon_px = 0.0;
  EXPECT_THAT([&] { LucasKanadeOpenCv{o}; },
              ThrowsMessage<std::invalid_argument>(HasSubstr("epsilon_px > 0")));
}

}  // namespace
}  // namespace beeloop::flow
