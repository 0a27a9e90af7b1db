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
#include <tuple>
#include <utility>

#include "beeloop/core/atomic_file.hpp"
#include "beeloop/core/frame_log.hpp"
#include "beeloop/core/recording.hpp"
#include "beeloop/core/run_folder.hpp"
#include "beeloop/core/slots.hpp"
#include "beeloop/core/version.hpp"
#include "flow_to_control.hpp"
#include "json_writer.hpp"
#include "monotonic_clock.hpp"
#include "pan_average.hpp"
#include "run_recorder.hpp"
#include "timeseries_writer.hpp"

namespace beeloop {

namespace fs = std::filesystem;

namespace {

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

void ConfigureSlot(Component& component, const RunConfig& config, const std::string& slot) {
  const SlotConfig& sc = config.slots.at(slot);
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

std::string RunMetricsMarkdown() {
  std::string md = "| key | meaning | written by |\n|---|---|---|\n";
  for (const RunMetricField& f : kRunMetrics) {
    md += fmt::format("| `{}` | {} | {} |\n", f.key, f.meaning,
                      f.six_dof_only    ? "6-DOF plants"
                      : f.hardware_only ? "hardware runs"
                                        : "every run");
  }
  return md;
}

std::string RunMetricsPython() {
  std::string py =
      "\"\"\"The keys of a beeloop run's metrics.json.\n\n"
      "Generated by `beeloop metrics --python` from kRunMetrics\n"
      "(core/include/beeloop/core/simulation.hpp); do not edit (a test checks that this\n"
      "file is current). Scripts name keys through `Metric` so that a renamed key fails\n"
      "loudly.\n\"\"\"\n\n\n"
      "class Metric:\n"
      "    \"\"\"Each key's name as an attribute of the same name.\"\"\"\n\n";
  for (const RunMetricField& f : kRunMetrics) {
    py += fmt::format("    {0} = \"{0}\"  # {1}\n", f.key, f.meaning);
  }
  py +=
      "\n\n# Every run's keys, in order; then those a 6-DOF plant adds; then those a run with a "
      "hardware\n# plugin adds.\nKEYS = (\n";
  for (const RunMetricField& f : kRunMetrics) {
    if (!f.six_dof_only && !f.hardware_only) py += fmt::format("    \"{}\",\n", f.key);
  }
  py += ")\nSIX_DOF_KEYS = (\n";
  for (const RunMetricField& f : kRunMetrics) {
    if (f.six_dof_only) py += fmt::format("    \"{}\",\n", f.key);
  }
  py += ")\nHARDWARE_KEYS = (\n";
  for (const RunMetricField& f : kRunMetrics) {
    if (f.hardware_only) py += fmt::format("    \"{}\",\n", f.key);
  }
  py += ")\n";
  return py;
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
  hardware_ = hardware;
  real_time_ = clock == "real_time" || (clock == "auto" && hardware);

  context_ = LoopContext(config_, &substeps_);
  latency_steps_ = std::llround(run.GetDouble("latency_s") / context_.plant_step_s);
  max_blind_s_ = run.GetDouble("max_blind_s");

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
  // Mean flow (u, v) per unit rate of a pan: translation `velocity` (world, m/s) or a turn
  // about the sensor's optical axis (rad/s).
  auto pan = [&](const Vec3& velocity, double yaw, FramePhase phase) {
    const char* name = ToString(phase);
    RunContext ctx = context_;
    ctx.seed = DeriveSeed(config_.run.GetInt("seed"), name);
    site_ = {IFlow::kSlot, name, -1, true};
    flow_->Start(ctx);
    site_.starting = false;
    detail::PanAverage average;
    pan_wall_start = detail::MonotonicNow();
    for (int k = 0; k <= frames; ++k) {
      if (real_time_) SleepUntil(pan_wall_start + k * T);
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
      site_.slot = ISensor::kSlot;
      sensor_->Capture(k * T, pose, *environment_, &frame);
      const Attitude attitude{pose.orientation, {0, 0, yaw}, pose.planar_psi_rad};
      frame.attitude.angular_velocity_radps = attitude.angular_velocity_radps;
      if (!frame.fresh) {  // lost on the link: the pan averages the frames it has
        if (frames_) frames_->Append(phase, k, frame, attitude, FlowEstimate{}, kNoCommand);
        continue;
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
  return gain;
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
  StartComponent(*controller_, IController::kSlot);
}

void Simulation::StopComponents(std::string* failure) {
  for (Component* c : std::initializer_list<Component*>{
           controller_.get(), flow_.get(), plant_.get(), sensor_.get(), environment_.get()}) {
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
  const Pose sensor_pose = ISensor::Mounted(plant_->SensorPose(), sensor_->Mount());
  sensor_->Capture(t, sensor_pose, *environment_, &loop.frame);
  // The body rates in the sensor's axes (the body's own at the default mount).
  loop.frame.attitude.angular_velocity_radps =
      (sensor_pose.orientation.Conjugate() * state.orientation)
          .Rotate(state.angular_velocity_body_radps);
  stamps[1] = detail::MonotonicNow();
  site_.slot = IFlow::kSlot;
  const FlowEstimate flow = detail::StepOrHoldFlow(*flow_, loop.frame, t, &loop.last_flow);
  timing.AddFrame(loop.frame);
  if (loop.frame.fresh) {
    if (!loop.frame.blind) {
      loop.blind_since_s = std::numeric_limits<double>::quiet_NaN();
    } else if (std::isnan(loop.blind_since_s)) {
      loop.blind_since_s = t;
    } else if (t - loop.blind_since_s >= max_blind_s_) {
      loop.sensor_blind = true;
    }
  }
  stamps[2] = detail::MonotonicNow();
  const ControlInput input = detail::MakeControlInput(t, T, flow, Attitude::Of(state), state);
  site_.slot = IController::kSlot;
  const Command command = controller_->Step(input);
  const StateEstimate estimate = controller_->Estimate();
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
  }
  return status;
}

RunResult Simulation::Run(const Progress& progress) {
  const double T = context_.loop_period_s;
  const auto ticks =
      static_cast<std::int64_t>(std::llround(config_.run.GetDouble("duration_s") / T));

  // Checked and locked before any work: a folder that cannot be written, or
  // one another run is writing, is bad input (ConfigError), found now.
  RunFolder folder(OutputDirectory());
  write_dir_ = folder.staging();
  if (!folder.note().empty()) std::fprintf(stderr, "beeloop: note: %s\n", folder.note().c_str());

  loop_ = LoopState{};
  run_start_s_.clear();                           // this run's start-up, not a previous Run's
  std::unique_ptr<detail::RunRecorder> recorder;  // rows stream to disk as the run goes
  detail::TimingAccumulator timing;
  PlantStatus status = PlantStatus::kOk;
  std::string failure;
  int interrupted_by = 0;
  loop_.wall_start_s = detail::MonotonicNow();

  // Everything from the first Start on is inside the try: whatever throws,
  // every started component is stopped and what was recorded is written.
  try {
    frames_.reset();
    if (config_.run.GetBool("record_frames")) {
      frames_ = std::make_unique<FrameLogWriter>(write_dir_ / FrameLogWriter::kFileName, T);
    }
    const double starting = detail::MonotonicNow();
    StartComponents();
    run_start_s_.emplace_back("start_components_s", detail::MonotonicNow() - starting);
    recorder = BeginOutputs();
    loop_.initial = plant_->State();
    loop_.wall_start_s = detail::MonotonicNow();
    double last_progress = loop_.wall_start_s;
    run_start_s_.emplace_back("construction_to_first_tick_s",
                              loop_.wall_start_s - constructed_at_s_);
    for (std::int64_t k = 0; k < ticks && status == PlantStatus::kOk && !loop_.sensor_blind; ++k) {
      // A signal ends the run at a tick boundary: every row so far is whole.
      if (InterruptSignal() != 0) throw Interrupted{};
      status = Tick(k, *recorder, timing);
      const double now = detail::MonotonicNow();
      if (progress && now - last_progress > 0.5) {
        last_progress = now;
        ProgressReport report;
        report.fraction = static_cast<double>(k + 1) / static_cast<double>(ticks);
        report.eta_s = (now - loop_.wall_start_s) * (1 - report.fraction) / report.fraction;
        report.hardware = hardware_;
        if (hardware_) {
          const TimingStats so_far = timing.Finish();
          report.frames_lost = so_far.frames_held;
          report.late_ticks = so_far.deadline_misses;
          report.sensor = sensor_->Health();
        }
        progress(report);
      }
    }
  } catch (const Interrupted&) {
    interrupted_by = InterruptSignal();
  } catch (const std::exception& e) {
    failure = DescribeFailure(e.what());
  }
  const double wall = detail::MonotonicNow() - loop_.wall_start_s;
  const SensorHealth sensor_health = sensor_->Health();  // before Stop: this run's counts
  StopComponents(&failure);
  if (frames_) {
    try {
      frames_->Finish();
    } catch (const std::exception& e) {
      if (failure.empty()) failure = e.what();
    }
    frames_.reset();
  }

  RunResult result;
  result.output_dir = OutputDirectory();
  result.real_time = real_time_;
  result.timing = timing.Finish();
  result.virtual_time_s = static_cast<double>(result.timing.ticks) * T;
  result.wall_time_s = wall;
  result.real_time_factor = wall > 0 ? result.virtual_time_s / wall : 0;
  result.interrupt_signal = interrupted_by;
  result.metrics = Summarise(result, recorder.get(), status, failure, interrupted_by);
  result.metrics.sensor_health = sensor_health;

  FinishOutputs(result, recorder.get(), failure);
  folder.Commit();
  if (!failure.empty()) {
    throw Error(fmt::format("run failed at t = {} s: {} (recorded up to then in {})",
                            result.virtual_time_s, failure, result.output_dir.string()));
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
      !failure.empty()      ? failure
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
  const std::string plugin = config_.slots.at(site_.slot).plugin;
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
  return fmt::format("{} plugin '{}' failed {}: {}", site_.slot, plugin, where, message);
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
  return std::make_unique<detail::RunRecorder>(dir, Parts(), options);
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
  for (const auto& [slot, c] : Parts()) {
    const SlotConfig& sc = config_.slots.at(slot);
    const CostEstimate cost = c->Cost();
    meta.Key(slot).BeginObject();
    meta.Key("plugin").String(sc.plugin);
    meta.Key("library").String(sc.info->library_path.string());
    meta.Key("mass_mg").Number(cost.mass_mg);
    meta.Key("power_mW").Number(cost.power_mW);
    meta.Key("details");
    WriteMetadata(meta, c->Metadata());
    meta.EndObject();
  }
  meta.EndObject();  // components
  meta.EndObject();
  WriteFileAtomically(dir / "metadata.json", meta.Finish());
  std::error_code ec;
  fs::remove(dir / kIncompleteMarker, ec);
}

}  // namespace beeloop
