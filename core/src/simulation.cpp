#include "beeloop/core/simulation.hpp"

#include <fmt/format.h>
#include <signal.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <deque>
#include <limits>

#include "beeloop/core/atomic_file.hpp"
#include "beeloop/core/run_folder.hpp"
#include "beeloop/core/version.hpp"
#include "json_writer.hpp"
#include "timeseries_writer.hpp"

namespace beeloop {

namespace fs = std::filesystem;

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

double MonotonicNow() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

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

/// Thrown inside a run when a signal asked it to end (caught by Run).
struct Interrupted {};

/// A component's details: text as a string, values as a flat list or, when rows x cols
/// matches, as a list of rows.
void WriteMetadata(detail::JsonWriter& json, const std::vector<MetadataEntry>& entries) {
  json.BeginObject();
  for (const MetadataEntry& e : entries) {
    json.Key(e.key);
    const bool matrix =
        e.rows > 1 && e.cols > 0 &&
        static_cast<std::size_t>(e.rows) * static_cast<std::size_t>(e.cols) == e.values.size();
    if (e.values.empty()) {
      json.String(e.text);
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

enum Column : int {
  kT,
  kX,
  kZ,
  kPsi,
  kXdot,
  kZdot,
  kPsidot,
  kXdotB,
  kYdotB,
  kEstXB,
  kEstXdotB,
  kEstYB,
  kEstYdotB,
  kEstPsi,
  kEstPsidot,
  kEstX,
  kEstZ,
  kEstXdot,
  kEstZdot,
  kFlowX,
  kFlowY,
  kFlowConf,
  kFlowValid,
  kCmdF,
  kCmdTau,
  kAppliedF,
  kAppliedTau,
  kWindX,
  kWindZ,
  kColumnCount
};

}  // namespace

const std::vector<std::string>& TimeSeriesColumns() {
  static const std::vector<std::string> kColumns = {"t_s",
                                                    "X_m",
                                                    "Z_m",
                                                    "psi_rad",
                                                    "Xdot_mps",
                                                    "Zdot_mps",
                                                    "psidot_radps",
                                                    "xdot_b_mps",
                                                    "ydot_b_mps",
                                                    "est_x_b_m",
                                                    "est_xdot_b_mps",
                                                    "est_y_b_m",
                                                    "est_ydot_b_mps",
                                                    "est_psi_rad",
                                                    "est_psidot_radps",
                                                    "est_X_m",
                                                    "est_Z_m",
                                                    "est_Xdot_mps",
                                                    "est_Zdot_mps",
                                                    "flow_x_px_per_s",
                                                    "flow_y_px_per_s",
                                                    "flow_confidence",
                                                    "flow_valid_px",
                                                    "cmd_thrust_N",
                                                    "cmd_torque_Nm",
                                                    "applied_thrust_N",
                                                    "applied_torque_Nm",
                                                    "wind_X_mps",
                                                    "wind_Z_mps"};
  return kColumns;
}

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
  environment_ = loader.Create<IEnvironment>(config_.slots.at("environment").plugin);
  sensor_ = loader.Create<ISensor>(config_.slots.at("sensor").plugin);
  flow_ = loader.Create<IFlow>(config_.slots.at("flow").plugin);
  controller_ = loader.Create<IController>(config_.slots.at("controller").plugin);
  plant_ = loader.Create<IPlant>(config_.slots.at("plant").plugin);

  auto configure = [&](Component& component, const std::string& slot) {
    ConfigureSlot(component, config_, slot);
  };
  configure(*environment_, "environment");
  configure(*sensor_, "sensor");
  configure(*flow_, "flow");
  configure(*controller_, "controller");
  configure(*plant_, "plant");

  const auto& run = config_.run;
  const std::string clock = run.GetString("clock");
  bool hardware = false;
  for (const auto& [slot, sc] : config_.slots) hardware = hardware || sc.info->requires_real_time;
  real_time_ = clock == "real_time" || (clock == "auto" && hardware);

  context_.loop_period_s = 1.0 / run.GetDouble("loop_rate_hz");
  substeps_ =
      static_cast<int>(std::ceil(run.GetDouble("plant_rate_hz") * context_.loop_period_s - 1e-9));
  substeps_ = std::max(substeps_, 1);
  context_.plant_step_s = context_.loop_period_s / substeps_;
  latency_steps_ = std::llround(run.GetDouble("latency_s") / context_.plant_step_s);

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
  const Pose start = plant_->SensorPose();
  SensorFrame frame;
  // A hardware sensor timestamps its frames: pans run on the loop's clock too,
  // so that the measured frame interval is the period the pan assumes. The
  // first render of a run compiles shaders and faults in textures (about 8 ms
  // on llvmpipe): one unpaced frame first, or the pan's first interval is short.
  double pan_wall_start = 0;
  site_ = {"sensor", "calibration_h", -1, false};
  if (real_time_) sensor_->Capture(0, start, *environment_, &frame);
  // Mean flow (u, v) per unit rate of a pan: translation (dir_x, dir_z) m/s or yaw rad/s.
  auto pan = [&](double dir_x, double dir_z, double yaw, const char* name) {
    RunContext ctx = context_;
    ctx.seed = DeriveSeed(config_.run.GetInt("seed"), name);
    site_ = {"flow", name, -1, true};
    flow_->Start(ctx);
    site_.starting = false;
    double sum_u = 0, sum_v = 0;
    int count = 0;
    bool have_frame = false;
    pan_wall_start = MonotonicNow();
    for (int k = 0; k <= frames; ++k) {
      if (real_time_) SleepUntil(pan_wall_start + k * T);
      if (InterruptSignal() != 0) throw Interrupted{};
      Pose pose = start;
      pose.x_world_m += dir_x * k * T;
      pose.z_world_m += dir_z * k * T;
      pose.psi_rad += yaw * k * T;
      site_.slot = "sensor";
      sensor_->Capture(k * T, pose, *environment_, &frame);
      if (!frame.fresh) continue;  // lost on the link: the pan averages the frames it has
      const bool first = !have_frame;
      have_frame = true;
      site_.slot = "flow";
      FlowEstimate f = flow_->Step(frame);
      if (first) continue;  // the first frame has no predecessor
      sum_u += f.flow_x_px_per_s;
      sum_v += f.flow_y_px_per_s;
      ++count;
    }
    flow_->Stop();
    if (count == 0) {
      throw Error(fmt::format("calibration pan '{}': no two frames in a row arrived", name));
    }
    return std::pair<double, double>(sum_u / count, sum_v / count);
  };
  const double c = std::cos(start.psi_rad), s = std::sin(start.psi_rad);
  FlowGain gain;
  gain.lateral_px_per_s_per_mps = pan(c * speed, -s * speed, 0, "calibration_h").first / speed;
  gain.vertical_px_per_s_per_mps = pan(s * speed, c * speed, 0, "calibration_v").second / speed;
  const double yaw_rate = config_.run.GetDouble("calibration_yaw_rate_radps");
  const auto [ru, rv] = pan(0, 0, yaw_rate, "calibration_yaw");
  gain.rotation_u_px_per_s_per_radps = ru / yaw_rate;
  gain.rotation_v_px_per_s_per_radps = rv / yaw_rate;
  return gain;
}

RunResult Simulation::Run(const Progress& progress) {
  const auto& run = config_.run;
  const std::uint64_t seed = static_cast<std::uint64_t>(run.GetInt("seed"));
  const double T = context_.loop_period_s;
  const double dt = context_.plant_step_s;
  const auto ticks = static_cast<std::int64_t>(std::llround(run.GetDouble("duration_s") / T));
  const int record_every = static_cast<int>(run.GetInt("record_every"));
  const char axis = run.GetString("metrics_axis")[0];

  auto start = [&](Component& c, const char* slot) {
    RunContext ctx = context_;
    ctx.seed = DeriveSeed(seed, slot);
    site_ = {slot, nullptr, -1, true};
    c.Start(ctx);
    site_ = {};
  };

  // Checked and locked before any work: a folder that cannot be written, or
  // one another run is writing, is bad input (ConfigError), found now.
  RunFolder folder(OutputDirectory());
  write_dir_ = folder.staging();
  if (!folder.note().empty()) std::fprintf(stderr, "beeloop: note: %s\n", folder.note().c_str());

  BodyState initial{};
  // Rows stream to disk as the run goes (timeseries_writer.hpp).
  std::unique_ptr<detail::TimeSeriesWriter> series;
  std::vector<std::pair<std::string, Component*>> recorders;  // slots that add columns
  std::vector<double> row;
  // Metrics use every tick, whatever record_every thins the file to.
  std::vector<double> metric_t, metric_v, metric_v_est;
  const auto expected_rows = static_cast<std::size_t>(std::min<std::int64_t>(ticks, 1 << 22));
  metric_t.reserve(expected_rows);
  metric_v.reserve(expected_rows);
  metric_v_est.reserve(expected_rows);
  std::deque<std::pair<std::int64_t, Command>> pending;  // (apply at plant step, command)
  Command applied{};
  bool have_command = false;
  // Take every queued command due at plant step `step`; the last one holds (ZOH).
  auto apply_due = [&](std::int64_t step) {
    while (!pending.empty() && pending.front().first <= step) {
      applied = pending.front().second;
      pending.pop_front();
    }
  };
  SensorFrame frame;
  FlowEstimate last_flow;
  TimingStats timing;
  timing.busy_min_s = std::numeric_limits<double>::infinity();
  double lateness_sum = 0, busy_sum = 0, sensor_sum = 0, flow_sum = 0, ctrl_sum = 0, plant_sum = 0;
  std::string failure;
  int interrupted_by = 0;
  double wall_start = MonotonicNow();
  double last_progress = wall_start;
  std::int64_t k = 0;
  PlantStatus status = PlantStatus::kOk;

  // Everything from the first Start on is inside the try: whatever throws,
  // every started component is stopped and what was recorded is written.
  try {
    start(*environment_, "environment");
    start(*sensor_, "sensor");
    start(*plant_, "plant");
    calibrated_ = false;
    if (controller_->WantsFlowGainCalibration() && run.GetString("calibrate_flow_gain") == "auto") {
      gain_ = CalibrateFlowGain();
      site_ = {};
      controller_->SetFlowGain(gain_);
      calibrated_ = true;
      // Restart the sensor so that its noise streams begin at the run's seed:
      // the calibration settings must not change the run's sensor noise.
      sensor_->Stop();
      start(*sensor_, "sensor");
    }
    start(*flow_, "flow");
    start(*controller_, "controller");
    std::vector<std::string> columns = TimeSeriesColumns();
    for (const auto& [slot, c] : Parts()) {
      const std::vector<std::string> extra = c->RecordColumns();
      if (extra.empty()) continue;
      recorders.emplace_back(slot, c);
      for (const std::string& name : extra) columns.push_back(slot + "_" + name);
    }
    series = BeginOutputs(columns);
    initial = plant_->State();
    wall_start = MonotonicNow();
    last_progress = wall_start;

    for (; k < ticks && status == PlantStatus::kOk; ++k) {
      // A signal ends the run at a tick boundary: every row so far is whole.
      if (InterruptSignal() != 0) throw Interrupted{};
      const double t = static_cast<double>(k) * T;
      if (real_time_) {
        const double deadline = wall_start + t;
        double now = MonotonicNow();
        if (now < deadline) {
          SleepUntil(deadline);
          now = MonotonicNow();
        }
        const double late = std::max(0.0, now - deadline);
        lateness_sum += late;
        timing.lateness_max_s = std::max(timing.lateness_max_s, late);
      }
      const double t0 = MonotonicNow();
      site_.tick = k;
      site_.slot = "plant";
      const BodyState state = plant_->State();
      site_.slot = "sensor";
      sensor_->Capture(t, plant_->SensorPose(), *environment_, &frame);
      const double t1 = MonotonicNow();
      FlowEstimate flow = last_flow;
      if (frame.fresh) {
        site_.slot = "flow";
        flow = flow_->Step(frame);
        last_flow = flow;
      } else {
        // A frame lost on the link: hold the last flow (the sensor keeps the
        // last good image) rather than read a repeated image as zero motion.
        flow.time_s = t;
        ++timing.frames_held;
      }
      const double t2 = MonotonicNow();
      ControlInput input;
      input.time_s = t;
      input.period_s = T;
      input.flow = flow;
      input.attitude = Attitude{state.psi_rad, state.psidot_radps};
      site_.slot = "controller";
      const Command command = controller_->Step(input);
      const StateEstimate estimate = controller_->Estimate();
      const double t3 = MonotonicNow();
      pending.emplace_back(k * substeps_ + latency_steps_, command);
      if (!have_command) {
        // Until the first command arrives (latency > 0) the body holds the
        // first command: a run starts from the configured state, not from a fall.
        applied = command;
        have_command = true;
      }
      // Commands due at this tick's first plant step take effect now, so the
      // record shows the command in force over the first step of the tick.
      apply_due(k * substeps_);
      site_.slot = "environment";
      const Wind wind_now = environment_->WindAt(t, state);

      // The estimated body velocities rotated to world by the estimated psi.
      const double c = std::cos(estimate.psi_rad), s = std::sin(estimate.psi_rad);
      const double est_xdot_world = estimate.xdot_body_mps * s + estimate.ydot_body_mps * c;
      const double est_zdot_world = estimate.xdot_body_mps * c - estimate.ydot_body_mps * s;
      metric_t.push_back(t);
      metric_v.push_back(axis == 'x' ? state.xdot_world_mps : state.zdot_world_mps);
      metric_v_est.push_back(axis == 'x' ? est_xdot_world : est_zdot_world);
      if (k % record_every == 0) {
        double r[kColumnCount];
        r[kT] = t;
        r[kX] = state.x_world_m;
        r[kZ] = state.z_world_m;
        r[kPsi] = state.psi_rad;
        r[kXdot] = state.xdot_world_mps;
        r[kZdot] = state.zdot_world_mps;
        r[kPsidot] = state.psidot_radps;
        r[kXdotB] = state.xdot_body_mps();
        r[kYdotB] = state.ydot_body_mps();
        r[kEstXB] = estimate.x_body_m;
        r[kEstXdotB] = estimate.xdot_body_mps;
        r[kEstYB] = estimate.y_body_m;
        r[kEstYdotB] = estimate.ydot_body_mps;
        r[kEstPsi] = estimate.psi_rad;
        r[kEstPsidot] = estimate.psidot_radps;
        // World position estimate: integrated body displacements added to the
        // start point (small-angle: body axes ~ world axes about hover).
        r[kEstX] = initial.x_world_m + estimate.y_body_m;
        r[kEstZ] = initial.z_world_m + estimate.x_body_m;
        r[kEstXdot] = est_xdot_world;
        r[kEstZdot] = est_zdot_world;
        r[kFlowX] = flow.flow_x_px_per_s;
        r[kFlowY] = flow.flow_y_px_per_s;
        r[kFlowConf] = flow.confidence;
        r[kFlowValid] = flow.valid_pixels;
        r[kCmdF] = command.thrust_N;
        r[kCmdTau] = command.torque_Nm;
        r[kAppliedF] = applied.thrust_N;
        r[kAppliedTau] = applied.torque_Nm;
        r[kWindX] = wind_now.x_world_mps;
        r[kWindZ] = wind_now.z_world_mps;
        row.assign(r, r + kColumnCount);
        site_.slot = nullptr;  // the recorders below name themselves
        for (const auto& rec : recorders) rec.second->RecordValues(&row);
        if (row.size() != kColumnCount + series_extra_columns_) {
          throw Error(fmt::format("the plugins that add columns recorded {} values for {} columns",
                                  row.size() - kColumnCount, series_extra_columns_));
        }
        series->Append(row.data());
      }

      site_.slot = "plant";
      for (int j = 0; j < substeps_ && status == PlantStatus::kOk; ++j) {
        apply_due(k * substeps_ + j);
        // The first step uses the wind already sampled (and recorded) for this tick.
        const Wind wind = j == 0 ? wind_now : environment_->WindAt(t + j * dt, plant_->State());
        status = plant_->Step(dt, applied, wind);
      }
      const double t4 = MonotonicNow();
      const double busy = t4 - t0;
      busy_sum += busy;
      timing.busy_min_s = std::min(timing.busy_min_s, busy);
      timing.busy_max_s = std::max(timing.busy_max_s, busy);
      sensor_sum += t1 - t0;
      flow_sum += t2 - t1;
      ctrl_sum += t3 - t2;
      plant_sum += t4 - t3;
      if (real_time_ && t4 > wall_start + t + T) ++timing.deadline_misses;
      ++timing.ticks;
      if (progress && t4 - last_progress > 0.5) {
        last_progress = t4;
        const double fraction = static_cast<double>(k + 1) / static_cast<double>(ticks);
        progress(fraction, (t4 - wall_start) * (1 - fraction) / fraction);
      }
    }
  } catch (const Interrupted&) {
    interrupted_by = InterruptSignal();
  } catch (const std::exception& e) {
    failure = DescribeFailure(e.what());
  }
  const double wall = MonotonicNow() - wall_start;
  for (Component* c : std::initializer_list<Component*>{
           controller_.get(), flow_.get(), plant_.get(), sensor_.get(), environment_.get()}) {
    try {
      c->Stop();
    } catch (const std::exception& e) {
      if (failure.empty()) failure = e.what();
    }
  }

  RunResult result;
  result.output_dir = OutputDirectory();
  result.real_time = real_time_;
  result.virtual_time_s = static_cast<double>(timing.ticks) * T;
  result.wall_time_s = wall;
  result.real_time_factor = wall > 0 ? result.virtual_time_s / wall : 0;
  const double n = std::max<double>(1.0, static_cast<double>(timing.ticks));
  timing.lateness_mean_s = lateness_sum / n;
  timing.busy_mean_s = busy_sum / n;
  if (timing.ticks == 0) timing.busy_min_s = 0;
  timing.sensor_mean_s = sensor_sum / n;
  timing.flow_mean_s = flow_sum / n;
  timing.controller_mean_s = ctrl_sum / n;
  timing.plant_mean_s = plant_sum / n;
  result.timing = timing;

  // Section IV metrics from every tick.
  const std::vector<double>& t_s = metric_t;
  const std::vector<double>& v = metric_v;
  const std::vector<double>& v_est = metric_v_est;
  auto max_abs = [](const std::vector<double>& x) {
    double m = 0;
    for (double e : x) m = std::max(m, std::abs(e));
    return m;
  };
  RunMetrics& m = result.metrics;
  m.status = !failure.empty()             ? "failed"
             : interrupted_by != 0        ? "interrupted"
             : status == PlantStatus::kOk ? "completed"
                                          : ToString(status);
  m.status_message = !failure.empty() ? failure
                     : interrupted_by != 0
                         ? fmt::format("{} received at t = {:.6g} s", SignalName(interrupted_by),
                                       result.virtual_time_s)
                         : plant_->StatusMessage();
  result.interrupt_signal = interrupted_by;
  // Real time: a loop that cannot hold its rate is not the loop the
  // configuration describes (run.deadline_policy).
  m.deadline_miss_fraction =
      timing.ticks > 0 ? static_cast<double>(timing.deadline_misses) / timing.ticks : 0.0;
  if (real_time_ && m.status == "completed" &&
      m.deadline_miss_fraction > run.GetDouble("max_deadline_miss_fraction")) {
    bool hardware = false;
    for (const auto& [slot, sc] : config_.slots) hardware = hardware || sc.info->requires_real_time;
    const std::string policy = run.GetString("deadline_policy");
    const std::string what = fmt::format(
        "{} of {} ticks ({:.1f} %) ended after their {} s period (run.max_deadline_miss_fraction "
        "= {})",
        timing.deadline_misses, timing.ticks, 100 * m.deadline_miss_fraction, T,
        run.GetDouble("max_deadline_miss_fraction"));
    if (policy == "fail" || (policy == "auto" && hardware)) {
      m.status = "missed_deadlines";
      m.status_message = what;
    } else if (policy != "ignore") {
      std::fprintf(stderr, "beeloop: warning: the loop did not keep real time: %s\n", what.c_str());
    }
  }
  m.end_time_s = result.virtual_time_s;
  m.max_abs_velocity_mps = max_abs(v);
  m.max_abs_velocity_estimate_mps = max_abs(v_est);
  const double thr = run.GetDouble("convergence_threshold_mps");
  const double hold = run.GetDouble("convergence_hold_s");
  m.convergence_time_s = ConvergenceTime(t_s, v, thr, hold);
  m.convergence_time_estimate_s = ConvergenceTime(t_s, v_est, thr, hold);

  FinishOutputs(result, series.get(), failure);
  folder.Commit();
  if (!failure.empty()) {
    throw Error(fmt::format("run failed at t = {} s: {} (recorded up to then in {})",
                            result.virtual_time_s, failure, result.output_dir.string()));
  }
  return result;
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

std::vector<std::pair<std::string, Component*>> Simulation::Parts() const {
  return {{"environment", environment_.get()},
          {"sensor", sensor_.get()},
          {"flow", flow_.get()},
          {"controller", controller_.get()},
          {"plant", plant_.get()}};
}

std::unique_ptr<detail::TimeSeriesWriter> Simulation::BeginOutputs(
    const std::vector<std::string>& columns) {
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
  series_extra_columns_ = columns.size() - kColumnCount;
  // Real-time runs flush every 2 s of wall time: a bench run keeps its rows.
  return std::make_unique<detail::TimeSeriesWriter>(dir, columns, real_time_ ? 2.0 : 0.0);
}

void Simulation::FinishOutputs(const RunResult& result, detail::TimeSeriesWriter* series,
                               const std::string& failure) const {
  const fs::path& dir = write_dir_;
  if (series == nullptr) {
    // The run failed before its first row (a component did not start): the
    // folder still gets every file, with the header-only series.
    WriteFileAtomically(dir / "config.yaml", ResolvedConfigYaml(config_));
    WriteFileAtomically(dir / detail::TimeSeriesWriter::kFinalName,
                        fmt::format("{}\n", fmt::join(TimeSeriesColumns(), ",")));
  } else {
    series->Finish();
  }

  const RunMetrics& m = result.metrics;
  const TimingStats& t = result.timing;
  detail::JsonWriter metrics;
  metrics.BeginObject();
  metrics.Key("status").String(m.status);
  metrics.Key("status_message").String(m.status_message);
  metrics.Key("end_time_s").Number(m.end_time_s);
  metrics.Key("metrics_axis").String(config_.run.GetString("metrics_axis"));
  metrics.Key("max_abs_velocity_mps").Number(m.max_abs_velocity_mps);
  metrics.Key("convergence_time_s").Number(m.convergence_time_s);
  metrics.Key("max_abs_velocity_estimate_mps").Number(m.max_abs_velocity_estimate_mps);
  metrics.Key("convergence_time_estimate_s").Number(m.convergence_time_estimate_s);
  metrics.Key("convergence_threshold_mps")
      .Number(config_.run.GetDouble("convergence_threshold_mps"));
  metrics.Key("convergence_hold_s").Number(config_.run.GetDouble("convergence_hold_s"));
  metrics.Key("deadline_miss_fraction").Number(m.deadline_miss_fraction);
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
