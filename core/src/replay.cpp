#include "beeloop/core/replay.hpp"

#include <fmt/format.h>
#include <time.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include "beeloop/core/atomic_file.hpp"
#include "beeloop/core/config.hpp"
#include "beeloop/core/controller.hpp"
#include "beeloop/core/errors.hpp"
#include "beeloop/core/flow.hpp"
#include "beeloop/core/frame_log.hpp"
#include "beeloop/core/run_folder.hpp"
#include "beeloop/core/simulation.hpp"
#include "flow_to_control.hpp"
#include "json_writer.hpp"
#include "monotonic_clock.hpp"
#include "pan_average.hpp"
#include "timeseries_writer.hpp"

namespace beeloop {

namespace fs = std::filesystem;

namespace {

/// The larger of `largest` and `d`, where NaN wins: a plugin that returned
/// NaN differs from the recording, and must not read as "no difference".
/// A frame log records no body state: a replayed controller gets NaN for it.
BodyState UnknownState() {
  constexpr double n = std::numeric_limits<double>::quiet_NaN();
  BodyState s;
  s.position_world_m = s.velocity_world_mps = s.angular_velocity_body_radps = {n, n, n};
  s.orientation = {n, n, n, n};
  return s;
}

void KeepLargest(double* largest, double d) {
  if (!(d <= *largest)) *largest = d;
}

/// Stops a started component when the replay leaves early (a plugin threw),
/// as a run stops every component it started.
class StopOnExit {
 public:
  explicit StopOnExit(Component* component) : component_(component) {}
  StopOnExit(const StopOnExit&) = delete;
  StopOnExit& operator=(const StopOnExit&) = delete;
  ~StopOnExit() {
    if (component_ == nullptr) return;
    try {
      component_->Stop();
    } catch (...) {  // already failing: the first error is the one reported
    }
  }
  void Watch(Component* component) { component_ = component; }
  /// Stops it now, letting a failure of Stop propagate.
  void Stop() {
    Component* c = component_;
    component_ = nullptr;
    if (c != nullptr) c->Stop();
  }

 private:
  Component* component_;
};

/// Mean flow of one recorded calibration pan through `flow`, as
/// Simulation::CalibrateFlowGain averages it: every fresh frame after the first.
std::pair<double, double> PanMean(const FrameLogReader& log, FramePhase phase, IFlow& flow,
                                  const RunContext& context, std::uint64_t seed) {
  RunContext ctx = context;
  ctx.seed = DeriveSeed(seed, ToString(phase));
  flow.Start(ctx);
  StopOnExit stop(&flow);
  detail::PanAverage average;
  for (std::size_t i = 0; i < log.size(); ++i) {
    const FrameRecord r = log.Read(i);
    if (r.phase != phase || !r.frame.fresh) continue;
    average.Add(flow.Step(r.frame), r.frame.exposure_time_s);
  }
  stop.Stop();
  if (average.count() == 0) {
    throw ConfigError(fmt::format(
        "the recorded run has no two frames of calibration pan '{}' (was it calibrated?)",
        ToString(phase)));
  }
  return average.Mean();
}

}  // namespace

ReplayResult Replay(const ReplayOptions& options, PluginLoader& loader) {
  const fs::path& run = options.run_dir;
  if (!fs::is_directory(run)) {
    throw ConfigError(fmt::format("{}: expected a run folder, found {}", run.string(),
                                  fs::exists(run) ? "a file" : "nothing"));
  }
  RunConfig config = LoadRunConfig(run / "config.yaml", options.overrides, loader,
                                   OnPluginChange::kDropParameters);
  // A further sensor's flow is replayed as the run ran it: its own plugin,
  // parameters and seed. The controller read every sensor: not replayed so.
  std::string flow_seed_part = IFlow::kSlot;
  if (!options.sensor.empty()) {
    const auto& extra = config.extra_sensors;
    const auto it = std::find_if(extra.begin(), extra.end(), [&](const SensorChannelConfig& c) {
      return c.name == options.sensor;
    });
    if (it == extra.end()) {
      std::vector<std::string> names;
      for (const auto& c : extra) names.push_back(c.name);
      throw ConfigError(
          fmt::format("{}: --sensor {}: expected a sensor of its sensors: after the first ({})",
                      (run / "config.yaml").string(), options.sensor,
                      names.empty() ? "it has none" : fmt::format("{}", fmt::join(names, ", "))));
    }
    for (const std::string& o : options.overrides) {
      if (o.rfind("flow.", 0) == 0) {
        throw ConfigError(fmt::format(
            "--set '{}' with --sensor {}: flow.KEY is the first sensor's flow; the replayed "
            "sensor's is sensors.{}.{}",
            o, options.sensor, options.sensor, o));
      }
    }
    if (options.controller) {
      throw ConfigError(fmt::format(
          "--sensor {} with --controller: the controller read every sensor's flow; a further "
          "sensor's flow is replayed alone",
          options.sensor));
    }
    config.slots[IFlow::kSlot] = it->flow;
    flow_seed_part = "sensors." + it->name + ".flow";
  }
  const fs::path log_path = run / (options.sensor.empty() ? std::string(FrameLogWriter::kFileName)
                                                          : ChannelFrameLogName(options.sensor));
  if (!fs::exists(log_path)) {
    throw ConfigError(
        fmt::format("{}: no {}: record the run with `run.record_frames: true` "
                    "(or --set run.record_frames=true)",
                    run.string(), log_path.filename().string()));
  }
  const FrameLogReader log(log_path);
  const RunContext context = LoopContext(config);
  if (std::abs(log.loop_period_s() - context.loop_period_s) > 1e-12 * context.loop_period_s) {
    throw ConfigError(
        fmt::format("{}: the frames were recorded at a period of {} s; the "
                    "configuration's is {} s (run.loop_rate_hz cannot change in a "
                    "replay)",
                    log_path.string(), log.loop_period_s(), context.loop_period_s));
  }
  const auto seed = static_cast<std::uint64_t>(config.run.GetInt("seed"));
  // The pans were taken at the recorded speeds and durations: a gain from
  // them at other settings would be silently wrong.
  {
    const RunConfig recorded = LoadRunConfig(run / "config.yaml", {}, loader);
    for (const char* key :
         {"calibration_speed_mps", "calibration_yaw_rate_radps", "calibration_duration_s"}) {
      if (config.run.GetDouble(key) != recorded.run.GetDouble(key)) {
        throw ConfigError(fmt::format(
            "{}: run.{}: the recorded pans were taken at {}; a replay cannot change it (found {})",
            (run / "config.yaml").string(), key, recorded.run.GetDouble(key),
            config.run.GetDouble(key)));
      }
    }
  }

  ReplayResult result;
  result.flow_plugin = config.slots.at(IFlow::kSlot).plugin;
  result.output_dir =
      options.output_dir.empty()
          ? run / ("replay-" + (options.sensor.empty() ? "" : options.sensor + "-") +
                   result.flow_plugin)
          : options.output_dir;
  RunFolder folder(result.output_dir);

  PluginPtr<IFlow> flow = loader.Create<IFlow>(result.flow_plugin);
  ConfigureSlot(*flow, config, IFlow::kSlot);
  PluginPtr<IController> controller;
  if (options.controller) {
    controller = loader.Create<IController>(config.slots.at(IController::kSlot).plugin);
    ConfigureSlot(*controller, config, IController::kSlot);
    if (controller->WantsFlowGainCalibration() &&
        config.run.GetString("calibrate_flow_gain") == "auto") {
      // The same arithmetic as the loop's calibration, on the recorded pans.
      const double speed = config.run.GetDouble("calibration_speed_mps");
      const double yaw_rate = config.run.GetDouble("calibration_yaw_rate_radps");
      FlowGain gain;
      gain.lateral_px_per_s_per_mps =
          PanMean(log, FramePhase::kCalibrationLateral, *flow, context, seed).first / speed;
      gain.vertical_px_per_s_per_mps =
          PanMean(log, FramePhase::kCalibrationVertical, *flow, context, seed).second / speed;
      const auto [ru, rv] = PanMean(log, FramePhase::kCalibrationYaw, *flow, context, seed);
      gain.rotation_u_px_per_s_per_radps = ru / yaw_rate;
      gain.rotation_v_px_per_s_per_radps = rv / yaw_rate;
      controller->SetFlowGain(gain);
      result.gain = gain;
    }
  }

  std::vector<std::string> columns = {"t_s",
                                      "fresh",
                                      "recorded_flow_x_px_per_s",
                                      "recorded_flow_y_px_per_s",
                                      "recorded_flow_confidence",
                                      "flow_x_px_per_s",
                                      "flow_y_px_per_s",
                                      "flow_confidence",
                                      "flow_valid_px"};
  if (controller) {
    for (const char* c :
         {"recorded_cmd_thrust_N", "recorded_cmd_torque_Nm", "cmd_thrust_N", "cmd_torque_Nm"}) {
      columns.emplace_back(c);
    }
  }
  detail::TimeSeriesWriter series(folder.staging(), columns, 0.0);
  // The file is replay.csv, not the run's timeseries.csv: renamed at the end.

  RunContext ctx = context;
  ctx.seed = DeriveSeed(seed, flow_seed_part);
  flow->Start(ctx);
  StopOnExit stop_flow(flow.get());
  StopOnExit stop_controller(nullptr);
  if (controller) {
    ctx.seed = DeriveSeed(seed, IController::kSlot);
    controller->Start(ctx);
    stop_controller.Watch(controller.get());
  }
  FlowEstimate last_flow;
  bool previous_blind = false;
  double flow_wall = 0;
  std::vector<double> row;
  for (std::size_t i = 0; i < log.size(); ++i) {
    const FrameRecord r = log.Read(i);
    if (r.phase != FramePhase::kLoop) continue;
    const double t = static_cast<double>(r.index) * context.loop_period_s;
    const double w0 = detail::MonotonicNow();
    const FlowEstimate f = detail::StepOrHoldFlow(*flow, r.frame, t, &last_flow, &previous_blind);
    if (r.frame.fresh) {
      flow_wall += detail::MonotonicNow() - w0;
      ++result.fresh_frames;
    }
    ++result.loop_frames;
    KeepLargest(&result.max_flow_difference_px_per_s,
                std::abs(f.flow_x_px_per_s - r.flow.flow_x_px_per_s));
    KeepLargest(&result.max_flow_difference_px_per_s,
                std::abs(f.flow_y_px_per_s - r.flow.flow_y_px_per_s));
    row = {t,
           r.frame.fresh ? 1.0 : 0.0,
           r.flow.flow_x_px_per_s,
           r.flow.flow_y_px_per_s,
           r.flow.confidence,
           f.flow_x_px_per_s,
           f.flow_y_px_per_s,
           f.confidence,
           static_cast<double>(f.valid_pixels)};
    if (controller) {
      const Command command = controller->Step(
          detail::MakeControlInput(t, context.loop_period_s, f, r.attitude, UnknownState()));
      KeepLargest(&result.max_thrust_difference_N, std::abs(command.thrust_N - r.command.thrust_N));
      // The largest difference over the three torque axes.
      const Vec3 torque_difference = command.torque_body_Nm - r.command.torque_body_Nm;
      for (double d : {torque_difference.x, torque_difference.y, torque_difference.z}) {
        KeepLargest(&result.max_torque_difference_Nm, std::abs(d));
      }
      row.insert(row.end(), {r.command.thrust_N, r.command.torque_body_Nm.z, command.thrust_N,
                             command.torque_body_Nm.z});
    }
    series.Append(row.data());
  }
  stop_controller.Stop();
  stop_flow.Stop();
  series.Finish();
  fs::rename(folder.staging() / detail::TimeSeriesWriter::kFinalName,
             folder.staging() / "replay.csv");
  result.flow_step_mean_s =
      result.fresh_frames > 0 ? flow_wall / static_cast<double>(result.fresh_frames) : 0.0;

  // The configuration the replay used. Its output_dir is pointed into the
  // replay's folder: rerunning it as a run must not replace the recorded run
  // (and its frames) it came from.
  config.run.Set("output_dir",
                 (fs::absolute(result.output_dir) / "run").lexically_normal().string());
  config.run.SetOrigin("output_dir", "beeloop replay (away from the source run)");
  WriteFileAtomically(folder.staging() / "config.yaml", ResolvedConfigYaml(config));
  detail::JsonWriter json;
  json.BeginObject();
  json.Key("source_run").String(fs::absolute(run).lexically_normal().string());
  json.Key("frames_complete").Bool(log.complete());
  json.Key("flow_plugin").String(result.flow_plugin);
  json.Key("flow_library").String(config.slots.at(IFlow::kSlot).info->library_path.string());
  json.Key("controller_plugin");
  if (controller) {
    json.String(config.slots.at(IController::kSlot).plugin);
  } else {
    json.Null();
  }
  json.Key("loop_frames").Integer(static_cast<std::int64_t>(result.loop_frames));
  json.Key("fresh_frames").Integer(static_cast<std::int64_t>(result.fresh_frames));
  json.Key("max_flow_difference_px_per_s").Number(result.max_flow_difference_px_per_s);
  json.Key("max_thrust_difference_N").Number(result.max_thrust_difference_N);
  json.Key("max_torque_difference_Nm").Number(result.max_torque_difference_Nm);
  json.Key("flow_gain");
  if (result.gain) {
    json.BeginObject(detail::JsonWriter::Layout::kSingleLine);
    json.Key("lateral_px_per_s_per_mps").Number(result.gain->lateral_px_per_s_per_mps);
    json.Key("vertical_px_per_s_per_mps").Number(result.gain->vertical_px_per_s_per_mps);
    json.Key("rotation_u_px_per_s_per_radps").Number(result.gain->rotation_u_px_per_s_per_radps);
    json.Key("rotation_v_px_per_s_per_radps").Number(result.gain->rotation_v_px_per_s_per_radps);
    json.EndObject();
  } else {
    json.Null();
  }
  // Wall-clock figures: the only part of a replay that differs between runs.
  json.Key("flow_step_mean_s").Number(result.flow_step_mean_s);
  json.EndObject();
  WriteFileAtomically(folder.staging() / "replay.json", json.Finish());
  folder.Commit();
  return result;
}

}  // namespace beeloop
