#pragma once
/// `beeloop compare`: several run folders side by side, as the paper's Fig. 10
/// sets a hardware-sensor run beside a sensor-model run of the same
/// configuration. The tables are computed here; the figure is drawn by the
/// bundled script beeloop_compare.py. Internal to the CLI; not installed.

#include <array>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "beeloop/core/simulation.hpp"

namespace beeloop::cli {

/// The Section IV metrics of metrics.json that the comparison reports, in
/// table order (docs/recording.md).
inline constexpr std::array<std::string_view, 4> kComparedMetrics = {
    MetricKey("max_abs_velocity_mps"), MetricKey("convergence_time_s"),
    MetricKey("max_abs_velocity_estimate_mps"), MetricKey("convergence_time_estimate_s")};

/// Metric values in kComparedMetrics order; nullopt where metrics.json holds
/// null (a run that never converged) or where a difference has no value.
using MetricValues = std::array<std::optional<double>, kComparedMetrics.size()>;

/// What the comparison reads from one finished run folder.
struct RunFolder {
  std::filesystem::path folder;  ///< as the user named it
  std::string label;
  std::string sensor_plugin;  ///< metadata.json components.sensor.plugin
  std::string status;         ///< metrics.json status
  std::string metrics_axis;   ///< metrics.json metrics_axis: "x" or "z"
  MetricValues metrics;
  std::vector<double> t_s;           ///< timeseries.csv, strictly increasing
  std::vector<double> Xdot_mps;      ///< true world velocity along X
  std::vector<double> est_Xdot_mps;  ///< its flow-based estimate
};

/// Reads `folder`. Throws ConfigError naming the file (and the column or key)
/// when the folder is missing or incomplete (it holds incomplete.json or lacks
/// metrics.json), or a file lacks what the comparison or its figure needs.
/// The label is left empty.
[[nodiscard]] RunFolder ReadRunFolder(const std::filesystem::path& folder);

/// RMS differences of one run from the first over their common time span.
struct RmsDifference {
  double Xdot_mps;
  double est_Xdot_mps;
};

/// One row of the comparison: a run and its differences from the first run.
struct ComparisonRow {
  const RunFolder* run;
  MetricValues difference;  ///< this run's metric minus the first run's
  /// Over the common time span, rows matched by t_s; nullopt when the run is
  /// not on the first run's time grid there.
  std::optional<RmsDifference> rms;
};

/// RMS of `run`'s Xdot_mps and est_Xdot_mps minus `reference`'s over the span
/// both cover, rows matched by t_s. nullopt when, inside that span, the two
/// runs do not sample the same times (another loop rate or record_every).
[[nodiscard]] std::optional<RmsDifference> RmsDifferenceFrom(const RunFolder& run,
                                                             const RunFolder& reference);

/// One row per run, differences from runs.front().
[[nodiscard]] std::vector<ComparisonRow> CompareRuns(const std::vector<RunFolder>& runs);

/// The table as `beeloop compare` prints it: aligned columns, a unit line.
[[nodiscard]] std::string ComparisonText(const std::vector<ComparisonRow>& rows);

/// The table as CSV, one row per run; "n/a" where a value does not exist.
[[nodiscard]] std::string ComparisonCsv(const std::vector<ComparisonRow>& rows);

/// `beeloop compare DIR... -o PNG [--csv CSV] [--labels ...]`: prints the
/// table, writes the CSV, then draws the figure. Returns the exit code; bad
/// input throws ConfigError.
int CompareCommand(const std::vector<std::string>& folders, const std::string& png_path,
                   const std::string& csv_path, const std::vector<std::string>& labels);

}  // namespace beeloop::cli
