// The full pose through the real renderer and sensor: a roll about the optical axis turns
// the image, and a sensor mounted to look down sees the meadow's ground, not its horizon.
#include <fmt/format.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <numbers>

#include "beeloop/core/environment.hpp"
#include "beeloop/core/plugin_loader.hpp"
#include "beeloop/core/sensor.hpp"
#include "beeloop/testing/files.hpp"
#include "beeloop/testing/parameter_error.hpp"
#include "beeloop/testing/plugin_harness.hpp"
#include "beeloop/testing/temp_dir.hpp"

namespace beeloop::testing {
namespace {

constexpr double kDeg = std::numbers::pi / 180;

class RenderAttitudeTest : public ::testing::Test {
 protected:
  void SetUp() override { ::unsetenv("BEELOOP_PLUGIN_PATH"); }
  static CameraSpec Camera(int size) {
    CameraSpec c;
    c.width_px = c.height_px = size;
    c.fov_deg = 90;
    c.supersample = 2;
    return c;
  }
  /// Mean over the RGB channels of each pixel (the grey level).
  static double Grey(const Image& rgb, int x, int y) {
    return (rgb.at(x, y, 0) + rgb.at(x, y, 1) + rgb.at(x, y, 2)) / 3.0;
  }
  const std::filesystem::path folder_ = BundledPluginDirectory();
};

TEST_F(RenderAttitudeTest, RollingTheCameraAboutItsOpticalAxisTurnsTheImage) {
  auto meadow = LoadPlugin<IEnvironment>(folder_, "meadow");
  constexpr int kSize = 64;
  // Two attitudes out of the X-Z plane: looking straight down at the ground from 0.6 m, and
  // rolled, pitched down and yawed, looking obliquely at it (docs/environment.md gives the
  // figures at grazing views, where the rasteriser is not invariant under the turn).
  const Quaternion down = kHoverOrientation * Quaternion::FromRollPitchYaw(0, -90 * kDeg, 0);
  const Quaternion oblique =
      kHoverOrientation * Quaternion::FromRollPitchYaw(10 * kDeg, -60 * kDeg, -20 * kDeg);
  for (const Quaternion& q : {down, oblique}) {
    const Pose straight{{0.1, -0.2, 0.6}, q};
    // Turned by +90 deg about its own optical axis z.
    const Pose rolled{straight.position_world_m,
                      q * Quaternion::FromAxisAngle({0, 0, 1}, 90 * kDeg)};
    const auto images = RunEnvironment(meadow, HoverContext(), Camera(kSize), {straight, rolled});
    // The sensor's x (image up) turns towards its -y (image left): what sat at image offset
    // (a, b) from the centre, right and down, now sits at (b, -a). On an even grid that maps
    // pixel (x, y) to (y, kSize - 1 - x) exactly. Compared within the centre's disc (the
    // corners see different parts of the world).
    double sum_sq = 0, spread = 0;
    int n = 0;
    for (int y = 0; y < kSize; ++y) {
      for (int x = 0; x < kSize; ++x) {
        const double a = x + 0.5 - kSize / 2.0, b = y + 0.5 - kSize / 2.0;
        if (a * a + b * b > 0.2 * kSize * kSize) continue;
        const double d = Grey(images[1], y, kSize - 1 - x) - Grey(images[0], x, y);
        sum_sq += d * d;
        spread += std::abs(Grey(images[0], x, y) - Grey(images[0], kSize - 1 - x, y));
        ++n;
      }
    }
    EXPECT_LT(std::sqrt(sum_sq / n), 0.05);
    EXPECT_GT(spread / n, 3.0) << "the view has texture, so a wrong turn would show";
  }
}

/// The meadow's sky and ground texture over flat ground at Z = 0 with no flowers, so that the
/// horizon is where the geometry puts it: sky above (blue over green), ground below.
std::filesystem::path FlatMeadow(const std::filesystem::path& dir) {
  const std::string m = (DataDirectory() / "scenes" / "meadow").string();
  std::string yaml = "ambient: 0.5\nsun_direction: [0.3, -0.5, 0.8]\nsky:\n  faces:\n";
  for (const char* face : {"pos_x", "neg_x", "pos_y", "neg_y", "pos_z", "neg_z"}) {
    yaml += fmt::format("    {0}: {1}/sky_{0}.png\n", face, m);
  }
  yaml += fmt::format(
      "ground:\n  height_map: {0}/ground_height.png\n  texture: {0}/ground_texture.png\n"
      "  size_m: [60.0, 60.0]\n  center_m: [0.0, 0.0]\n  height_scale_m: 0.0\n  base_m: 0.0\n"
      "  grid: [9, 9]\n  texture_tile_m: 4.0\n",
      m);
  return WriteFile(dir / "flat_meadow.yaml", yaml);
}

TEST_F(RenderAttitudeTest, ASensorMountedToLookDownSeesTheGroundNotTheHorizon) {
  // On the planar body at hover, 0.5 m up, mounted 5 mm up the lift axis, pitched -90 deg.
  auto sensor = LoadPlugin<ISensor>(
      folder_, "virtual_firefly",
      {"resolution_px=64", "mount_rpy_deg=[0, -90, 0]", "mount_position_mm=[5, 0, 0]"});
  sensor.component->Configure(sensor.params);
  const Pose body = Pose::Planar(0, 0, 0.5, 0);
  const Pose pose = ISensor::Mounted(body, sensor.component->Mount());
  // 5 mm up, looking along -Z, image up along the body's camera axis (+Y).
  EXPECT_NEAR(pose.position_world_m.z, 0.505, 1e-15);
  EXPECT_NEAR(pose.orientation.AxisZ().z, -1, 1e-15);
  EXPECT_NEAR(pose.orientation.AxisX().y, 1, 1e-15);
  const TempDir dir("render_attitude");
  auto meadow =
      LoadPlugin<IEnvironment>(folder_, "meadow", {"scene=" + FlatMeadow(dir.path()).string()});
  meadow.component->Configure(meadow.params);
  meadow.component->Start(HoverContext());
  Image forward, down;
  meadow.component->Render(Camera(64), body, &forward);
  meadow.component->Render(Camera(64), pose, &down);
  const auto frames = RunSensor(sensor, HoverContext(), *meadow.component, {pose});
  meadow.component->Stop();
  // Sky pixels are bluer than green; the ground's are greener than blue.
  const auto sky_fraction = [](const Image& rgb, int y0, int y1) {
    int sky = 0;
    for (int y = y0; y < y1; ++y) {
      for (int x = 0; x < rgb.width(); ++x) sky += rgb.at(x, y, 2) > rgb.at(x, y, 1);
    }
    return static_cast<double>(sky) / ((y1 - y0) * rgb.width());
  };
  // Looking along the horizon the upper half is sky and the lower half ground (the test can
  // tell them apart); looking down, no pixel is sky.
  EXPECT_GT(sky_fraction(forward, 0, 30), 0.99);
  EXPECT_LT(sky_fraction(forward, 34, 64), 0.01);
  EXPECT_EQ(sky_fraction(down, 0, 64), 0.0);
  // The ground's texture is in the view, and in the sensor's 8-bit image.
  double sum = 0, sum_sq = 0;
  for (int y = 0; y < 64; ++y) {
    for (int x = 0; x < 64; ++x) {
      sum += Grey(down, x, y);
      sum_sq += Grey(down, x, y) * Grey(down, x, y);
    }
  }
  const double mean = sum / (64 * 64);
  EXPECT_GT(std::sqrt(sum_sq / (64 * 64) - mean * mean), 5.0);
  ASSERT_EQ(frames.size(), 1U);
  double roughness = 0;
  for (int x = 1; x < 64; ++x) {
    roughness += std::abs(frames[0].image.at(x, 32) - frames[0].image.at(x - 1, 32));
  }
  EXPECT_GT(roughness / 63, 1.0);
}

TEST_F(RenderAttitudeTest, TheDefaultMountIsTheBodysOwnCameraBitForBit) {
  auto sensor = LoadPlugin<ISensor>(folder_, "virtual_firefly", {"resolution_px=32"});
  sensor.component->Configure(sensor.params);
  const Pose body = Pose::Planar(0.3, 0, 0.7, 0.2);
  const Pose pose = ISensor::Mounted(body, sensor.component->Mount());
  EXPECT_EQ(pose.position_world_m, body.position_world_m);
  EXPECT_EQ(pose.orientation, body.orientation);
  EXPECT_EQ(pose.planar_psi_rad, 0.2);
  EXPECT_THAT(
      [&] {
        auto bad = LoadPlugin<ISensor>(folder_, "virtual_firefly", {"mount_rpy_deg=[0, 90]"});
        bad.component->Configure(bad.params);
      },
      ThrowsParameterError("mount_rpy_deg", ::testing::HasSubstr("expected 3 numbers, found 2")));
}

}  // namespace
}  // namespace beeloop::testing
