// The harness on the bundled plugins: what it reports must agree with what
// the plugins are known to do (flow of a known shift, hover thrust, a plant
// held at hover) and with the run's own checks (schema, slot, lifecycle).

#include "beeloop/testing/plugin_harness.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cstdlib>

#include "beeloop/testing/fake_environment.hpp"
#include "beeloop/testing/frames.hpp"
#include "beeloop/testing/temp_dir.hpp"

namespace beeloop::testing {
namespace {

using ::testing::DoubleNear;
using ::testing::HasSubstr;
using ::testing::ThrowsMessage;

class PluginHarnessTest : public ::testing::Test {
 protected:
  void SetUp() override { ::unsetenv("BEELOOP_PLUGIN_PATH"); }
  const std::filesystem::path folder_ = BundledPluginDirectory();
};

TEST_F(PluginHarnessTest, LoadsAClassWithItsDefaultsAndTheGivenValues) {
  auto flow = LoadPlugin<IFlow>(folder_, "lucas_kanade", {"window_px=7"});
  ASSERT_NE(flow.component, nullptr);
  EXPECT_EQ(flow.info.slot, "flow");
  EXPECT_EQ(flow.component->name(), "lucas_kanade");
  EXPECT_EQ(flow.params.GetInt("window_px"), 7);
  EXPECT_NE(flow.params.Origin("window_px"), "default");  // given, not filled in
  EXPECT_EQ(flow.info.library_path.parent_path(), std::filesystem::canonical(folder_));
}

TEST_F(PluginHarnessTest, RefusesWhatARunRefuses) {
  EXPECT_THAT([&] { (void)LoadPlugin<IFlow>(folder_, "no_such_flow"); },
              ThrowsMessage<PluginError>(HasSubstr("no_such_flow")));
  EXPECT_THAT([&] { (void)LoadPlugin<IFlow>(folder_, "planar_body"); },
              ThrowsMessage<PluginError>(HasSubstr("planar_body")));
  EXPECT_THAT([&] { (void)LoadPlugin<IFlow>(folder_, "lucas_kanade", {"window_px=banana"}); },
              ThrowsMessage<ConfigError>(HasSubstr("window_px")));
}

TEST_F(PluginHarnessTest, RunFlowMeasuresAKnownShiftAndStopsTheComponent) {
  auto flow = LoadPlugin<IFlow>(folder_, "lucas_kanade");
  const MovingTexture scene(11, 64, 64, {0.4, -0.3}, 0.01);
  const auto estimates = RunFlow(flow, HoverContext(), scene.Frames(4));
  ASSERT_EQ(estimates.size(), 4U);
  EXPECT_EQ(estimates[0].confidence, 0);
  for (std::size_t k = 1; k < 4; ++k) {
    EXPECT_THAT(estimates[k].flow_x_px_per_s, DoubleNear(40, 2));
    EXPECT_THAT(estimates[k].flow_y_px_per_s, DoubleNear(-30, 2));
    EXPECT_DOUBLE_EQ(estimates[k].time_s, 0.01 * double(k));
  }
  EXPECT_EQ(flow.component->state(), LifecycleState::kStopped);
}

TEST_F(PluginHarnessTest, RunControllerHandsOverTheGainBeforeStart) {
  auto controller = LoadPlugin<IController>(folder_, "hover_controller");
  ASSERT_TRUE(controller.component->WantsFlowGainCalibration());
  const FlowGain gain{-20, 25, 0, 0};
  const auto commands = RunController(controller, HoverContext(), HoverInputs(3, 0.01), gain);
  ASSERT_EQ(commands.size(), 3U);
  EXPECT_EQ(controller.component->Gain()->lateral_px_per_s_per_mps, -20);
  EXPECT_EQ(controller.component->Gain()->vertical_px_per_s_per_mps, 25);
  EXPECT_THAT(commands[0].thrust_N, DoubleNear(500e-6 * 9.81, 1e-9));  // at rest: the weight
}

TEST_F(PluginHarnessTest, RunPlantHoldsTheCommandOverPlantSteps) {
  auto plant = LoadPlugin<IPlant>(folder_, "planar_body");
  const PlantRun hover =
      RunPlant(plant, HoverContext(), Command::Planar(500e-6 * 9.81, 0), Wind{}, 1000);
  EXPECT_EQ(hover.status, PlantStatus::kOk);
  ASSERT_EQ(hover.states.size(), 1000U);
  EXPECT_EQ(hover.initial.position_world_m.z, 0.5);
  EXPECT_THAT(hover.states.back().position_world_m.z, DoubleNear(0.5, 1e-9));
  const PlantRun fall = RunPlant(plant, HoverContext(), {}, Wind{}, 100000);
  EXPECT_EQ(fall.status, PlantStatus::kHitGround) << fall.status_message;
  EXPECT_LT(fall.states.size(), 100000U) << "a run ends at the first status that is not ok";
}

TEST_F(PluginHarnessTest, RunSensorTakesOneFramePerPoseThroughTheEnvironment) {
  auto sensor = LoadPlugin<ISensor>(folder_, "virtual_firefly", {"resolution_px=32"});
  FakeEnvironment world;
  const auto frames = RunSensor(sensor, HoverContext(), world,
                                {Pose::Planar(0, 0, 0.5, 0), Pose::Planar(0.01, 0, 0.5, 0)});
  ASSERT_EQ(frames.size(), 2U);
  EXPECT_EQ(world.render_count(), 2);
  EXPECT_EQ(world.last_pose().position_world_m.x, 0.01);
  EXPECT_EQ(frames[1].image.channels(), 1);
  EXPECT_DOUBLE_EQ(frames[1].time_s, 0.01);
}

TEST_F(PluginHarnessTest, AStepThatThrowsStillStopsTheComponent) {
  auto flow = LoadPlugin<IFlow>(folder_, "lucas_kanade");
  EXPECT_THAT(
      [&] {
        (void)RunLifecycle(
            *flow.component, flow.params, HoverContext(), 3, [] {},
            [&](int k) -> int {
              if (k == 1) throw std::runtime_error("step 1 failed");
              return k;
            });
      },
      ThrowsMessage<std::runtime_error>(HasSubstr("step 1 failed")));
  EXPECT_EQ(flow.component->state(), LifecycleState::kStopped);
}

}  // namespace
}  // namespace beeloop::testing
