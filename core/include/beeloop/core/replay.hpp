#pragma once
/// Replay: a flow plugin (and, optionally, a controller) run on the frames a
/// run recorded (frames.bfl, `run.record_frames: true`), with the run's own
/// configuration and any `--set` changes on top. `beeloop replay` is the
/// command; docs/recording.md, "Replaying recorded frames".
///
/// The replay calls the plugins exactly as the loop did: the flow plugin is
/// started with the run's seed and period and stepped on every fresh frame,
/// the last flow is held over a lost frame, and the controller gets the
/// recorded attitude with the replayed flow. Replaying the recorded plugins
/// therefore gives back the recorded flow and commands bit for bit; that is
/// how the replay is tested. A controller that asks for the flow gain G is
/// given the gain that the replayed flow plugin measures on the recorded
/// calibration pans, as the loop would have measured it.

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "beeloop/core/plugin_loader.hpp"
#include "beeloop/core/types.hpp"

namespace beeloop {

struct ReplayOptions {
  std::filesystem::path run_dir;       ///< a run folder that holds frames.bfl
  std::vector<std::string> overrides;  ///< KEY=VALUE on the run's config.yaml (`--set`)
  bool controller = false;             ///< also replay the controller on the replayed flow
  std::filesystem::path output_dir;    ///< empty: RUN/replay-<flow plugin>
  /// A sensor of the run's `sensors:` after the first: its flow plugin on its
  /// own frames (frames-NAME.bfl; output RUN/replay-NAME-<flow plugin>).
  /// Empty: the first sensor's.
  std::string sensor;
};

struct ReplayResult {
  std::filesystem::path output_dir;
  std::string flow_plugin;
  std::size_t loop_frames = 0;  ///< loop ticks replayed (fresh or held)
  std::size_t fresh_frames = 0;
  double flow_step_mean_s = 0;  ///< wall time of one flow Step
  /// Largest |replayed - recorded| over the loop, per component (px/s).
  double max_flow_difference_px_per_s = 0;
  /// Largest |replayed - recorded| command (controller replays; else 0).
  double max_thrust_difference_N = 0;
  double max_torque_difference_Nm = 0;
  std::optional<FlowGain> gain;  ///< what the replayed pans measured, if the controller asked
};

/// Runs the replay and writes `replay.csv`, `replay.json` and the resolved
/// `config.yaml` into the output folder (a transaction, as for runs).
/// Throws ConfigError on bad input (no such run, no frames.bfl, a damaged
/// log, a bad override) and Error when a plugin fails.
ReplayResult Replay(const ReplayOptions& options, PluginLoader& loader);

}  // namespace beeloop
