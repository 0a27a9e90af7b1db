#pragma once
/// Runs one plugin the way the scheduler does, for a plugin's unit tests:
/// load it from the folder it was built into (its descriptor, class index and
/// parameter schema checked as `beeloop run` checks them), then Configure,
/// Start with a given RunContext, Step, and Stop.
///
///   auto flow = beeloop::testing::LoadPlugin<beeloop::IFlow>(PLUGIN_DIR, "my_flow",
///                                                          {"window_px=7"});
///   const beeloop::testing::MovingTexture scene(1, 64, 64, {0.5, 0}, 0.01);
///   auto estimates = beeloop::testing::RunFlow(flow, beeloop::testing::HoverContext(),
///                                              scene.Frames(10));

#include <cmath>
#include <cstdint>
#include <filesystem>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include "beeloop/core/config.hpp"
#include "beeloop/core/controller.hpp"
#include "beeloop/core/environment.hpp"
#include "beeloop/core/flow.hpp"
#include "beeloop/core/imu.hpp"
#include "beeloop/core/plant.hpp"
#include "beeloop/core/plugin_loader.hpp"
#include "beeloop/core/sensor.hpp"
#include "beeloop/testing/controller_inputs.hpp"

namespace beeloop::testing {

/// A plugin instance and its parameters, validated against its own schema.
template <typename Interface>
struct LoadedPlugin {
  PluginPtr<Interface> component;  ///< keeps its library loaded
  ParameterSet params;             ///< the declared defaults with the test's KEY=VALUE applied
  ClassInfo info;                  ///< slot, name, schema and the library it came from
};

/// Loads the class `name` of Interface's slot, searching `folder` first (then
/// BEELOOP_PLUGIN_PATH and the bundled plugins, as a run does), and validates
/// `key_values` ("KEY=VALUE", values in YAML as after --set) against the
/// class's declared parameters, defaults filled in. Throws PluginError when the
/// class is not found or does not load, ConfigError for a bad KEY=VALUE.
template <typename Interface>
LoadedPlugin<Interface> LoadPlugin(const std::filesystem::path& folder, const std::string& name,
                                   const std::vector<std::string>& key_values = {}) {
  PluginLoader loader;
  loader.PrependSearchFolders({std::filesystem::absolute(folder)}, "LoadPlugin");
  const ClassInfo& info = loader.Find(Interface::kSlot, name);
  ParameterSet params = ValidateKeyValueParameters(key_values, "LoadPlugin", info);
  return {loader.Create<Interface>(name), std::move(params), info};
}

/// The hover job's timing (configs/hover.yaml: 100 Hz loop, 10 kHz plant),
/// virtual clock, with `seed` as the component's own seed.
inline RunContext HoverContext(std::uint64_t seed = 1) {
  RunContext context;
  context.loop_period_s = 0.01;
  context.plant_step_s = 1e-4;
  context.seed = seed;
  context.real_time = false;
  return context;
}

/// Configure(params), `before_start()` (where a controller takes its flow
/// gain), Start(context), `step(k)` for k = 0 .. count - 1, Stop(): the
/// scheduler's order. Returns what each step returned. Stop runs also when a
/// step throws, as in a run, and the exception then goes on to the test.
template <typename ComponentType, typename BeforeStart, typename StepFn>
auto RunLifecycle(ComponentType& component, const ParameterSet& params, const RunContext& context,
                  int count, BeforeStart before_start, StepFn step)
    -> std::vector<std::invoke_result_t<StepFn&, int>> {
  std::vector<std::invoke_result_t<StepFn&, int>> results;
  component.Configure(params);
  before_start();
  component.Start(context);
  try {
    for (int k = 0; k < count; ++k) results.push_back(step(k));
  } catch (...) {
    component.Stop();
    throw;
  }
  component.Stop();
  return results;
}

/// A flow plugin over `frames` in order: one estimate per frame.
inline std::vector<FlowEstimate> RunFlow(IFlow& flow, const ParameterSet& params,
                                         const RunContext& context,
                                         const std::vector<SensorFrame>& frames) {
  return RunLifecycle(
      flow, params, context, static_cast<int>(frames.size()), [] {},
      [&](int k) { return flow.Step(frames[static_cast<std::size_t>(k)]); });
}
inline std::vector<FlowEstimate> RunFlow(LoadedPlugin<IFlow>& flow, const RunContext& context,
                                         const std::vector<SensorFrame>& frames) {
  return RunFlow(*flow.component, flow.params, context, frames);
}

/// A controller over `inputs`: one command per input. When it asks for the
/// calibration pan (WantsFlowGainCalibration), `gain` is handed to it between
/// Configure and Start, as the scheduler hands over the measured G and H.
inline std::vector<Command> RunController(IController& controller, const ParameterSet& params,
                                          const RunContext& context,
                                          const std::vector<ControlInput>& inputs,
                                          const FlowGain& gain = TypicalFlowGain()) {
  return RunLifecycle(
      controller, params, context, static_cast<int>(inputs.size()),
      [&] {
        if (controller.WantsFlowGainCalibration()) controller.SetFlowGain(gain);
      },
      [&](int k) { return controller.Step(inputs[static_cast<std::size_t>(k)]); });
}
inline std::vector<Command> RunController(LoadedPlugin<IController>& controller,
                                          const RunContext& context,
                                          const std::vector<ControlInput>& inputs,
                                          const FlowGain& gain = TypicalFlowGain()) {
  return RunController(*controller.component, controller.params, context, inputs, gain);
}

/// A sensor taking one frame per pose through `environment` (which must be
/// running, as FakeEnvironment is), frame k at time k * loop period.
inline std::vector<SensorFrame> RunSensor(ISensor& sensor, const ParameterSet& params,
                                          const RunContext& context, IEnvironment& environment,
                                          const std::vector<Pose>& poses) {
  return RunLifecycle(
      sensor, params, context, static_cast<int>(poses.size()), [] {},
      [&](int k) {
        SensorFrame frame;
        sensor.Capture(k * context.loop_period_s, poses[static_cast<std::size_t>(k)], environment,
                       &frame);
        return frame;
      });
}
inline std::vector<SensorFrame> RunSensor(LoadedPlugin<ISensor>& sensor, const RunContext& context,
                                          IEnvironment& environment,
                                          const std::vector<Pose>& poses) {
  return RunSensor(*sensor.component, sensor.params, context, environment, poses);
}

/// What a plant did under a held command.
struct PlantRun {
  BodyState initial;              ///< State() after Start
  std::vector<BodyState> states;  ///< after each step that was taken
  PlantStatus status = PlantStatus::kOk;
  std::string status_message;
};

/// A plant stepped `steps` times by the context's plant step (step k from
/// time k dt) under `command` and `wind`, ending early (as a run does) once
/// its status is not ok.
inline PlantRun RunPlant(IPlant& plant, const ParameterSet& params, const RunContext& context,
                         const Command& command, const WindField& wind, int steps) {
  PlantRun run;
  plant.Configure(params);
  plant.Start(context);
  run.initial = plant.State();
  try {
    for (int k = 0; k < steps && run.status == PlantStatus::kOk; ++k) {
      run.status = plant.Step(k * context.plant_step_s, context.plant_step_s, command, wind);
      run.states.push_back(plant.State());
    }
  } catch (...) {
    plant.Stop();
    throw;
  }
  run.status_message = plant.StatusMessage();
  plant.Stop();
  return run;
}
inline PlantRun RunPlant(IPlant& plant, const ParameterSet& params, const RunContext& context,
                         const Command& command, const Wind& wind, int steps) {
  return RunPlant(plant, params, context, command, ConstantWind(wind), steps);
}
inline PlantRun RunPlant(LoadedPlugin<IPlant>& plant, const RunContext& context,
                         const Command& command, const WindField& wind, int steps) {
  return RunPlant(*plant.component, plant.params, context, command, wind, steps);
}
inline PlantRun RunPlant(LoadedPlugin<IPlant>& plant, const RunContext& context,
                         const Command& command, const Wind& wind, int steps) {
  return RunPlant(*plant.component, plant.params, context, command, ConstantWind(wind), steps);
}

/// An environment rendering `camera` at each pose (RGB images), frame k at time k * loop period.
inline std::vector<Image> RunEnvironment(IEnvironment& environment, const ParameterSet& params,
                                         const RunContext& context, const CameraSpec& camera,
                                         const std::vector<Pose>& poses) {
  return RunLifecycle(
      environment, params, context, static_cast<int>(poses.size()), [] {},
      [&](int k) {
        Image rgb;
        environment.Render(camera, poses[static_cast<std::size_t>(k)], &rgb);
        return rgb;
      });
}
inline std::vector<Image> RunEnvironment(LoadedPlugin<IEnvironment>& environment,
                                         const RunContext& context, const CameraSpec& camera,
                                         const std::vector<Pose>& poses) {
  return RunEnvironment(*environment.component, environment.params, context, camera, poses);
}

/// The wind an environment gives at times 0, T, 2T, ... (T the loop period)
/// for a body at `body`, `count` samples.
inline std::vector<Wind> RunWind(IEnvironment& environment, const ParameterSet& params,
                                 const RunContext& context, const BodyState& body, int count) {
  return RunLifecycle(
      environment, params, context, count, [] {},
      [&](int k) { return environment.WindAt(k * context.loop_period_s, body); });
}
inline std::vector<Wind> RunWind(LoadedPlugin<IEnvironment>& environment, const RunContext& context,
                                 const BodyState& body, int count) {
  return RunWind(*environment.component, environment.params, context, body, count);
}

}  // namespace beeloop::testing
