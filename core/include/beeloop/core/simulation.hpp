#pragma once
/// The scheduler: runs one closed loop from a RunConfig and records it.
///
/// Each loop tick k (period T = 1 / loop_rate_hz, time t_k = k T):
///   1. the sensor captures a frame at the plant's sensor pose,
///   2. the flow plugin turns it into one flow vector,
///   3. the controller turns flow and attitude into a command, which is
///      queued to take effect `latency_s` later (rounded to plant steps),
///   4. the plant integrates n = ceil(T / plant_step) steps of T / n over the
///      period, applying queued commands when their time comes and holding
///      each until the next (zero-order hold), with the environment's wind.
/// Virtual time runs as fast as possible and gives bit-identical results for
/// the same configuration and seed. Real time paces each tick to an absolute
/// CLOCK_MONOTONIC deadline t0 + k T and records lateness and deadline misses.

#include <deque>
#include <filesystem>
#include <functional>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <tuple>
#include <vector>

#include "beeloop/core/config.hpp"
#include "beeloop/core/controller.hpp"
#include "beeloop/core/environment.hpp"
#include "beeloop/core/flow.hpp"
#include "beeloop/core/frame_log.hpp"
#include "beeloop/core/imu.hpp"
#include "beeloop/core/plant.hpp"
#include "beeloop/core/plugin_loader.hpp"
#include "beeloop/core/run_folder.hpp"
#include "beeloop/core/sensor.hpp"

namespace beeloop {

namespace detail {
class RunRecorder;
class TimingAccumulator;
}  // namespace detail

/// Wall-clock accounting of the loop (filled in both clock modes).
struct TimingStats {
  std::int64_t ticks = 0;
  std::int64_t deadline_misses = 0;  ///< ticks whose work ended after the next deadline (real time)
  std::int64_t frames_held = 0;      ///< ticks with no fresh frame: the last flow was held
  /// frames_held by SensorFrame::loss (index: the FrameLoss code; kNone's stays 0).
  std::int64_t frames_lost_by_kind[kFrameLossKinds] = {};
  std::int64_t frames_blind = 0;  ///< fresh frames flagged blind (SensorFrame::blind)
  double lateness_mean_s = 0;     ///< tick start minus its deadline (real time; 0 in virtual)
  double lateness_max_s = 0;
  double busy_mean_s = 0;  ///< work per tick (capture + flow + control + other + plant)
  double busy_min_s = 0;
  double busy_max_s = 0;
  /// Per-stage means per tick. sensor: the whole capture, render included;
  /// render: the part of it in IEnvironment::Render; other: the tick's
  /// bookkeeping (commands due, the wind) and its time-series row; plant: the
  /// plant's steps alone.
  double sensor_mean_s = 0;
  double flow_mean_s = 0;
  double controller_mean_s = 0;
  double plant_mean_s = 0;
  double render_mean_s = 0;
  double other_mean_s = 0;
};

/// Section IV metrics of one run.
struct RunMetrics {
  /// "completed", "failed", "interrupted" (a signal), "missed_deadlines"
  /// (run.deadline_policy), "sensor_blind" (run.max_blind_s), or the plant
  /// status that ended the run.
  std::string status;
  std::string status_message;
  double end_time_s = 0;
  double max_abs_velocity_mps = 0;           ///< max |X'| (true world velocity along metrics_axis)
  double convergence_time_s = 0;             ///< NaN when it never converged
  double max_abs_velocity_estimate_mps = 0;  ///< same from the flow-based estimate
  double convergence_time_estimate_s = 0;
  /// Real-time runs: fraction of ticks that ended after their period (0 when virtual).
  double deadline_miss_fraction = 0;
  /// Fraction of ticks whose computed command was at a limit of the
  /// controller's (IController::Limits): thrust at either bound, |torque| at its.
  double thrust_limit_fraction = 0;
  double torque_limit_fraction = 0;
  double max_abs_psi_rad = 0;       ///< largest true |psi|
  double max_abs_psidot_radps = 0;  ///< largest true |psi'|
  /// RMS of the metrics-axis velocity from the convergence time to the end;
  /// NaN when the run never converged.
  double rms_velocity_after_convergence_mps = 0;
  /// How the run ended, beyond its status (docs/recording.md): "converged",
  /// "limit_cycle" (a sustained oscillation above the convergence threshold
  /// over the final window) or "not_converged".
  std::string settling;
  // The settings the metrics were taken with (run.metrics_axis, ...).
  std::string metrics_axis;
  double convergence_threshold_mps = 0;
  double convergence_hold_s = 0;
  // A 6-DOF plant's (kRunMetrics: six_dof_only). The gust's horizontal direction is that of
  // the strongest horizontal wind of the run (+X when there was none).
  double max_abs_velocity_along_gust_mps = 0;   ///< max |v_h . d|, d the gust's direction
  double max_abs_velocity_across_gust_mps = 0;  ///< max |v_h . (Z x d)|
  double max_horizontal_speed_mps = 0;          ///< max |v_h|
  /// Convergence of the horizontal speed |v_h| (the paper's rule); NaN if never.
  double convergence_time_horizontal_s = 0;
  double torque_x_limit_fraction = 0;  ///< ticks with |tau_x| at its limit
  double torque_y_limit_fraction = 0;
  double torque_z_limit_fraction = 0;
  // A run with a hardware plugin's (kRunMetrics: hardware_only): its ticks, its
  // sensor's frames by what became of them, and the sensor's link counters.
  std::int64_t late_ticks = 0;
  std::int64_t frames_lost = 0;
  std::int64_t frames_lost_by_kind[kFrameLossKinds] = {};
  std::int64_t frames_blind = 0;
  SensorHealth sensor_health;
};

/// One key of metrics.json. `kRunMetrics` is the one list: the run writes
/// metrics.json from it, `beeloop metrics` generates the table of
/// docs/recording.md and the Python module of key names
/// (core/python/beeloop_metrics.py), and the sweep and `beeloop compare` read
/// the keys it names.
struct RunMetricField {
  std::string_view key;
  std::string_view meaning;
  double (*number)(const RunMetrics&);            ///< for a number (NaN: null)
  const std::string* (*text)(const RunMetrics&);  ///< for a string, else nullptr
  /// Written only for a 6-DOF plant: a planar run's metrics.json keeps 0.x's keys.
  bool six_dof_only = false;
  /// Written only for a run with a hardware plugin (ClassInfo::requires_real_time).
  bool hardware_only = false;
};

// clang-format off
inline constexpr RunMetricField kRunMetrics[] = {
    {"status", "completed, failed, interrupted, missed_deadlines, or the plant status that ended the run", nullptr, [](const RunMetrics& m) { return &m.status; }},
    {"status_message", "why, when the run did not complete", nullptr, [](const RunMetrics& m) { return &m.status_message; }},
    {"end_time_s", "virtual time at the end", [](const RunMetrics& m) { return m.end_time_s; }, nullptr},
    {"metrics_axis", "the world velocity the Section IV metrics use (x: X', z: Z')", nullptr, [](const RunMetrics& m) { return &m.metrics_axis; }},
    {"max_abs_velocity_mps", "max |X'| (true, along metrics_axis), paper Section IV", [](const RunMetrics& m) { return m.max_abs_velocity_mps; }, nullptr},
    {"convergence_time_s", "first time after the peak when |X'| stays under the threshold for the hold time; null if never", [](const RunMetrics& m) { return m.convergence_time_s; }, nullptr},
    {"max_abs_velocity_estimate_mps", "the same from the flow-based estimate", [](const RunMetrics& m) { return m.max_abs_velocity_estimate_mps; }, nullptr},
    {"convergence_time_estimate_s", "the same from the flow-based estimate", [](const RunMetrics& m) { return m.convergence_time_estimate_s; }, nullptr},
    {"convergence_threshold_mps", "run.convergence_threshold_mps (paper: 0.1)", [](const RunMetrics& m) { return m.convergence_threshold_mps; }, nullptr},
    {"convergence_hold_s", "run.convergence_hold_s (paper: 0.5)", [](const RunMetrics& m) { return m.convergence_hold_s; }, nullptr},
    {"deadline_miss_fraction", "real-time runs: ticks that ended after their period", [](const RunMetrics& m) { return m.deadline_miss_fraction; }, nullptr},
    {"settling", "converged, limit_cycle or not_converged", nullptr, [](const RunMetrics& m) { return &m.settling; }},
    {"rms_velocity_after_convergence_mps", "RMS of the metrics-axis velocity from convergence on; null if never converged", [](const RunMetrics& m) { return m.rms_velocity_after_convergence_mps; }, nullptr},
    {"thrust_limit_fraction", "ticks whose thrust was at a limit of the controller's", [](const RunMetrics& m) { return m.thrust_limit_fraction; }, nullptr},
    {"torque_limit_fraction", "ticks with a torque at its limit (any axis)", [](const RunMetrics& m) { return m.torque_limit_fraction; }, nullptr},
    {"max_abs_psi_rad", "largest true |psi| (the planar projection)", [](const RunMetrics& m) { return m.max_abs_psi_rad; }, nullptr},
    {"max_abs_psidot_radps", "largest true |psi'| (the rate about z_b)", [](const RunMetrics& m) { return m.max_abs_psidot_radps; }, nullptr},
    {"max_abs_velocity_along_gust_mps", "max horizontal speed along the gust's direction (6-DOF)", [](const RunMetrics& m) { return m.max_abs_velocity_along_gust_mps; }, nullptr, true},
    {"max_abs_velocity_across_gust_mps", "max horizontal speed across it (6-DOF)", [](const RunMetrics& m) { return m.max_abs_velocity_across_gust_mps; }, nullptr, true},
    {"max_horizontal_speed_mps", "max |(X', Y')| (6-DOF)", [](const RunMetrics& m) { return m.max_horizontal_speed_mps; }, nullptr, true},
    {"convergence_time_horizontal_s", "the paper's convergence rule on |(X', Y')|; null if never (6-DOF)", [](const RunMetrics& m) { return m.convergence_time_horizontal_s; }, nullptr, true},
    {"torque_x_limit_fraction", "ticks with |tau| about x_b at its limit (6-DOF)", [](const RunMetrics& m) { return m.torque_x_limit_fraction; }, nullptr, true},
    {"torque_y_limit_fraction", "the same about y_b (6-DOF)", [](const RunMetrics& m) { return m.torque_y_limit_fraction; }, nullptr, true},
    {"torque_z_limit_fraction", "the same about z_b (6-DOF)", [](const RunMetrics& m) { return m.torque_z_limit_fraction; }, nullptr, true},
    {"late_ticks", "ticks that ended after their period (hardware)", [](const RunMetrics& m) { return double(m.late_ticks); }, nullptr, false, true},
    {"frames_lost", "frames lost (every sensor's), each holding its sensor's last flow (hardware)", [](const RunMetrics& m) { return double(m.frames_lost); }, nullptr, false, true},
    {"frames_lost_timeout", "of those: nothing answered within frame_timeout_s", [](const RunMetrics& m) { return double(m.frames_lost_by_kind[int(FrameLoss::kTimeout)]); }, nullptr, false, true},
    {"frames_lost_corrupt", "of those: the frame failed its framing, checksum or length checks", [](const RunMetrics& m) { return double(m.frames_lost_by_kind[int(FrameLoss::kCorrupt)]); }, nullptr, false, true},
    {"frames_lost_geometry", "of those: the frame had another size than requested", [](const RunMetrics& m) { return double(m.frames_lost_by_kind[int(FrameLoss::kGeometry)]); }, nullptr, false, true},
    {"frames_lost_binning", "of those: the frame had another binning than requested", [](const RunMetrics& m) { return double(m.frames_lost_by_kind[int(FrameLoss::kBinning)]); }, nullptr, false, true},
    {"frames_lost_version", "of those: the device spoke another protocol version", [](const RunMetrics& m) { return double(m.frames_lost_by_kind[int(FrameLoss::kVersion)]); }, nullptr, false, true},
    {"frames_lost_read_error", "of those: the port or bus read failed", [](const RunMetrics& m) { return double(m.frames_lost_by_kind[int(FrameLoss::kReadError)]); }, nullptr, false, true},
    {"frames_lost_other", "of those: lost for a reason the sensor did not give", [](const RunMetrics& m) { return double(m.frames_lost_by_kind[int(FrameLoss::kOther)]); }, nullptr, false, true},
    {"frames_blind", "fresh frames with no usable texture, handed on with zero confidence (hardware)", [](const RunMetrics& m) { return double(m.frames_blind); }, nullptr, false, true},
    {"link_errors", "device messages that failed framing, checksum, length or version (hardware)", [](const RunMetrics& m) { return double(m.sensor_health.link_errors); }, nullptr, false, true},
    {"sequence_gaps", "device messages never received (hardware)", [](const RunMetrics& m) { return double(m.sensor_health.sequence_gaps); }, nullptr, false, true},
    {"duplicate_messages", "device messages received twice (hardware)", [](const RunMetrics& m) { return double(m.sensor_health.duplicates); }, nullptr, false, true},
    {"reordered_messages", "device messages received after a later one (hardware)", [](const RunMetrics& m) { return double(m.sensor_health.reordered); }, nullptr, false, true},
    {"stale_frames", "answers to an earlier request, dropped (hardware)", [](const RunMetrics& m) { return double(m.sensor_health.stale_frames); }, nullptr, false, true},
    {"clock_steps", "device timestamps that stepped; those frames took the host's interval (hardware)", [](const RunMetrics& m) { return double(m.sensor_health.clock_steps); }, nullptr, false, true},
    {"interval_fallbacks", "frames whose measured interval was out of bounds; the ticks' was used (hardware)", [](const RunMetrics& m) { return double(m.sensor_health.interval_fallbacks); }, nullptr, false, true},
    {"catch_up_frames", "of those: shorter than the bound, ticks run back to back after a stall (hardware)", [](const RunMetrics& m) { return double(m.sensor_health.catch_up_frames); }, nullptr, false, true},
};
// clang-format on

/// The key of kRunMetrics that names `key`, checked at compile time where
/// used in a constant expression: a misspelt metric does not build.
[[nodiscard]] consteval std::string_view MetricKey(std::string_view key) {
  for (const RunMetricField& f : kRunMetrics) {
    if (f.key == key) return f.key;
  }
  throw "not a key of kRunMetrics";
}

/// The metrics table as Markdown (docs/recording.md, between its markers).
[[nodiscard]] std::string RunMetricsMarkdown();
/// A Python module naming every key (core/python/beeloop_metrics.py).
[[nodiscard]] std::string RunMetricsPython();

/// "limit_cycle", "converged" or "not_converged" for a velocity record, as
/// RunMetrics::settling (docs/recording.md gives the rule).
[[nodiscard]] std::string Settling(const std::vector<double>& t_s, const std::vector<double>& v,
                                   double threshold, double convergence_time_s);

/// Convergence time as the paper defines it: the first sample, at or after
/// the peak of |v|, after which |v| stays below `threshold` for the following
/// `hold_s`. (Starting the search at the peak keeps the quiet start of a run,
/// before the gust, from counting as convergence.) NaN if never.
[[nodiscard]] double ConvergenceTime(const std::vector<double>& t_s, const std::vector<double>& v,
                                     double threshold, double hold_s);

struct RunResult {
  std::filesystem::path output_dir;
  RunMetrics metrics;
  TimingStats timing;
  bool real_time = false;
  double virtual_time_s = 0;
  double wall_time_s = 0;
  double real_time_factor = 0;  ///< virtual / wall
  /// The signal that ended the run early (status "interrupted"), else 0.
  int interrupt_signal = 0;
};

class Simulation {
 public:
  /// Creates and configures every component. Throws PluginError or ConfigError.
  Simulation(RunConfig config, PluginLoader& loader);

  /// What a progress line shows: the fraction done in [0, 1], the estimated
  /// seconds left and, for a run with a hardware plugin, the health so far.
  struct ProgressReport {
    double fraction = 0;
    double eta_s = 0;
    bool hardware = false;
    std::int64_t frames_lost = 0;  ///< ticks whose frame was lost (the flow held)
    std::int64_t late_ticks = 0;   ///< ticks that ended after their period
    SensorHealth sensor;
  };
  /// Called about twice a second of wall time.
  using Progress = std::function<void(const ProgressReport& report)>;

  /// Run to completion (or until the plant leaves its flight volume) and write
  /// the run folder. Throws Error when a component fails mid-run; what was
  /// recorded up to then is still written, with status "failed".
  /// Run() is Begin(), Step() until it returns false, then Finish().
  RunResult Run(const Progress& progress = {});

  ~Simulation();
  Simulation(const Simulation&) = delete;
  Simulation& operator=(const Simulation&) = delete;

  /// The run tick by tick, with the same bytes out as Run(). Begin() claims the
  /// run folder, starts the components and runs the calibration pans; Step()
  /// runs one loop tick and returns false, running none, once the run is over
  /// (its duration reached, the plant out of its flight volume, the sensor
  /// blind, a component failed or a signal came); Finish() stops the components,
  /// writes the folder and returns or throws what Run() would. Finish() with
  /// ticks left ends the run as interrupted ("ended by its host"). Begin() throws
  /// ConfigError when the folder cannot be claimed; a failure while starting is
  /// kept for Finish(), and Step() then returns false at once.
  void Begin();
  bool Step();
  RunResult Finish();
  /// Between Begin() and Finish().
  [[nodiscard]] bool running() const { return active_ != nullptr; }
  /// Ticks run so far in this run.
  [[nodiscard]] std::int64_t ticks_done() const;
  /// Ticks the configured duration holds.
  [[nodiscard]] std::int64_t ticks_total() const;
  /// The plant's state now (after the last tick's plant steps).
  [[nodiscard]] BodyState state() const;
  /// The last tick's frame, flow, controller output and estimate (zero before the first).
  [[nodiscard]] const SensorFrame& last_frame() const { return loop_.frame; }
  [[nodiscard]] const FlowEstimate& last_flow() const { return loop_.last_flow; }
  [[nodiscard]] const Command& last_command() const { return loop_.last_command; }
  [[nodiscard]] const StateEstimate& last_estimate() const { return loop_.last_estimate; }

  /// Whether a slot holds a hardware plugin (ClassInfo::requires_real_time).
  [[nodiscard]] bool hardware() const { return hardware_; }

  [[nodiscard]] const RunConfig& config() const { return config_; }
  [[nodiscard]] bool real_time() const { return real_time_; }
  [[nodiscard]] std::filesystem::path OutputDirectory() const;

 private:
  /// Starts the components in the order the loop needs them: environment,
  /// sensor and plant, then the calibration pans (which run flow through the
  /// sensor), then flow and controller.
  void StartComponents();
  void StartComponent(Component& component, const char* slot);
  FlowGain CalibrateFlowGain();
  /// One loop tick k (the steps in this file's header): paces it in real
  /// time, records it, and returns the plant's status after its steps.
  PlantStatus Tick(std::int64_t k, detail::RunRecorder& recorder,
                   detail::TimingAccumulator& timing);
  /// Stops every component, in the reverse of the data flow; the first
  /// failure goes into `failure` if that is still empty.
  void StopComponents(std::string* failure);
  /// The run's status and Section IV metrics from what it recorded.
  [[nodiscard]] RunMetrics Summarise(const RunResult& result, const detail::RunRecorder* recorder,
                                     PlantStatus status, const std::string& failure,
                                     int interrupted_by) const;
  /// The slots in the table's order (SlotNames()), for recording and metadata.
  [[nodiscard]] std::vector<std::pair<std::string, Component*>> Parts() const;
  /// Writes config.yaml and the incomplete marker into the staging folder,
  /// and opens the streamed time series.
  /// The model's frame of a calibration pan at `pose`: the environment's
  /// rendering for the sensor's camera as luminance, at frame->image's size.
  void ModelFrame(double time_s, const Pose& pose, const Attitude& attitude, SensorFrame* frame);
  std::unique_ptr<detail::RunRecorder> BeginOutputs();
  /// Mark the staging folder as a failed run's (best effort).
  void MarkFailed(const std::string& why) const noexcept;
  /// Completes the time series, writes metrics.json and metadata.json, and
  /// removes the marker. `recorder` is null when the run failed before it began.
  void FinishOutputs(const RunResult& result, detail::RunRecorder* recorder,
                     const std::string& failure) const;
  /// "SLOT plugin 'NAME' failed WHERE: message" for the call in progress.
  [[nodiscard]] std::string DescribeFailure(const std::string& message) const;

  RunConfig config_;
  PluginPtr<IEnvironment> environment_;
  PluginPtr<ISensor> sensor_;
  PluginPtr<IImu> imu_;
  PluginPtr<IFlow> flow_;
  PluginPtr<IController> controller_;
  PluginPtr<IPlant> plant_;
  /// The six members in the order of kSlots (slots.hpp), the one place they are listed: the
  /// constructor creates and configures, and Parts() lists, by walking it (a static_assert in
  /// simulation.cpp checks the order against kSlots).
  auto SlotMembers() { return std::tie(environment_, sensor_, imu_, flow_, controller_, plant_); }
  auto SlotMembers() const {
    return std::tie(environment_, sensor_, imu_, flow_, controller_, plant_);
  }
  /// A sensor of `sensors:` after the first (config_.extra_sensors), with the
  /// flow plugin that reads it and what the loop carries for it.
  struct Channel {
    std::string name;
    int frame_divisor = 1;  ///< a frame every N ticks
    PluginPtr<ISensor> sensor;
    PluginPtr<IFlow> flow;
    SensorFrame frame;
    FlowEstimate last_flow;  ///< its plugin's last Step (StepOrHoldFlow)
    FlowEstimate flow_now;   ///< this tick's, held between its frames
    bool previous_blind = false;
    bool due = false;    ///< this tick is one of its frames' (k a multiple of frame_divisor)
    bool fresh = false;  ///< computed from a frame of this tick
    // For failure messages and seeds: `sensors.NAME` and `sensors.NAME.flow`, and the plugins.
    std::string sensor_part, flow_part, sensor_plugin, flow_plugin;
  };
  std::vector<Channel> channels_;
  /// ControlInput::sensors' storage: the first sensor's, then each channel's.
  std::vector<SensorFlow> sensor_flows_;
  /// With run.record_frames: each channel's frame log (ChannelFrameLogName).
  std::vector<std::unique_ptr<FrameLogWriter>> channel_frames_;
  /// The channels' flow columns (NAME_flow_x_px_per_s, ...), as the recorder's parts.
  std::vector<std::unique_ptr<Component>> channel_columns_;
  /// Every part that records columns: Parts(), then each channel's flow
  /// values, sensor plugin and flow plugin (prefixed NAME, NAME_sensor, NAME_flow).
  [[nodiscard]] std::vector<std::pair<std::string, Component*>> RecordedParts() const;
  /// Every sensor's link counters, summed (metrics.json, the progress line).
  [[nodiscard]] SensorHealth AllSensorsHealth() const;
  bool real_time_ = false;
  double max_blind_s_ = 1;        ///< run.max_blind_s
  bool hardware_ = false;         ///< a slot holds a hardware plugin (requires_real_time)
  bool hardware_sensor_ = false;  ///< the sensor slot's plugin is hardware
  /// The calibration pans' gain on the model's frames (a hardware sensor's check).
  std::optional<FlowGain> predicted_gain_;
  Image model_rgb_;  ///< ModelFrame's rendering
  RunContext context_;
  int substeps_ = 1;
  std::int64_t latency_steps_ = 0;
  bool calibrated_ = false;
  /// Where start-up went, in order (metadata.json -> timing.startup, seconds):
  /// creating the plugins and configuring each slot (the construction's), then
  /// the last Run's: the calibration pans, starting the components, and from
  /// construction to the first tick.
  std::vector<std::pair<std::string, double>> construction_s_;
  std::vector<std::pair<std::string, double>> run_start_s_;
  double constructed_at_s_ = 0;
  FlowGain gain_;
  /// Mean over the calibration turn's frames of the flow plugin's own
  /// rotational response (FlowEstimate), beside the turn's measured flow per
  /// rad/s in metadata; NaN when the plugin computes none.
  double turn_response_u_ = std::numeric_limits<double>::quiet_NaN();
  double turn_response_v_ = std::numeric_limits<double>::quiet_NaN();

  /// What the loop carries from one tick to the next.
  struct LoopState {
    /// Commands waiting for their plant step: (apply at step, command).
    std::deque<std::pair<std::int64_t, Command>> pending;
    Command applied{};  ///< in force now (zero-order hold)
    bool have_command = false;
    SensorFrame frame;
    FlowEstimate last_flow;
    Command last_command{};         ///< the controller's output at the last tick
    StateEstimate last_estimate{};  ///< the controller's estimate at the last tick
    bool previous_blind = false;    ///< the last fresh frame was blind (StepOrHoldFlow)
    BodyState initial;              ///< the plant's state at the first tick
    double wall_start_s = 0;        ///< CLOCK_MONOTONIC at tick 0
    /// Virtual time of the first of the blind frames in a row up to now; NaN when
    /// the last frame was not blind (lost frames neither start nor end a run of them).
    double blind_since_s = std::numeric_limits<double>::quiet_NaN();
    bool sensor_blind = false;  ///< blind for longer than run.max_blind_s: the run ends
    /// `imu: none`: the attitude integrated from the flow's fitted rates
    /// (core/src/flow_attitude.hpp), as of the last tick.
    Attitude flow_attitude = Attitude::Unknown();
    int pairs_without_rates = 0;  ///< IntegrateFlowRates' count; -1 once rates came
  };
  LoopState loop_;

  /// The component call in progress, for a failure's message (literals only).
  struct CallSite {
    const char* slot = nullptr;  ///< null: outside any one plugin's call
    const char* pan = nullptr;   ///< the calibration pan, if in one
    std::int64_t tick = -1;
    bool starting = false;
    /// A channel's part (`sensors.NAME`, `sensors.NAME.flow`) and plugin, in
    /// place of the slot's; they live in channels_.
    const std::string* part = nullptr;
    const std::string* plugin = nullptr;
  };
  CallSite site_;
  /// Where this run's files go until it ends: the RunFolder's staging folder.
  std::filesystem::path write_dir_;
  /// frames.bfl while a run records its frames (run.record_frames).
  std::unique_ptr<FrameLogWriter> frames_;
  /// A run between Begin() and Finish(): its folder, recorder and outcome so far.
  struct ActiveRun;
  std::unique_ptr<ActiveRun> active_;
};

/// Configure one slot's component from the config. A rejected value becomes
/// PluginError(kConfigureFailed) naming the file, slot, plugin, key and where
/// the value came from (bad input); any other failure becomes Error (a failed run).
void ConfigureSlot(Component& component, const RunConfig& config, const std::string& slot);

/// The loop's timing that `config` gives every component (period, plant
/// step); `real_time` false and seed 0. `substeps`, if given, receives the
/// plant steps per tick.
[[nodiscard]] RunContext LoopContext(const RunConfig& config, int* substeps = nullptr);

/// Per-component seed derived from the run seed (SplitMix64 of seed and slot).
[[nodiscard]] std::uint64_t DeriveSeed(std::uint64_t run_seed, const std::string& slot);

}  // namespace beeloop
