#include "beeloop/core/simulation.hpp"

#include <fmt/format.h>
#include <signal.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <memory>
#include <stdexcept>
#include <string>
#include <tuple>
#include <utility>

#include "beeloop/core/atomic_file.hpp"
#include "beeloop/core/frame_log.hpp"
#include "beeloop/core/imu.hpp"
#include "beeloop/core/recording.hpp"
#include "beeloop/core/run_folder.hpp"
#include "beeloop/core/slots.hpp"
#include "beeloop/core/version.hpp"
#include "flow_attitude.hpp"
#include "flow_to_control.hpp"
#include "json_writer.hpp"
#include "monotonic_clock.hpp"
#include "pan_average.hpp"
#include "run_recorder.hpp"
#include "table_text.hpp"
#include "timeseries_writer.hpp"

namespace beeloop {

namespace fs = std::filesystem;

namespace {

constexpr auto kMetricKey = [](const RunMetricField& f) { return f.key; };

/// The vector instruction set the build was compiled for. beeloop has no
/// run-time dispatch (docs/performance.md, "Flow: SIMD"), so this is the path
/// every stage took; a build for another target may give other bytes.
constexpr const char* kSimdPath =
#if defined(__AVX512F__)
    "x86-64 AVX-512";
#elif defined(__AVX2__)
    "x86-64 AVX2";
#elif defined(__SSE4_2__)
    "x86-64 SSE4.2";
#elif defined(__SSE2__)
    "x86-64 SSE2";
#elif defined(__ARM_NEON)
    "arm NEON";
#else
    "scalar";
#endif

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
/// What frames.bfl records as the command of a calibration pan's frame.
constexpr Command kNoCommand{kNaN, {kNaN, kNaN, kNaN}};

/// Sleeps to an absolute CLOCK_MONOTONIC time; a signal that asks the run to
/// end cuts the sleep short.
void SleepUntil(double deadline_s) {
  timespec ts{};
  ts.tv_sec = static_cast<time_t>(std::floor(deadline_s));
  ts.tv_nsec = static_cast<long>((deadline_s - std::floor(deadline_s)) * 1e9);
  while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR &&
         InterruptSignal() == 0) {
  }
}

/// The environment's wind as the plant's integrator asks for it. A failure in
/// it is the environment's: the call site says so while it runs.
template <typename Site>
class EnvironmentWind final : public WindField {
 public:
  EnvironmentWind(IEnvironment& environment, Site& site) : environment_(environment), site_(site) {}
  [[nodiscard]] Wind At(double time_s, const BodyState& body) const override {
    const char* caller = site_.slot;
    site_.slot = IEnvironment::kSlot;
    const Wind wind = environment_.WindAt(time_s, body);
    site_.slot = caller;
    return wind;
  }

 private:
  IEnvironment& environment_;
  Site& site_;
};

/// Thrown inside a run when a signal asked it to end (caught by Run).
struct Interrupted {};

/// A component's details: text as a string, one value (1 x 1) as a number, values as a
/// flat list or, when rows x cols matches, as a list of rows.
void WriteMetadata(detail::JsonWriter& json, const std::vector<MetadataEntry>& entries) {
  json.BeginObject();
  for (const MetadataEntry& e : entries) {
    json.Key(e.key);
    const bool matrix =
        e.rows > 1 && e.cols > 0 &&
        static_cast<std::size_t>(e.rows) * static_cast<std::size_t>(e.cols) == e.values.size();
    if (e.values.empty()) {
      json.String(e.text);
    } else if (e.values.size() == 1 && e.rows == 1 && e.cols == 1) {
      json.Number(e.values[0]);
    } else if (!matrix) {  // a flat list (also when a plugin's rows x cols do not match)
      json.BeginArray();
      for (double v : e.values) json.Number(v);
      json.EndArray();
    } else {
      json.BeginArray();
      for (int r = 0; r < e.rows; ++r) {
        json.BeginArray();
        for (int c = 0; c < e.cols; ++c) json.Number(e.values[r * e.cols + c]);
        json.EndArray();
      }
      json.EndArray();
    }
  }
  json.EndObject();
}

}  // namespace

namespace {

void ConfigurePart(Component& component, const SlotConfig& sc, const RunConfig& config,
                   const std::string& slot) {
  try {
    component.Configure(sc.params);
  } catch (const ParameterError& e) {
    throw PluginError(
        PluginError::Kind::kConfigureFailed,
        fmt::format("{}: {} plugin '{}' rejected parameter '{}' ({}): {}", config.source.string(),
                    slot, sc.plugin, e.key(), sc.params.Origin(e.key()), e.what()));
  } catch (const std::exception& e) {
    // Not a rejected value but a failure of the machine (no EGL, no device,
    // out of memory): a failed run, not bad input.
    throw Error(fmt::format("{}: {} plugin '{}' failed to configure: {}", config.source.string(),
                            slot, sc.plugin, e.what()));
  }
}

/// A channel's flow values as the recorder's columns (NAME_flow_x_px_per_s, ...).
class ChannelFlowColumns final : public Component {
 public:
  explicit ChannelFlowColumns(const FlowEstimate* flow) : flow_(flow) {}

 private:
  void DoConfigure(const ParameterSet&) override {}
  std::vector<std::string> DoRecordColumns() const override {
    return {"flow_x_px_per_s", "flow_y_px_per_s", "flow_confidence", "flow_valid_px"};
  }
  void DoRecordValues(std::vector<double>* out) const override {
    out->push_back(flow_->flow_x_px_per_s);
    out->push_back(flow_->flow_y_px_per_s);
    out->push_back(flow_->confidence);
    out->push_back(static_cast<double>(flow_->valid_pixels));
  }
  const FlowEstimate* flow_;
};

}  // namespace

void ConfigureSlot(Component& component, const RunConfig& config, const std::string& slot) {
  ConfigurePart(component, config.slots.at(slot), config, slot);
}

std::string RunMetricsMarkdown() { return detail::TableMarkdown("key", kRunMetrics, kMetricKey); }

std::string RunMetricsPython() {
  return "\"\"\"The keys of a beeloop run's metrics.json.\n\n"
         "Generated by `beeloop metrics --python` from kRunMetrics\n"
         "(core/include/beeloop/core/simulation.hpp); do not edit (a test checks that this\n"
         "file is current). Scripts name keys through `Metric` so that a renamed key fails\n"
         "loudly.\n\"\"\"\n\n\n"
         "class Metric:\n"
         "    \"\"\"Each key's name as an attribute of the same name.\"\"\"\n\n" +
         detail::PythonAttributes(kRunMetrics, kMetricKey) +
         "\n\n# Every run's keys, in order; then those a 6-DOF plant adds; then those a run "
         "with a hardware\n# plugin adds.\nKEYS = (\n" +
         detail::PythonTupleItems(kRunMetrics, kMetricKey, detail::kEveryRun) +
         ")\nSIX_DOF_KEYS = (\n" +
         detail::PythonTupleItems(kRunMetrics, kMetricKey, detail::kSixDofOnly) +
         ")\nHARDWARE_KEYS = (\n" +
         detail::PythonTupleItems(kRunMetrics, kMetricKey, detail::kHardwareOnly) + ")\n";
}

std::string Settling(const std::vector<double>& t_s, const std::vector<double>& v, double threshold,
                     double convergence_time_s) {
  const std::string settled = std::isnan(convergence_time_s) ? "not_converged" : "converged";
  const std::size_t n = std::min(t_s.size(), v.size());
  if (n < 16) return settled;
  // The final window: the last 10 s, or the second half of a shorter run.
  const double window = std::min(10.0, 0.5 * (t_s[n - 1] - t_s[0]));
  std::size_t from = n;
  while (from > 0 && t_s[from - 1] >= t_s[n - 1] - window) --from;
  const std::size_t m = n - from;
  if (m < 16) return settled;
  double mean = 0;
  for (std::size_t i = from; i < n; ++i) mean += v[i];
  mean /= static_cast<double>(m);
  // Swings about the mean: a sign change counts once the deviation passes a
  // quarter of the threshold on the other side (noise around zero does not).
  double first_half = 0, second_half = 0;
  int crossings = 0, sign = 0;
  for (std::size_t i = from; i < n; ++i) {
    const double d = v[i] - mean;
    (i - from < m / 2 ? first_half : second_half) += d * d;
    if (std::abs(d) >= 0.25 * threshold) {
      const int s = d > 0 ? 1 : -1;
      if (sign != 0 && s != sign) ++crossings;
      sign = s;
    }
  }
  const double rms_first = std::sqrt(first_half / static_cast<double>(m / 2));
  const double rms_second = std::sqrt(second_half / static_cast<double>(m - m / 2));
  // Three whole periods, sustained above the threshold (the RMS of the whole
  // window, times sqrt 2 as for a sine, so that one spike in noise is not
  // one), and not dying out.
  const double rms = std::sqrt((first_half + second_half) / static_cast<double>(m));
  if (std::sqrt(2.0) * rms > threshold && crossings >= 6 && rms_second >= 0.5 * rms_first) {
    return "limit_cycle";
  }
  return settled;
}

RunContext LoopContext(const RunConfig& config, int* substeps) {
  RunContext context;
  context.loop_period_s = 1.0 / config.run.GetDouble("loop_rate_hz");
  const int n = std::max(
      1, static_cast<int>(
             std::ceil(config.run.GetDouble("plant_rate_hz") * context.loop_period_s - 1e-9)));
  context.plant_step_s = context.loop_period_s / n;
  if (substeps != nullptr) *substeps = n;
  return context;
}

std::uint64_t DeriveSeed(std::uint64_t run_seed, const std::string& slot) {
  std::uint64_t h = 1469598103934665603ULL;  // FNV-1a of the slot name
  for (unsigned char c : slot) h = (h ^ c) * 1099511628211ULL;
  std::uint64_t z = run_seed + 0x9e3779b97f4a7c15ULL * (h | 1);  // SplitMix64 finaliser
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}

double ConvergenceTime(const std::vector<double>& t_s, const std::vector<double>& v,
                       double threshold, double hold_s) {
  const std::size_t n = std::min(t_s.size(), v.size());
  if (n == 0) return kNaN;
  std::size_t peak = 0;
  for (std::size_t i = 1; i < n; ++i) {
    if (std::abs(v[i]) > std::abs(v[peak])) peak = i;
  }
  // Never disturbed past the threshold: converged from the first sample on
  // (if the record is long enough to show it).
  if (std::abs(v[peak]) < threshold) peak = 0;
  // Walk backwards keeping the time the current run of sub-threshold samples ends.
  double quiet_until = kNaN;  // time of the last sample of the current quiet run
  double answer = kNaN;
  for (std::size_t i = n; i-- > peak;) {
    if (std::abs(v[i]) < threshold) {
      if (std::isnan(quiet_until)) quiet_until = t_s[i];
      if (quiet_until - t_s[i] >= hold_s - 1e-12) answer = t_s[i];
    } else {
      quiet_until = kNaN;
    }
  }
  return answer;
}

Simulation::Simulation(RunConfig config, PluginLoader& loader) : config_(std::move(config)) {
  constructed_at_s_ = detail::MonotonicNow();
  double mark = constructed_at_s_;
  const auto phase = [&](std::string name) {
    const double now = detail::MonotonicNow();
    construction_s_.emplace_back(std::move(name), now - mark);
    mark = now;
  };
  // Created and configured in the order of kSlots (slots.hpp).
  std::apply(
      [&](auto&... member) {
        ((member = loader.Create<typename std::decay_t<decltype(member)>::element_type>(
              config_.slots.at(std::decay_t<decltype(member)>::element_type::kSlot).plugin)),
         ...);
      },
      SlotMembers());
  phase("create_plugins_s");
  for (const auto& [slot, component] : Parts()) {
    ConfigureSlot(*component, config_, slot);
    phase("configure_" + slot + "_s");
  }

  // The sensors after the first, each with its flow (`sensors:`). Reserved
  // first: the recorder's columns and failure messages point into them.
  channels_.reserve(config_.extra_sensors.size());
  for (const SensorChannelConfig& c : config_.extra_sensors) {
    Channel& ch = channels_.emplace_back();
    ch.name = c.name;
    ch.frame_divisor = c.frame_divisor;
    ch.sensor_part = "sensors." + c.name;
    ch.flow_part = ch.sensor_part + ".flow";
    ch.sensor_plugin = c.sensor.plugin;
    ch.flow_plugin = c.flow.plugin;
    ch.sensor = loader.Create<ISensor>(c.sensor.plugin);
    ch.flow = loader.Create<IFlow>(c.flow.plugin);
    ConfigurePart(*ch.sensor, c.sensor, config_, ch.sensor_part);
    ConfigurePart(*ch.flow, c.flow, config_, ch.flow_part);
    channel_columns_.push_back(std::make_unique<ChannelFlowColumns>(&ch.flow_now));
  }
  if (!channels_.empty()) phase("configure_sensors_s");

  // A controller designed for one kind of body is refused on another before any work.
  if (const std::string why = controller_->CheckPlant(plant_->Motion()); !why.empty()) {
    throw ConfigError(
        fmt::format("{}: controller.plugin ({}) cannot fly plant.plugin ({}), a {} "
                    "body: {}",
                    config_.source.string(), config_.slots.at(IController::kSlot).plugin,
                    config_.slots.at(IPlant::kSlot).plugin, ToString(plant_->Motion()), why));
  }

  const auto& run = config_.run;
  const std::string clock = run.GetString("clock");
  bool hardware = false;
  for (const auto& [slot, sc] : config_.slots) hardware = hardware || sc.info->requires_real_time;
  for (const SensorChannelConfig& c : config_.extra_sensors) {
    hardware = hardware || c.sensor.info->requires_real_time || c.flow.info->requires_real_time;
  }
  hardware_ = hardware;
  hardware_sensor_ = config_.slots.at(ISensor::kSlot).info->requires_real_time;
  real_time_ = clock == "real_time" || (clock == "auto" && hardware);

  context_ = LoopContext(config_, &substeps_);
  latency_steps_ = std::llround(run.GetDouble("latency_s") / context_.plant_step_s);
  max_blind_s_ = run.GetDouble("max_blind_s");
  if (const double band = run.GetDouble("flow_gain_band"); band > 0 && band < 1) {
    throw ConfigError(
        fmt::format("{}: run.flow_gain_band ({}): expected 0 (no check) or a factor "
                    ">= 1, found {}",
                    config_.source.string(), run.Origin("flow_gain_band"), band));
  }

  context_.real_time = real_time_;

  // The folder is checked now (also by `validate`): a run that cannot be
  // written is bad input found before any work, not a failure at the end.
  if (const auto why = RunFolderProblem(OutputDirectory())) {
    throw ConfigError(fmt::format("{}: run.output_dir ({}): {}", config_.source.string(),
                                  config_.run.Origin("output_dir"), *why));
  }
}

fs::path Simulation::OutputDirectory() const {
  const std::string& dir = config_.run.GetString("output_dir");
  if (!dir.empty()) return fs::path(dir);
  return fs::path("runs") / config_.source.stem();
}

FlowGain Simulation::CalibrateFlowGain() {
  // Paper Section II-E: before each trial, pan the body at 1 m/s horizontally
  // and vertically through the same environment and sensor, and average the flow.
  const double speed = config_.run.GetDouble("calibration_speed_mps");
  const double T = context_.loop_period_s;
  const int frames = std::max(
      3, static_cast<int>(std::lround(config_.run.GetDouble("calibration_duration_s") / T)));
  const Pose start = ISensor::Mounted(plant_->SensorPose(), sensor_->Mount());
  SensorFrame frame;
  // A hardware sensor timestamps its frames: pans run on the loop's clock too,
  // so that the measured frame interval is the period the pan assumes. The
  // first render of a run compiles shaders and faults in textures (about 8 ms
  // on llvmpipe): one unpaced frame first, or the pan's first interval is short.
  double pan_wall_start = 0;
  site_ = {ISensor::kSlot, "calibration_h", -1, false};
  if (real_time_) sensor_->Capture(0, start, *environment_, &frame);
  double response_u = 0;
  double response_v = 0;
  int responses = 0;
  SensorFrame model_frame;
  // Mean flow (u, v) per unit rate of a pan: translation `velocity` (world, m/s) or a turn
  // about the sensor's optical axis (rad/s). `model`: the same pan on the
  // model's frames (ModelFrame), unpaced and unrecorded, for the prediction.
  auto pan = [&](const Vec3& velocity, double yaw, FramePhase phase, bool model = false) {
    const char* name = ToString(phase);
    RunContext ctx = context_;
    ctx.seed = DeriveSeed(config_.run.GetInt("seed"), name);
    site_ = {IFlow::kSlot, name, -1, true};
    flow_->Start(ctx);
    site_.starting = false;
    detail::PanAverage average;
    pan_wall_start = detail::MonotonicNow();
    for (int k = 0; k <= frames; ++k) {
      if (real_time_ && !model) SleepUntil(pan_wall_start + k * T);
      if (InterruptSignal() != 0) throw Interrupted{};
      Pose pose = start;
      pose.position_world_m.x += velocity.x * k * T;
      pose.position_world_m.y += velocity.y * k * T;
      pose.position_world_m.z += velocity.z * k * T;
      if (yaw != 0) {
        // A planar start turns in psi, as the paper's planar pose does; any other about the
        // sensor's own optical axis.
        const double start_psi = start.planar_psi_rad;
        if (IsPlanarOrientationOf(start.orientation, start_psi)) {
          pose = Pose::Planar(pose.position_world_m.x, pose.position_world_m.y,
                              pose.position_world_m.z, start_psi + yaw * k * T);
        } else {
          pose.orientation = start.orientation * Quaternion::FromAxisAngle({0, 0, 1}, yaw * k * T);
          pose.planar_psi_rad = kNaN;
        }
      }
      const Attitude attitude{pose.orientation, {0, 0, yaw}, pose.planar_psi_rad};
      if (model) {
        site_.slot = IEnvironment::kSlot;
        ModelFrame(k * T, pose, attitude, &model_frame);
        site_.slot = IFlow::kSlot;
        const FlowEstimate f = flow_->Step(model_frame);
        average.Add(f, model_frame.exposure_time_s);
        continue;
      }
      site_.slot = ISensor::kSlot;
      sensor_->Capture(k * T, pose, *environment_, &frame);
      frame.attitude.angular_velocity_radps = attitude.angular_velocity_radps;
      if (!frame.fresh) {  // lost on the link: the pan averages the frames it has
        if (frames_) frames_->Append(phase, k, frame, attitude, FlowEstimate{}, kNoCommand);
        continue;
      }
      if (model_frame.image.empty()) {
        // The model's frames take the geometry of the device's first frame.
        model_frame.image = Image(frame.image.width(), frame.image.height(), 1);
        model_frame.focal_x_px = frame.focal_x_px;
        model_frame.focal_y_px = frame.focal_y_px;
      }
      site_.slot = IFlow::kSlot;
      FlowEstimate f = flow_->Step(frame);
      if (frames_) frames_->Append(phase, k, frame, attitude, f, kNoCommand);
      average.Add(f, frame.exposure_time_s);
      if (phase == FramePhase::kCalibrationYaw && std::isfinite(f.rotation_x_px_per_s_per_radps)) {
        response_u += f.rotation_x_px_per_s_per_radps;
        response_v += f.rotation_y_px_per_s_per_radps;
        ++responses;
      }
    }
    flow_->Stop();
    if (average.count() == 0) {
      throw Error(fmt::format("calibration pan '{}': no two frames in a row arrived", name));
    }
    return average.Mean();
  };
  // Lateral: along the sensor's image-right axis (y_b at the default mount); vertical: along
  // its image-up axis (x_b, the lift axis).
  FlowGain gain;
  gain.lateral_px_per_s_per_mps =
      pan(speed * start.orientation.AxisY(), 0, FramePhase::kCalibrationLateral).first / speed;
  gain.vertical_px_per_s_per_mps =
      pan(speed * start.orientation.AxisX(), 0, FramePhase::kCalibrationVertical).second / speed;
  const double yaw_rate = config_.run.GetDouble("calibration_yaw_rate_radps");
  const auto [ru, rv] = pan({}, yaw_rate, FramePhase::kCalibrationYaw);
  gain.rotation_u_px_per_s_per_radps = ru / yaw_rate;
  gain.rotation_v_px_per_s_per_radps = rv / yaw_rate;
  turn_response_u_ = responses > 0 ? response_u / responses : std::nan("");
  turn_response_v_ = responses > 0 ? response_v / responses : std::nan("");

  // A device's gain against the model's (docs/hardware.md): the same pans
  // through the same flow plugin on the world as rendered for the sensor's
  // camera, without the chip. Only where the optics are known (the plugin
  // shows the rendering itself) and the band is on.
  predicted_gain_.reset();
  const double band = config_.run.GetDouble("flow_gain_band");
  if (hardware_sensor_ && band > 0 && std::isfinite(model_frame.focal_x_px)) {
    FlowGain predicted;
    predicted.lateral_px_per_s_per_mps =
        pan(speed * start.orientation.AxisY(), 0, FramePhase::kCalibrationLateral, true).first /
        speed;
    predicted.vertical_px_per_s_per_mps =
        pan(speed * start.orientation.AxisX(), 0, FramePhase::kCalibrationVertical, true).second /
        speed;
    predicted_gain_ = predicted;
    site_ = {};  // the pans are done: the failure is the calibration's, not a plugin's
    const auto check = [&](const char* axis, double measured, double model) {
      const double ratio = measured / model;
      if (ratio >= 1 / band && ratio <= band) return;
      throw Error(fmt::format(
          "calibration pans: the {} flow gain {:.4g} px/s per m/s is outside the band around the "
          "model's predicted {:.4g} (expected {:.4g} to {:.4g}, run.flow_gain_band = {}): the "
          "chip saw too little of the display's texture, or the display and the lens do not "
          "match sensor.fov_deg",
          axis, measured, model, std::min(model / band, model * band),
          std::max(model / band, model * band), band));
    };
    check("lateral", gain.lateral_px_per_s_per_mps, predicted.lateral_px_per_s_per_mps);
    check("vertical", gain.vertical_px_per_s_per_mps, predicted.vertical_px_per_s_per_mps);
  }
  return gain;
}

void Simulation::ModelFrame(double time_s, const Pose& pose, const Attitude& attitude,
                            SensorFrame* frame) {
  // The world through the sensor's camera, as luminance (ITU-R BT.601
  // weights), box-averaged down to the device's frame size.
  environment_->Render(sensor_->Camera(), pose, &model_rgb_);
  Image& out = frame->image;
  const int fx = std::max(1, model_rgb_.width() / out.width());
  const int fy = std::max(1, model_rgb_.height() / out.height());
  for (int y = 0; y < out.height(); ++y) {
    for (int x = 0; x < out.width(); ++x) {
      double sum = 0;
      for (int j = 0; j < fy; ++j) {
        for (int i = 0; i < fx; ++i) {
          const int sx = std::min(x * fx + i, model_rgb_.width() - 1);
          const int sy = std::min(y * fy + j, model_rgb_.height() - 1);
          sum += 0.299 * model_rgb_.at(sx, sy, 0) + 0.587 * model_rgb_.at(sx, sy, 1) +
                 0.114 * model_rgb_.at(sx, sy, 2);
        }
      }
      out.at(x, y) = static_cast<std::uint8_t>(std::lround(sum / (fx * fy)));
    }
  }
  frame->time_s = time_s;
  frame->exposure_time_s = kNaN;
  frame->fresh = true;
  frame->blind = false;
  frame->loss = FrameLoss::kNone;
  frame->attitude = attitude;
}

void Simulation::StartComponent(Component& component, const char* slot) {
  RunContext ctx = context_;
  ctx.seed = DeriveSeed(static_cast<std::uint64_t>(config_.run.GetInt("seed")), slot);
  site_ = {slot, nullptr, -1, true};
  component.Start(ctx);
  site_ = {};
}

void Simulation::StartComponents() {
  StartComponent(*environment_, IEnvironment::kSlot);
  StartComponent(*sensor_, ISensor::kSlot);
  StartComponent(*imu_, IImu::kSlot);
  StartComponent(*plant_, IPlant::kSlot);
  calibrated_ = false;
  if (controller_->WantsFlowGainCalibration() &&
      config_.run.GetString("calibrate_flow_gain") == "auto") {
    const double pans = detail::MonotonicNow();
    gain_ = CalibrateFlowGain();
    run_start_s_.emplace_back("calibration_pans_s", detail::MonotonicNow() - pans);
    site_ = {};
    controller_->SetFlowGain(gain_);
    calibrated_ = true;
    // Restart the sensor so that its noise streams begin at the run's seed:
    // the calibration settings must not change the run's sensor noise.
    sensor_->Stop();
    StartComponent(*sensor_, ISensor::kSlot);
  }
  StartComponent(*flow_, IFlow::kSlot);
  // Each channel's seeds are its own (derived from `sensors.NAME`), so that
  // adding a sensor leaves the others' noise as it was.
  const auto seed = static_cast<std::uint64_t>(config_.run.GetInt("seed"));
  for (Channel& ch : channels_) {
    for (auto [component, part, plugin, slot] :
         {std::tuple{static_cast<Component*>(ch.sensor.get()), &ch.sensor_part, &ch.sensor_plugin,
                     ISensor::kSlot},
          std::tuple{static_cast<Component*>(ch.flow.get()), &ch.flow_part, &ch.flow_plugin,
                     IFlow::kSlot}}) {
      // Its own period: a sensor (and its flow) slower than the loop counts its
      // cost and its frame intervals at its frame rate.
      RunContext ctx = context_;
      ctx.loop_period_s = context_.loop_period_s * ch.frame_divisor;
      ctx.seed = DeriveSeed(seed, *part);
      site_ = {slot, nullptr, -1, true, part, plugin};
      component->Start(ctx);
      site_ = {};
    }
  }
  StartComponent(*controller_, IController::kSlot);
}

void Simulation::StopComponents(std::string* failure) {
  std::vector<Component*> order = {controller_.get()};
  for (Channel& ch : channels_) order.push_back(ch.flow.get());
  order.push_back(flow_.get());
  order.push_back(plant_.get());
  order.push_back(imu_.get());
  for (Channel& ch : channels_) order.push_back(ch.sensor.get());
  order.push_back(sensor_.get());
  order.push_back(environment_.get());
  for (Component* c : order) {
    try {
      c->Stop();
    } catch (const std::exception& e) {
      if (failure->empty()) *failure = e.what();
    }
  }
}

PlantStatus Simulation::Tick(std::int64_t k, detail::RunRecorder& recorder,
                             detail::TimingAccumulator& timing) {
  const double T = context_.loop_period_s;
  const double dt = context_.plant_step_s;
  const double t = static_cast<double>(k) * T;
  LoopState& loop = loop_;
  if (real_time_) {
    const double deadline = loop.wall_start_s + t;
    double now = detail::MonotonicNow();
    if (now < deadline) {
      SleepUntil(deadline);
      now = detail::MonotonicNow();
    }
    timing.AddLateness(std::max(0.0, now - deadline));
  }
  // start, after capture, flow, control, bookkeeping and record, plant.
  double stamps[detail::TimingAccumulator::kStamps];
  const double rendered_before = detail::ThreadRenderSeconds();
  stamps[0] = detail::MonotonicNow();
  site_.tick = k;
  site_.slot = IPlant::kSlot;
  const BodyState state = plant_->State();
  site_.slot = ISensor::kSlot;
  const Pose body_camera = plant_->SensorPose();
  const Pose sensor_pose = ISensor::Mounted(body_camera, sensor_->Mount());
  sensor_->Capture(t, sensor_pose, *environment_, &loop.frame);
  site_.slot = IImu::kSlot;
  Attitude known = imu_->Read(t, T, state);
  // No attitude source (`imu: none`): the vehicle's attitude is integrated
  // from the flow's fitted rates below, and the flow works with none (no turn prior).
  const bool attitude_from_flow = std::isnan(known.orientation.w);
  // The body rates the vehicle knows, in a sensor's axes (the body's own
  // at the default mount), and the sensor's orientation as the vehicle
  // knows it: the flow's turn prior and de-rotation work from these.
  // Returns the turn from body to sensor axes (the mount's).
  const auto give_attitude = [&](SensorFrame& frame, const Pose& pose) {
    const Quaternion mount_turn = pose.orientation.Conjugate() * state.orientation;
    if (attitude_from_flow) {
      frame.attitude = Attitude::Unknown();
      return mount_turn;
    }
    frame.attitude.angular_velocity_radps = mount_turn.Rotate(known.angular_velocity_radps);
    if (!(known.orientation == state.orientation)) {
      // A measured attitude: the sensor's axes through the known orientation.
      // (The true one, as an ideal source gives, keeps the pose's own.)
      frame.attitude.orientation = known.orientation * mount_turn.Conjugate();
      frame.attitude.planar_psi_rad =
          frame.attitude.planar_psi_rad + (known.planar_psi_rad - state.planar_psi_rad);
    }
    return mount_turn;
  };
  const Quaternion mount_turn = give_attitude(loop.frame, sensor_pose);
  // The other sensors (`sensors:`), each on its own ticks; the others hold.
  for (Channel& ch : channels_) {
    ch.due = k % ch.frame_divisor == 0;
    ch.fresh = ch.due;
    if (!ch.due) continue;
    site_ = {ISensor::kSlot, nullptr, k, false, &ch.sensor_part, &ch.sensor_plugin};
    const Pose pose = ISensor::Mounted(body_camera, ch.sensor->Mount());
    ch.sensor->Capture(t, pose, *environment_, &ch.frame);
    (void)give_attitude(ch.frame, pose);
  }
  site_ = {nullptr, nullptr, k, false, nullptr, nullptr};
  stamps[1] = detail::MonotonicNow();
  site_.slot = IFlow::kSlot;
  const FlowEstimate flow =
      detail::StepOrHoldFlow(*flow_, loop.frame, t, &loop.last_flow, &loop.previous_blind);
  timing.AddFrame(loop.frame);
  // A channel's frames count where it took one: lost and blind frames of every sensor.
  for (const Channel& ch : channels_) {
    if (ch.due) timing.AddFrame(ch.frame);
  }
  if (loop.frame.fresh) {
    if (!loop.frame.blind) {
      loop.blind_since_s = std::numeric_limits<double>::quiet_NaN();
    } else if (std::isnan(loop.blind_since_s)) {
      loop.blind_since_s = t;
    } else if (t - loop.blind_since_s >= max_blind_s_) {
      loop.sensor_blind = true;
    }
  }
  for (Channel& ch : channels_) {
    site_ = {IFlow::kSlot, nullptr, k, false, &ch.flow_part, &ch.flow_plugin};
    if (ch.fresh) {
      ch.flow_now =
          detail::StepOrHoldFlow(*ch.flow, ch.frame, t, &ch.last_flow, &ch.previous_blind);
      ch.fresh = ch.frame.fresh;
    } else {
      ch.flow_now = ch.last_flow;  // between its frames: the last one held
      ch.flow_now.time_s = t;
    }
  }
  site_ = {IFlow::kSlot, nullptr, k, false, nullptr, nullptr};
  if (attitude_from_flow) {
    known = detail::IntegrateFlowRates(loop.flow_attitude, k, T, state, flow, mount_turn,
                                       &loop.pairs_without_rates);
    loop.flow_attitude = known;
  }
  stamps[2] = detail::MonotonicNow();
  ControlInput input = detail::MakeControlInput(t, T, flow, known, state);
  site_.slot = IImu::kSlot;
  input.specific_force_body_mps2 = imu_->SpecificForce();
  sensor_flows_.resize(1 + channels_.size());
  sensor_flows_[0] = {config_.first_sensor_name, sensor_->Mount(), flow, loop.frame.fresh};
  for (std::size_t i = 0; i < channels_.size(); ++i) {
    const Channel& ch = channels_[i];
    sensor_flows_[i + 1] = {ch.name, ch.sensor->Mount(), ch.flow_now, ch.fresh};
  }
  input.sensors = sensor_flows_;
  site_.slot = IController::kSlot;
  const Command command = controller_->Step(input);
  const StateEstimate estimate = controller_->Estimate();
  loop.last_command = command;
  loop.last_estimate = estimate;
  stamps[3] = detail::MonotonicNow();

  // Commands due at this tick's first plant step take effect now, so the
  // record shows the command in force over the first step of the tick.
  auto apply_due = [&loop](std::int64_t step) {
    while (!loop.pending.empty() && loop.pending.front().first <= step) {
      loop.applied = loop.pending.front().second;
      loop.pending.pop_front();
    }
  };
  loop.pending.emplace_back(k * substeps_ + latency_steps_, command);
  if (!loop.have_command) {
    // Until the first command arrives (latency > 0) the body holds the
    // first command: a run starts from the configured state, not from a fall.
    loop.applied = command;
    loop.have_command = true;
  }
  apply_due(k * substeps_);
  site_.slot = IEnvironment::kSlot;
  const Wind wind_now = environment_->WindAt(t, state);

  TickRecord record;
  record.time_s = t;
  record.state = state;
  record.initial = loop.initial;
  record.estimate = estimate;
  record.flow = flow;
  record.command = command;
  record.applied = loop.applied;
  record.wind = wind_now;
  record.frame_loss = loop.frame.loss;
  record.frame_blind = loop.frame.fresh && loop.frame.blind;
  site_.slot = nullptr;  // plugins that add columns name themselves
  recorder.Record(k, record);
  stamps[4] = detail::MonotonicNow();

  site_.slot = IPlant::kSlot;
  PlantStatus status = PlantStatus::kOk;
  const EnvironmentWind wind(*environment_, site_);
  for (int j = 0; j < substeps_ && status == PlantStatus::kOk; ++j) {
    apply_due(k * substeps_ + j);
    // The plant asks for the wind at each stage of its integrator.
    status = plant_->Step(t + j * dt, dt, loop.applied, wind);
  }
  stamps[5] = detail::MonotonicNow();
  timing.AddTick(stamps, detail::ThreadRenderSeconds() - rendered_before,
                 real_time_ && stamps[5] > loop.wall_start_s + t + T);
  // Recording the frame is the recorder's time, not a stage's: it shows as
  // the next tick's lateness in real time, never in a stage's mean.
  if (frames_) {
    site_.slot = nullptr;
    frames_->Append(FramePhase::kLoop, k, loop.frame, input.attitude, flow, command);
    // A further sensor's record holds the attitude its flow was given (its own axes).
    for (std::size_t i = 0; i < channel_frames_.size(); ++i) {
      const Channel& ch = channels_[i];
      if (!ch.due) continue;
      channel_frames_[i]->Append(FramePhase::kLoop, k, ch.frame, ch.frame.attitude, ch.flow_now,
                                 command);
    }
  }
  return status;
}

/// ActiveRun::interrupted_by for a run its host finished early (Finish with
/// ticks left), as against a signal's number.
constexpr int kEndedByHost = -1;

struct Simulation::ActiveRun {
  std::unique_ptr<RunFolder> folder;
  std::unique_ptr<detail::RunRecorder> recorder;  // rows stream to disk as the run goes
  detail::TimingAccumulator timing;
  PlantStatus status = PlantStatus::kOk;
  std::string failure;
  int interrupted_by = 0;
  std::int64_t ticks = 0;
  std::int64_t next_tick = 0;
  bool ticking = false;  ///< started, and no reason to stop yet
};

Simulation::~Simulation() {
  // A run abandoned between Begin() and Finish() (a Python caller that let
  // go): its components are stopped; its staging folder stays, as a killed
  // run's does, and the next run into the folder moves it aside.
  if (active_) {
    std::string ignored;
    StopComponents(&ignored);
  }
}

std::int64_t Simulation::ticks_done() const { return active_ ? active_->next_tick : 0; }

std::int64_t Simulation::ticks_total() const {
  return static_cast<std::int64_t>(
      std::llround(config_.run.GetDouble("duration_s") / context_.loop_period_s));
}

BodyState Simulation::state() const { return plant_->State(); }

RunResult Simulation::Run(const Progress& progress) {
  Begin();
  double last_progress = loop_.wall_start_s;
  while (Step()) {
    const double now = detail::MonotonicNow();
    if (progress && now - last_progress > 0.5) {
      last_progress = now;
      ProgressReport report;
      report.fraction =
          static_cast<double>(active_->next_tick) / static_cast<double>(active_->ticks);
      report.eta_s = (now - loop_.wall_start_s) * (1 - report.fraction) / report.fraction;
      report.hardware = hardware_;
      // As inside a tick: whatever throws here fails the run, which Finish writes.
      try {
        if (hardware_) {
          report.frames_lost = active_->timing.counts().frames_held;
          report.late_ticks = active_->timing.counts().deadline_misses;
          report.sensor = AllSensorsHealth();
        }
        progress(report);
      } catch (const std::exception& e) {
        active_->failure = DescribeFailure(e.what());
        active_->ticking = false;
      }
    }
  }
  return Finish();
}

void Simulation::Begin() {
  if (active_) throw std::logic_error("Simulation::Begin: a run is already under way");
  auto run = std::make_unique<ActiveRun>();
  run->ticks = ticks_total();
  // Checked and locked before any work: a folder that cannot be written, or
  // one another run is writing, is bad input (ConfigError), found now.
  run->folder = std::make_unique<RunFolder>(OutputDirectory());
  write_dir_ = run->folder->staging();
  if (!run->folder->note().empty()) {
    std::fprintf(stderr, "beeloop: note: %s\n", run->folder->note().c_str());
  }
  active_ = std::move(run);
  ActiveRun& s = *active_;

  loop_ = LoopState{};
  for (Channel& ch : channels_) {
    ch.frame = SensorFrame{};
    ch.last_flow = ch.flow_now = FlowEstimate{};
    ch.previous_blind = ch.due = ch.fresh = false;
  }
  run_start_s_.clear();  // this run's start-up, not a previous Run's
  loop_.wall_start_s = detail::MonotonicNow();

  // Everything from the first Start on is caught: whatever throws, every
  // started component is stopped and what was recorded is written (Finish).
  try {
    frames_.reset();
    channel_frames_.clear();
    if (config_.run.GetBool("record_frames")) {
      frames_ = std::make_unique<FrameLogWriter>(write_dir_ / FrameLogWriter::kFileName,
                                                 context_.loop_period_s);
      // Each further sensor's frames on their own ticks: frames-NAME.bfl.
      for (const Channel& ch : channels_) {
        channel_frames_.push_back(std::make_unique<FrameLogWriter>(
            write_dir_ / ChannelFrameLogName(ch.name), context_.loop_period_s));
      }
    }
    const double starting = detail::MonotonicNow();
    StartComponents();
    run_start_s_.emplace_back("start_components_s", detail::MonotonicNow() - starting);
    s.recorder = BeginOutputs();
    loop_.initial = plant_->State();
    loop_.wall_start_s = detail::MonotonicNow();
    run_start_s_.emplace_back("construction_to_first_tick_s",
                              loop_.wall_start_s - constructed_at_s_);
    s.ticking = true;
  } catch (const Interrupted&) {
    s.interrupted_by = InterruptSignal();
  } catch (const std::exception& e) {
    s.failure = DescribeFailure(e.what());
  }
}

bool Simulation::Step() {
  if (!active_) throw std::logic_error("Simulation::Step: no run under way (call Begin first)");
  ActiveRun& s = *active_;
  if (!s.ticking) return false;
  if (s.next_tick >= s.ticks || s.status != PlantStatus::kOk || loop_.sensor_blind) {
    s.ticking = false;
    return false;
  }
  try {
    // A signal ends the run at a tick boundary: every row so far is whole.
    if (InterruptSignal() != 0) throw Interrupted{};
    s.status = Tick(s.next_tick, *s.recorder, s.timing);
    ++s.next_tick;
    return true;
  } catch (const Interrupted&) {
    s.interrupted_by = InterruptSignal();
  } catch (const std::exception& e) {
    s.failure = DescribeFailure(e.what());
  }
  s.ticking = false;
  return false;
}

RunResult Simulation::Finish() {
  if (!active_) throw std::logic_error("Simulation::Finish: no run under way (call Begin first)");
  // The run ends here whatever follows, the throws below included.
  const std::unique_ptr<ActiveRun> run = std::move(active_);
  ActiveRun& s = *run;
  // Finished by its host with ticks left and no other reason to end: an
  // interrupted run (its own, not a process-wide signal's).
  if (s.ticking && s.interrupted_by == 0 && s.failure.empty() && s.next_tick < s.ticks &&
      s.status == PlantStatus::kOk && !loop_.sensor_blind) {
    s.interrupted_by = kEndedByHost;
  }
  const double T = context_.loop_period_s;
  const double wall = detail::MonotonicNow() - loop_.wall_start_s;
  const SensorHealth sensor_health = AllSensorsHealth();  // before Stop: this run's counts
  StopComponents(&s.failure);
  const bool frames_recorded = frames_ != nullptr;  // the pans' frames at least
  if (frames_) {
    try {
      frames_->Finish();
      for (const auto& log : channel_frames_) log->Finish();
    } catch (const std::exception& e) {
      if (s.failure.empty()) s.failure = e.what();
    }
    frames_.reset();
    channel_frames_.clear();
  }

  RunResult result;
  result.output_dir = OutputDirectory();
  result.real_time = real_time_;
  result.timing = s.timing.Finish();
  result.virtual_time_s = static_cast<double>(result.timing.ticks) * T;
  result.wall_time_s = wall;
  result.real_time_factor = wall > 0 ? result.virtual_time_s / wall : 0;
  result.interrupt_signal = s.interrupted_by > 0 ? s.interrupted_by : 0;
  result.metrics = Summarise(result, s.recorder.get(), s.status, s.failure, s.interrupted_by);
  result.metrics.sensor_health = sensor_health;

  // A failure before anything was recorded (no row, no frame): the device is
  // missing, refused or silent through the pans. Nothing is written, and the
  // folder keeps the run that was there. With run.record_frames the pans'
  // frames are the evidence of what went wrong, so that run is written.
  const bool recorded = (s.recorder && !s.recorder->times_s().empty()) || frames_recorded;
  if (!s.failure.empty() && !recorded) {
    s.folder->Abandon();
    throw Error(
        fmt::format("run failed before its first tick: {} (nothing was written; {} is as "
                    "it was)",
                    s.failure, result.output_dir.string()));
  }
  try {
    FinishOutputs(result, s.recorder.get(), s.failure);
    s.folder->Commit();
  } catch (const std::exception& e) {
    // The staging folder stays for the user; its marker says it failed, so
    // the next run into this folder moves it to NAME.failed, not NAME.killed.
    MarkFailed(e.what());
    throw;
  }
  if (!s.failure.empty()) {
    throw Error(fmt::format("run failed at t = {} s: {} (recorded up to then in {})",
                            result.virtual_time_s, s.failure, result.output_dir.string()));
  }
  return result;
}

RunMetrics Simulation::Summarise(const RunResult& result, const detail::RunRecorder* recorder,
                                 PlantStatus status, const std::string& failure,
                                 int interrupted_by) const {
  const auto& run = config_.run;
  const TimingStats& timing = result.timing;
  RunMetrics m;
  m.status = !failure.empty()             ? "failed"
             : interrupted_by != 0        ? "interrupted"
             : loop_.sensor_blind         ? "sensor_blind"
             : status == PlantStatus::kOk ? "completed"
                                          : ToString(status);
  m.status_message =
      !failure.empty() ? failure
      : interrupted_by == kEndedByHost
          ? fmt::format("ended by its host at t = {:.6g} s, before its duration",
                        result.virtual_time_s)
      : interrupted_by != 0 ? fmt::format("{} received at t = {:.6g} s", SignalName(interrupted_by),
                                          result.virtual_time_s)
      : loop_.sensor_blind  ? fmt::format(
                                  "the {} sensor's frames had no usable texture from t = "
                                   "{:.6g} s on, longer than run.max_blind_s = {} s",
                                  config_.slots.at(ISensor::kSlot).plugin, loop_.blind_since_s,
                                  run.GetDouble("max_blind_s"))
                           : plant_->StatusMessage();
  // Real time: a loop that cannot hold its rate is not the loop the
  // configuration describes (run.deadline_policy).
  m.deadline_miss_fraction =
      timing.ticks > 0 ? static_cast<double>(timing.deadline_misses) / timing.ticks : 0.0;
  m.late_ticks = timing.deadline_misses;
  m.frames_lost = timing.frames_held;
  std::copy(std::begin(timing.frames_lost_by_kind), std::end(timing.frames_lost_by_kind),
            std::begin(m.frames_lost_by_kind));
  m.frames_blind = timing.frames_blind;
  if (real_time_ && m.status == "completed" &&
      m.deadline_miss_fraction > run.GetDouble("max_deadline_miss_fraction")) {
    const bool hardware = hardware_;
    const std::string policy = run.GetString("deadline_policy");
    const std::string what = fmt::format(
        "{} of {} ticks ({:.1f} %) ended after their {} s period (run.max_deadline_miss_fraction "
        "= {})",
        timing.deadline_misses, timing.ticks, 100 * m.deadline_miss_fraction,
        context_.loop_period_s, run.GetDouble("max_deadline_miss_fraction"));
    if (policy == "fail" || (policy == "auto" && hardware)) {
      m.status = "missed_deadlines";
      m.status_message = what;
    } else if (policy != "ignore") {
      std::fprintf(stderr, "beeloop: warning: the loop did not keep real time: %s\n", what.c_str());
    }
  }

  // Section IV metrics from every tick.
  static const std::vector<double> kNone;
  const std::vector<double>& t_s = recorder ? recorder->times_s() : kNone;
  const std::vector<double>& v = recorder ? recorder->velocity_mps() : kNone;
  const std::vector<double>& v_est = recorder ? recorder->velocity_estimate_mps() : kNone;
  auto max_abs = [](const std::vector<double>& x) {
    double largest = 0;
    for (double e : x) largest = std::max(largest, std::abs(e));
    return largest;
  };
  m.end_time_s = result.virtual_time_s;
  m.max_abs_velocity_mps = max_abs(v);
  m.max_abs_velocity_estimate_mps = max_abs(v_est);
  const double thr = run.GetDouble("convergence_threshold_mps");
  const double hold = run.GetDouble("convergence_hold_s");
  m.convergence_time_s = ConvergenceTime(t_s, v, thr, hold);
  m.convergence_time_estimate_s = ConvergenceTime(t_s, v_est, thr, hold);

  // What the two numbers above do not show: saturation, attitude, what is
  // left after convergence, and whether the run ended oscillating.
  const double ticks = static_cast<double>(std::max<std::int64_t>(1, timing.ticks));
  m.thrust_limit_fraction = recorder ? recorder->thrust_limited_ticks() / ticks : 0.0;
  m.torque_limit_fraction = recorder ? recorder->torque_limited_ticks() / ticks : 0.0;
  m.max_abs_psi_rad = recorder ? recorder->max_abs_psi_rad() : 0.0;
  m.max_abs_psidot_radps = recorder ? recorder->max_abs_psidot_radps() : 0.0;
  m.metrics_axis = run.GetString("metrics_axis");
  m.convergence_threshold_mps = thr;
  m.convergence_hold_s = hold;
  if (recorder) {
    const std::int64_t* axis = recorder->torque_axis_limited_ticks();
    m.torque_x_limit_fraction = axis[0] / ticks;
    m.torque_y_limit_fraction = axis[1] / ticks;
    m.torque_z_limit_fraction = axis[2] / ticks;
    // The horizontal motion along and across the gust: its direction is the strongest
    // horizontal wind's (+X in still air).
    const auto& vx = recorder->horizontal_velocity_x();
    const auto& vy = recorder->horizontal_velocity_y();
    const auto& wx = recorder->horizontal_wind_x();
    const auto& wy = recorder->horizontal_wind_y();
    double dx = 1, dy = 0, strongest = 0;
    for (std::size_t i = 0; i < wx.size(); ++i) {
      const double w = std::hypot(wx[i], wy[i]);
      if (w > strongest) {
        strongest = w;
        dx = wx[i] / w;
        dy = wy[i] / w;
      }
    }
    std::vector<double> speed(vx.size());
    for (std::size_t i = 0; i < vx.size(); ++i) {
      m.max_abs_velocity_along_gust_mps =
          std::max(m.max_abs_velocity_along_gust_mps, std::abs(vx[i] * dx + vy[i] * dy));
      m.max_abs_velocity_across_gust_mps =
          std::max(m.max_abs_velocity_across_gust_mps, std::abs(-vx[i] * dy + vy[i] * dx));
      speed[i] = std::hypot(vx[i], vy[i]);
      m.max_horizontal_speed_mps = std::max(m.max_horizontal_speed_mps, speed[i]);
    }
    m.convergence_time_horizontal_s = speed.empty() ? kNaN : ConvergenceTime(t_s, speed, thr, hold);
  }
  m.rms_velocity_after_convergence_mps = kNaN;
  if (!std::isnan(m.convergence_time_s)) {
    double sum = 0;
    std::size_t count = 0;
    for (std::size_t i = 0; i < std::min(t_s.size(), v.size()); ++i) {
      if (t_s[i] < m.convergence_time_s) continue;
      sum += v[i] * v[i];
      ++count;
    }
    m.rms_velocity_after_convergence_mps = std::sqrt(sum / static_cast<double>(count));
  }
  m.settling = Settling(t_s, v, thr, m.convergence_time_s);
  // An attitude that chatters between the torque limits while X' looks
  // settled is a limit cycle too.
  if (recorder != nullptr &&
      Settling(t_s, recorder->yaw_rate_radps(), run.GetDouble("limit_cycle_psidot_radps"), 0.0) ==
          "limit_cycle") {
    m.settling = "limit_cycle";
  }
  return m;
}

std::string Simulation::DescribeFailure(const std::string& message) const {
  if (site_.slot == nullptr) return message;
  const std::string plugin =
      site_.plugin != nullptr ? *site_.plugin : config_.slots.at(site_.slot).plugin;
  const std::string part = site_.part != nullptr ? *site_.part : std::string(site_.slot);
  std::string where;
  if (site_.pan != nullptr) {
    where =
        fmt::format("{}during calibration pan '{}'", site_.starting ? "starting " : "", site_.pan);
  } else if (site_.starting) {
    where = "in Start";
  } else {
    where = fmt::format("at tick {} (t = {:.6g} s)", site_.tick,
                        static_cast<double>(site_.tick) * context_.loop_period_s);
  }
  return fmt::format("{} plugin '{}' failed {}: {}", part, plugin, where, message);
}

namespace {

/// SlotMembers() holds one member per slot, in kSlots' order.
template <typename Tuple, std::size_t... I>
constexpr bool InSlotOrder(std::index_sequence<I...>) {
  return ((std::string_view(std::decay_t<std::tuple_element_t<I, Tuple>>::element_type::kSlot) ==
           std::string_view(kSlots[I])) &&
          ...);
}
}  // namespace

std::vector<std::pair<std::string, Component*>> Simulation::Parts() const {
  // The order of kSlots (slots.hpp): the data flow.
  using SlotTuple = decltype(SlotMembers());
  static_assert(std::tuple_size_v<SlotTuple> == kSlots.size() &&
                    InSlotOrder<SlotTuple>(std::make_index_sequence<kSlots.size()>{}),
                "Simulation::SlotMembers must list one member per slot in kSlots' order");
  std::vector<std::pair<std::string, Component*>> parts;
  std::apply([&](const auto&... member) { (parts.emplace_back(member->kSlot, member.get()), ...); },
             SlotMembers());
  return parts;
}

SensorHealth Simulation::AllSensorsHealth() const {
  SensorHealth sum = sensor_->Health();
  for (const Channel& ch : channels_) {
    const SensorHealth h = ch.sensor->Health();
    sum.link_errors += h.link_errors;
    sum.sequence_gaps += h.sequence_gaps;
    sum.duplicates += h.duplicates;
    sum.reordered += h.reordered;
    sum.stale_frames += h.stale_frames;
    sum.clock_steps += h.clock_steps;
    sum.interval_fallbacks += h.interval_fallbacks;
    sum.catch_up_frames += h.catch_up_frames;
  }
  return sum;
}

std::vector<std::pair<std::string, Component*>> Simulation::RecordedParts() const {
  std::vector<std::pair<std::string, Component*>> parts = Parts();
  for (std::size_t i = 0; i < channels_.size(); ++i) {
    const Channel& ch = channels_[i];
    parts.emplace_back(ch.name, channel_columns_[i].get());
    parts.emplace_back(ch.name + "_sensor", ch.sensor.get());
    parts.emplace_back(ch.name + "_flow", ch.flow.get());
  }
  return parts;
}

void Simulation::MarkFailed(const std::string& why) const noexcept {
  try {
    detail::JsonWriter marker;
    marker.BeginObject();
    marker.Key("status").String("failed");
    marker.Key("meaning").String(
        "this run failed before it could take its folder's name; its rows are in "
        "timeseries.partial.csv, or timeseries.csv if it had finished them");
    marker.Key("message").String(why);
    marker.Key("pid").Integer(::getpid());
    marker.EndObject();
    WriteFileAtomically(write_dir_ / kIncompleteMarker, marker.Finish());
  } catch (const std::exception&) {
    // A full disk refuses the new marker too. A rename needs no data block:
    // the "running" marker takes the name that says failed
    // (kFailedMarker), which the next run reads as a failed run.
    std::error_code ec;
    fs::rename(write_dir_ / kIncompleteMarker, write_dir_ / kFailedMarker, ec);
  }
}

std::unique_ptr<detail::RunRecorder> Simulation::BeginOutputs() {
  // A fresh staging folder (RunFolder): nothing of an older run is in it.
  const fs::path& dir = write_dir_;
  WriteFileAtomically(dir / "config.yaml", ResolvedConfigYaml(config_));
  detail::JsonWriter marker;
  marker.BeginObject();
  marker.Key("status").String("running");
  marker.Key("meaning").String(
      "this run has not finished: it is still running, or it was killed. "
      "timeseries.partial.csv holds the rows written so far");
  marker.Key("pid").Integer(::getpid());
  marker.EndObject();
  WriteFileAtomically(dir / kIncompleteMarker, marker.Finish());
  detail::RunRecorder::Options options;
  options.record_every = static_cast<int>(config_.run.GetInt("record_every"));
  options.metrics_axis = config_.run.GetString("metrics_axis")[0];
  options.motion = plant_->Motion();
  options.hardware = hardware_;
  // Real-time runs flush every 2 s of wall time: a bench run keeps its rows.
  options.flush_every_s = real_time_ ? 2.0 : 0.0;
  options.expected_ticks =
      std::llround(config_.run.GetDouble("duration_s") / context_.loop_period_s);
  options.limits = controller_->Limits();
  return std::make_unique<detail::RunRecorder>(dir, RecordedParts(), options);
}

void Simulation::FinishOutputs(const RunResult& result, detail::RunRecorder* recorder,
                               const std::string& failure) const {
  const fs::path& dir = write_dir_;
  if (recorder == nullptr) {
    // The run failed before its first row (a component did not start): the
    // folder still gets every file, with the header-only series.
    WriteFileAtomically(dir / "config.yaml", ResolvedConfigYaml(config_));
    WriteFileAtomically(
        dir / detail::TimeSeriesWriter::kFinalName,
        fmt::format("{}\n", fmt::join(TimeSeriesColumnNames(plant_->Motion(), hardware_), ",")));
  } else {
    recorder->Finish();
  }

  const RunMetrics& m = result.metrics;
  const TimingStats& t = result.timing;
  detail::JsonWriter metrics;
  metrics.BeginObject();
  const bool six_dof = plant_->Motion() == PlantMotion::kSixDof;
  for (const RunMetricField& field : kRunMetrics) {
    if ((field.six_dof_only && !six_dof) || (field.hardware_only && !hardware_)) continue;
    metrics.Key(std::string(field.key));
    if (field.text != nullptr) {
      metrics.String(*field.text(m));
    } else {
      metrics.Number(field.number(m));
    }
  }
  metrics.EndObject();
  WriteFileAtomically(dir / "metrics.json", metrics.Finish());

  char host[256] = {0};
  ::gethostname(host, sizeof host - 1);
  // Wall-clock figures live here, never in the time series, so that the same
  // configuration and seed give byte-identical timeseries.csv and metrics.json.
  detail::JsonWriter meta;
  meta.BeginObject();
  meta.Key("beeloop_version").String(kVersionString);
  meta.Key("compiler").String(abi::kCompilerId);
  meta.Key("stdlib").String(abi::kStdlibId);
  meta.Key("simd").String(kSimdPath);
  meta.Key("host").String(host);
  meta.Key("config_source").String(config_.source.string());
  meta.Key("seed").Integer(config_.run.GetInt("seed"));
  meta.Key("clock").String(real_time_ ? "real_time" : "virtual");
  meta.Key("loop_period_s").Number(context_.loop_period_s);
  meta.Key("plant_step_s").Number(context_.plant_step_s);
  meta.Key("plant_steps_per_tick").Integer(substeps_);
  meta.Key("latency_steps").Integer(latency_steps_);
  meta.Key("flow_gain");
  if (auto g = controller_->Gain()) {
    meta.BeginObject(detail::JsonWriter::Layout::kSingleLine);
    meta.Key("lateral_px_per_s_per_mps").Number(g->lateral_px_per_s_per_mps);
    meta.Key("vertical_px_per_s_per_mps").Number(g->vertical_px_per_s_per_mps);
    meta.Key("rotation_u_px_per_s_per_radps").Number(g->rotation_u_px_per_s_per_radps);
    meta.Key("rotation_v_px_per_s_per_radps").Number(g->rotation_v_px_per_s_per_radps);
    meta.Key("source").String(calibrated_ ? "calibration pan" : "configuration");
    if (predicted_gain_) {
      // A hardware sensor's pans on the model's frames (run.flow_gain_band).
      meta.Key("predicted_lateral_px_per_s_per_mps")
          .Number(predicted_gain_->lateral_px_per_s_per_mps);
      meta.Key("predicted_vertical_px_per_s_per_mps")
          .Number(predicted_gain_->vertical_px_per_s_per_mps);
    }
    if (calibrated_) {
      // What the flow plugin predicts for the same turn from its pixels and
      // the analytic field (per-pixel de-rotation); null when it has none.
      meta.Key("turn_response_u_px_per_s_per_radps").Number(turn_response_u_);
      meta.Key("turn_response_v_px_per_s_per_radps").Number(turn_response_v_);
    }
    meta.EndObject();
  } else {
    meta.Null();
  }
  meta.Key("virtual_time_s").Number(result.virtual_time_s);
  meta.Key("wall_time_s").Number(result.wall_time_s);
  meta.Key("real_time_factor").Number(result.real_time_factor);
  meta.Key("timing").BeginObject();
  meta.Key("ticks").Integer(t.ticks);
  meta.Key("deadline_misses").Integer(t.deadline_misses);
  meta.Key("frames_held").Integer(t.frames_held);
  meta.Key("lateness_mean_s").Number(t.lateness_mean_s);
  meta.Key("lateness_max_s").Number(t.lateness_max_s);
  meta.Key("busy_mean_s").Number(t.busy_mean_s);
  meta.Key("busy_min_s").Number(t.busy_min_s);
  meta.Key("busy_max_s").Number(t.busy_max_s);
  meta.Key("sensor_mean_s").Number(t.sensor_mean_s);
  meta.Key("flow_mean_s").Number(t.flow_mean_s);
  meta.Key("controller_mean_s").Number(t.controller_mean_s);
  meta.Key("plant_mean_s").Number(t.plant_mean_s);
  meta.Key("render_mean_s").Number(t.render_mean_s);
  meta.Key("other_mean_s").Number(t.other_mean_s);
  meta.Key("startup").BeginObject();
  for (const auto* phases : {&construction_s_, &run_start_s_}) {
    for (const auto& [name, seconds] : *phases) meta.Key(name).Number(seconds);
  }
  meta.EndObject();
  meta.EndObject();  // timing
  meta.Key("failure").String(failure);
  meta.Key("components").BeginObject();
  // Every part's cost, summed (NaN stays NaN: an unknown figure is not zero).
  double total_mass_mg = 0, total_power_mW = 0;
  const auto component = [&](const std::string& key, const SlotConfig& sc, const Component& c) {
    const CostEstimate cost = c.Cost();
    total_mass_mg += cost.mass_mg;
    total_power_mW += cost.power_mW;
    meta.Key(key).BeginObject();
    meta.Key("plugin").String(sc.plugin);
    meta.Key("library").String(sc.info->library_path.string());
    meta.Key("mass_mg").Number(cost.mass_mg);
    meta.Key("power_mW").Number(cost.power_mW);
    meta.Key("details");
    WriteMetadata(meta, c.Metadata());
    meta.EndObject();
  };
  for (const auto& [slot, c] : Parts()) component(slot, config_.slots.at(slot), *c);
  // The other sensors of `sensors:`, as NAME_sensor and NAME_flow.
  for (std::size_t i = 0; i < channels_.size(); ++i) {
    const SensorChannelConfig& sc = config_.extra_sensors[i];
    component(sc.name + "_sensor", sc.sensor, *channels_[i].sensor);
    component(sc.name + "_flow", sc.flow, *channels_[i].flow);
  }
  meta.EndObject();  // components
  meta.Key("cost").BeginObject();
  meta.Key("total_mass_mg").Number(total_mass_mg);
  meta.Key("total_power_mW").Number(total_power_mW);
  meta.EndObject();
  meta.EndObject();
  WriteFileAtomically(dir / "metadata.json", meta.Finish());
  std::error_code ec;
  fs::remove(dir / kIncompleteMarker, ec);
}

}  // namespace beeloop
