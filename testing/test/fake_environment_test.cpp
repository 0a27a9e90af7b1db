#include "beeloop/testing/fake_environment.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdlib>

namespace beeloop::testing {
namespace {

CameraSpec Camera(int side_px, int supersample = 1) {
  CameraSpec camera;
  camera.width_px = camera.height_px = side_px;
  camera.fov_deg = 90;
  camera.supersample = supersample;
  return camera;
}

int LargestDifference(const Image& a, const Image& b, int dx, int dy) {
  int largest = 0;
  for (int y = std::max(0, -dy); y < a.height() && y + dy < a.height(); ++y) {
    for (int x = std::max(0, -dx); x < a.width() && x + dx < a.width(); ++x) {
      largest = std::max(largest, std::abs(int(b.at(x, y)) - int(a.at(x + dx, y + dy))));
    }
  }
  return largest;
}

TEST(FakeEnvironmentTest, PixelCentresSeeTheWallThroughAnExactPinhole) {
  FakeEnvironment world;
  const CameraSpec camera = Camera(8);
  Image rgb;
  world.Render(camera, Pose::Planar(0.2, 0, 0.5, 0), &rgb);
  ASSERT_EQ(rgb.channels(), 3);
  const double f = FakeEnvironment::FocalPx(camera);
  EXPECT_DOUBLE_EQ(f, 4.0);  // 90 deg across 8 px
  // Pixel (5, 2): right (5.5 - 4) / f, down (2.5 - 4) / f at 1 m.
  const double level = world.WallLevel(0.2 + 1.5 / f, 0.5 + 1.5 / f);
  EXPECT_EQ(rgb.at(5, 2, 0), static_cast<int>(std::lround(level)));
  EXPECT_EQ(rgb.at(5, 2, 1), rgb.at(5, 2, 0));
  EXPECT_EQ(world.render_count(), 1);
  EXPECT_EQ(world.last_pose().position_world_m.x, 0.2);
}

TEST(FakeEnvironmentTest, MotionOfOnePixelsWorthMovesTheImageOnePixel) {
  FakeEnvironment world;
  const CameraSpec camera = Camera(32, 2);
  const double pixel_m = 1.0 / FakeEnvironment::FocalPx(camera);
  Image a, right, up;
  world.Render(camera, Pose::Planar(0, 0, 0.5, 0), &a);
  world.Render(camera, Pose::Planar(pixel_m, 0, 0.5, 0), &right);
  world.Render(camera, Pose::Planar(0, 0, 0.5 + pixel_m, 0), &up);
  // Channel 0 through at(x, y): compare grey images.
  auto grey = [](const Image& rgb) {
    Image g(rgb.width(), rgb.height(), 1);
    for (int y = 0; y < rgb.height(); ++y) {
      for (int x = 0; x < rgb.width(); ++x) g.at(x, y) = rgb.at(x, y, 0);
    }
    return g;
  };
  EXPECT_LE(LargestDifference(grey(a), grey(right), 1, 0), 1) << "moving +X: the scene moves left";
  EXPECT_LE(LargestDifference(grey(a), grey(up), 0, -1), 1) << "moving up: the scene moves down";
  EXPECT_GT(LargestDifference(grey(a), grey(right), 0, 0), 5) << "the motion must show";
}

TEST(FakeEnvironmentTest, WindIsTheConfiguredOneAndRaysBehindTheWallAreFlat) {
  FakeEnvironmentOptions options;
  options.wind = {{1.5, 0.75, -0.25}};
  options.behind_wall_level = 9;
  FakeEnvironment world(options);
  const Wind w = world.WindAt(3.0, BodyState{});
  EXPECT_EQ(w.velocity_world_mps, (Vec3{1.5, 0.75, -0.25}));
  Image rgb;
  world.Render(Camera(4), Pose::Planar(0, 2.0, 0.5, 0), &rgb);  // Y = 2 m: past the wall at 1 m
  EXPECT_EQ(rgb.at(0, 0, 0), 9);
  EXPECT_EQ(rgb.at(3, 3, 2), 9);
}

}  // namespace
}  // namespace beeloop::testing
