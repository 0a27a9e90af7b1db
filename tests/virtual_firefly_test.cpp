// The virtual_firefly plugin's array modes through the plugin boundary: what
// camera it asks the environment for, the frame it returns (size, focal
// lengths) in every M x N binning of the FireflySmall, and the parameters it
// refuses. The model's arithmetic is tested in sensors/test/firefly_model_test.cpp.

#include <fmt/format.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <numbers>
#include <string>
#include <vector>

#include "beeloop/core/plugin_loader.hpp"
#include "beeloop/core/sensor.hpp"
#include "beeloop/testing/fake_environment.hpp"
#include "beeloop/testing/parameter_error.hpp"
#include "beeloop/testing/plugin_harness.hpp"

namespace beeloop::testing {
namespace {

using ::testing::AllOf;
using ::testing::HasSubstr;

class VirtualFireflyTest : public ::testing::Test {
 protected:
  void SetUp() override { ::unsetenv("BEELOOP_PLUGIN_PATH"); }
  const std::filesystem::path folder_ = BundledPluginDirectory();
};

double Deg(double rad) { return rad * 180.0 / std::numbers::pi; }

TEST_F(VirtualFireflyTest, AllSixteenFireflySmallModes) {
  for (const int m : {1, 2, 4, 8}) {
    for (const int n : {1, 2, 4, 8}) {
      const std::string what = fmt::format("M {} N {}", m, n);
      auto sensor =
          LoadPlugin<ISensor>(folder_, "virtual_firefly",
                              {"array=firefly_small", fmt::format("bin_rows={}", m),
                               fmt::format("bin_cols={}", n), "fov_deg=90", "supersample=1"});
      FakeEnvironment world;
      const auto frames =
          RunSensor(sensor, HoverContext(), world, {beeloop::Pose::Planar(0, 0, 0.5, 0)});
      ASSERT_EQ(frames.size(), 1U) << what;
      // The environment renders the physical array: 256 columns x 128 rows of
      // square pixels, 90 deg across the columns.
      EXPECT_EQ(world.last_camera().width_px, 256) << what;
      EXPECT_EQ(world.last_camera().height_px, 128) << what;
      EXPECT_EQ(world.last_camera().fov_deg, 90.0) << what;
      const SensorFrame& frame = frames[0];
      EXPECT_EQ(frame.image.width(), 256 / n) << what;
      EXPECT_EQ(frame.image.height(), 128 / m) << what;
      EXPECT_EQ(frame.image.channels(), 1) << what;
      // f = 128 px across 256 columns at 90 deg; in superpixels f/N and f/M.
      EXPECT_DOUBLE_EQ(frame.focal_x_px, 128.0 / n) << what;
      EXPECT_DOUBLE_EQ(frame.focal_y_px, 128.0 / m) << what;
      EXPECT_NEAR(Deg(2.0 * std::atan(0.5 * frame.image.width() / frame.focal_x_px)), 90.0, 1e-9)
          << what;
      EXPECT_NEAR(Deg(2.0 * std::atan(0.5 * frame.image.height() / frame.focal_y_px)),
                  Deg(2.0 * std::atan(0.5)), 1e-9)
          << what;
    }
  }
}

// The square array keeps its behaviour: resolution_px x resolution_px, one
// focal length per axis divided by that axis' binning.
TEST_F(VirtualFireflyTest, SquareArrayIsTheDefault) {
  auto sensor = LoadPlugin<ISensor>(folder_, "virtual_firefly",
                                    {"resolution_px=32", "bin_rows=2", "bin_cols=4", "fov_deg=90"});
  EXPECT_EQ(sensor.params.GetString("array"), "square");
  FakeEnvironment world;
  const auto frames =
      RunSensor(sensor, HoverContext(), world, {beeloop::Pose::Planar(0, 0, 0.5, 0)});
  ASSERT_EQ(frames.size(), 1U);
  EXPECT_EQ(world.last_camera().width_px, 32);
  EXPECT_EQ(world.last_camera().height_px, 32);
  EXPECT_EQ(frames[0].image.width(), 8);
  EXPECT_EQ(frames[0].image.height(), 16);
  EXPECT_DOUBLE_EQ(frames[0].focal_x_px, 16.0 / 4);
  EXPECT_DOUBLE_EQ(frames[0].focal_y_px, 16.0 / 2);
}

// A binned frame is the superpixel mean of the same scene: on a wall seen
// through the chip, the 2 x 4 frame's mean over a region matches the 1 x 1
// frame's mean over the same pixels to within the ADC's rounding.
TEST_F(VirtualFireflyTest, BinnedFrameIsTheSuperpixelMeanOfTheScene) {
  auto full =
      LoadPlugin<ISensor>(folder_, "virtual_firefly", {"array=firefly_small", "supersample=1"});
  auto binned =
      LoadPlugin<ISensor>(folder_, "virtual_firefly",
                          {"array=firefly_small", "bin_rows=2", "bin_cols=4", "supersample=1"});
  FakeEnvironment world;
  const Image a =
      RunSensor(full, HoverContext(), world, {beeloop::Pose::Planar(0, 0, 0.5, 0)})[0].image;
  const Image b =
      RunSensor(binned, HoverContext(), world, {beeloop::Pose::Planar(0, 0, 0.5, 0)})[0].image;
  ASSERT_EQ(b.width(), 64);
  ASSERT_EQ(b.height(), 64);
  double worst = 0;
  for (int oy = 0; oy < 64; ++oy) {
    for (int ox = 0; ox < 64; ++ox) {
      double sum = 0;
      for (int dy = 0; dy < 2; ++dy) {
        for (int dx = 0; dx < 4; ++dx) sum += a.at(4 * ox + dx, 2 * oy + dy);
      }
      worst = std::max(worst, std::abs(sum / 8.0 - b.at(ox, oy)));
    }
  }
  // Each full-resolution pixel is rounded to a whole code (<= 0.5), the binned
  // mean once (<= 0.5).
  EXPECT_LE(worst, 1.0);
}

TEST_F(VirtualFireflyTest, RefusesBinningsTheChipDoesNotHave) {
  for (const char* key : {"bin_rows", "bin_cols"}) {
    for (const int bad : {3, 5, 6, 7}) {
      auto sensor = LoadPlugin<ISensor>(folder_, "virtual_firefly",
                                        {"array=firefly_small", fmt::format("{}={}", key, bad)});
      FakeEnvironment world;
      EXPECT_THAT(
          [&] {
            (void)RunSensor(sensor, HoverContext(), world, {beeloop::Pose::Planar(0, 0, 0.5, 0)});
          },
          ThrowsParameterError(
              key, AllOf(HasSubstr("1, 2, 4, 8"), HasSubstr(fmt::format("got {}", bad)))))
          << key << " " << bad;
    }
    // Outside [1, 8] the schema itself refuses, naming the key.
    EXPECT_THAT(
        [&] { (void)LoadPlugin<ISensor>(folder_, "virtual_firefly", {fmt::format("{}=16", key)}); },
        ::testing::ThrowsMessage<ConfigError>(HasSubstr(key)));
  }
  EXPECT_THAT([&] { (void)LoadPlugin<ISensor>(folder_, "virtual_firefly", {"array=firefly"}); },
              ::testing::ThrowsMessage<ConfigError>(
                  AllOf(HasSubstr("array"), HasSubstr("square, firefly_small"))));
}

// fov_deg sets the lens; fov_y_deg, when given, must be what the array's
// square pixels make of it.
TEST_F(VirtualFireflyTest, GivenVerticalFieldOfViewMustAgreeWithTheGeometry) {
  FakeEnvironment world;
  for (const char* ok : {"fov_y_deg=53.13", "fov_y_deg=0"}) {
    auto sensor =
        LoadPlugin<ISensor>(folder_, "virtual_firefly", {"array=firefly_small", "fov_deg=90", ok});
    EXPECT_NO_THROW(
        (void)RunSensor(sensor, HoverContext(), world, {beeloop::Pose::Planar(0, 0, 0.5, 0)}))
        << ok;
  }
  auto wrong = LoadPlugin<ISensor>(folder_, "virtual_firefly",
                                   {"array=firefly_small", "fov_deg=90", "fov_y_deg=60"});
  EXPECT_THAT(
      [&] { (void)RunSensor(wrong, HoverContext(), world, {beeloop::Pose::Planar(0, 0, 0.5, 0)}); },
      ThrowsParameterError("fov_y_deg", AllOf(HasSubstr("53.1301"), HasSubstr("60"))));
  // A square array's vertical field of view is its horizontal one.
  auto square = LoadPlugin<ISensor>(folder_, "virtual_firefly", {"fov_deg=70", "fov_y_deg=53"});
  EXPECT_THAT(
      [&] {
        (void)RunSensor(square, HoverContext(), world, {beeloop::Pose::Planar(0, 0, 0.5, 0)});
      },
      ThrowsParameterError("fov_y_deg", HasSubstr("70.0000")));
}

}  // namespace
}  // namespace beeloop::testing
