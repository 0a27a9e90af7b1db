#include "beeloop/testing/frames.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>

namespace beeloop::testing {
namespace {

bool SameBytes(const Image& a, const Image& b) {
  return a.width() == b.width() && a.height() == b.height() && a.channels() == b.channels() &&
         std::equal(a.data(), a.data() + a.size_bytes(), b.data());
}

TEST(MovingTextureTest, FrameKIsTheTextureMovedKTimesTheShift) {
  const MovingTexture scene(5, 24, 16, {0.25, -0.5}, 0.02);
  const flow::SyntheticTexture texture(5);
  const std::vector<SensorFrame> frames = scene.Frames(4);
  ASSERT_EQ(frames.size(), 4U);
  for (int k = 0; k < 4; ++k) {
    SCOPED_TRACE(k);
    EXPECT_DOUBLE_EQ(frames[k].time_s, 0.02 * k);
    EXPECT_TRUE(frames[k].fresh);
    EXPECT_TRUE(std::isnan(frames[k].exposure_time_s));
    EXPECT_TRUE(SameBytes(frames[k].image, texture.Render(24, 16, 0.25 * k, -0.5 * k)));
  }
  EXPECT_DOUBLE_EQ(scene.flow_x_px_per_s(), 12.5);
  EXPECT_DOUBLE_EQ(scene.flow_y_px_per_s(), -25);
}

TEST(MovingTextureTest, AnIntegerShiftMovesThePixels) {
  const MovingTexture scene(9, 20, 20, {2, 1}, 0.01);
  const Image a = scene.Frame(0).image, b = scene.Frame(1).image;
  for (int y = 0; y + 1 < 20; ++y) {
    for (int x = 0; x + 2 < 20; ++x) ASSERT_EQ(b.at(x + 2, y + 1), a.at(x, y));
  }
}

TEST(FramesTest, ShiftedPairAndTexturelessImages) {
  const FramePair pair = ShiftedPair(16, {1, 0}, 3);
  EXPECT_TRUE(SameBytes(pair.previous, flow::SyntheticTexture(3).Render(16, 16)));
  EXPECT_TRUE(SameBytes(pair.current, flow::SyntheticTexture(3).Render(16, 16, 1, 0)));
  const Image flat = ConstantImage(5, 4, 77);
  EXPECT_EQ(flat.at(4, 3), 77);
  const Image stripes = VerticalStripes(8, 3);
  EXPECT_EQ(stripes.at(5, 0), stripes.at(5, 2));  // constant along v
  EXPECT_NE(stripes.at(1, 0), stripes.at(3, 0));
  const Shift s = ShiftAt(2.0, 0);
  EXPECT_NEAR(std::hypot(s.dx_px, s.dy_px), 2.0, 1e-12);
  EXPECT_GT(s.dy_px, 0);  // half a step off the u axis
  EXPECT_EQ(FrameOf(flat, 0.5).time_s, 0.5);
}

}  // namespace
}  // namespace beeloop::testing
