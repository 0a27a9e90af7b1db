#pragma once
/// Design-space sweeps (paper Section IV, Table I): a grid of `beeloop run`
/// points over configuration settings, each run in its own process and its
/// own run folder, summarised in one CSV and drawn as Fig. 11-style box plots.
///
/// A sweep file:
///
///   base: hover.yaml                 # a run configuration, relative to this file
///   set:                             # applied to every point (optional)
///     run.duration_s: 120
///   axes:                            # every combination; the first axis varies slowest
///     flow.plugin: [image_interpolation, lucas_kanade]
///     sensor.resolution_px: [32, 64, 128, 256]
///     arrangement:                   # a case axis: named cases of settings made together
///       down: {sensors.front.enabled: false}
///       both: {}
///   plot:                            # optional: how Fig. 11 groups the points
///     panels: [flow.plugin]          # one panel per value (at most two axes)
///     bars: [sensor.resolution_px]   # one box per value of each of these axes
///
/// Parsing is strict, like run configurations: errors name file:line:column.

#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "beeloop/core/simulation.hpp"

namespace beeloop {
struct RunConfig;
}

namespace beeloop::sweep {

/// One swept setting: `SECTION.KEY` and its values as YAML scalars (the text
/// passed to `--set`, quoted where YAML needs it). Or a case axis: a plain
/// NAME whose values are named cases, each a set of settings made together
/// (a sensor arrangement: which sensors are on and how each is mounted).
struct Axis {
  std::string key;
  std::vector<std::string> values;  ///< a case axis: the case names
  std::vector<std::string> labels;  ///< the same values as plain text (no YAML quotes)
  /// Per value, the `SECTION.KEY=VALUE` settings it makes: one for a
  /// setting's axis, any number (none: the base as it is) for a case.
  std::vector<std::vector<std::string>> settings;
  bool is_case = false;
};

struct SweepSpec {
  std::filesystem::path file;           ///< the sweep file
  std::filesystem::path base;           ///< the base run configuration (absolute)
  std::vector<std::string> fixed;       ///< `SECTION.KEY=VALUE` applied to every point
  std::vector<Axis> axes;               ///< in file order
  std::vector<std::string> panel_axes;  ///< plot.panels (keys of `axes`)
  std::vector<std::string> bar_axes;    ///< plot.bars (keys of `axes`); all axes if absent
  std::size_t PointCount() const;
};

/// One point of the grid.
struct Point {
  std::size_t index = 0;
  std::string id;                      ///< "p000", "p001", ... (zero-padded to the count)
  std::vector<std::string> labels;     ///< one per axis, in axis order (Axis::labels)
  std::vector<std::string> overrides;  ///< fixed settings, then one per axis
};

/// Reads and checks a sweep file. Throws beeloop::ConfigError naming
/// file:line:column, what was expected and what was found.
[[nodiscard]] SweepSpec LoadSweepFile(const std::filesystem::path& file);

/// Every combination of the axes, first axis slowest.
[[nodiscard]] std::vector<Point> ExpandGrid(const SweepSpec& spec);

/// `I/N` (0 <= I < N): the points a shard of a cluster job array runs are those
/// with index % N == I. Throws ConfigError for anything else.
struct Shard {
  std::size_t index = 0, count = 1;
  [[nodiscard]] bool Owns(const Point& p) const { return p.index % count == index; }
};
[[nodiscard]] Shard ParseShard(const std::string& text);

/// Where a point's run folder is under a sweep folder: `DIR/points/<id>`.
[[nodiscard]] std::filesystem::path PointDirectory(const std::filesystem::path& sweep_dir,
                                                   const Point& p);

/// The outcome of one point as read back from its run folder.
struct PointResult {
  std::string status;  ///< the run's status (metrics.json), e.g. "completed", "failed"
  /// metrics.json values as written there (empty when not run).
  std::string max_abs_velocity_mps, convergence_time_s, max_abs_velocity_estimate_mps,
      convergence_time_estimate_s;
  /// The figures beyond those two (metrics.json; empty for a run written
  /// before they existed): settling, then kExtraMetrics in that order.
  std::string settling;
  std::vector<std::string> extra_metrics;
  /// metadata.json's cost figures per slot (kCostSlots order), mass then
  /// power, as written there ("nan" for unknown).
  std::vector<std::string> slot_mass_mg, slot_power_mW;
  /// Their sums; NaN if any slot's is unknown.
  double total_mass_mg = 0, total_power_mW = 0;
};

/// The slots whose costs summary.csv lists, in its column order.
inline constexpr const char* kCostSlots[] = {"sensor", "flow",        "controller",
                                             "plant",  "environment", "imu"};

/// metrics.json's numbers that summary.csv lists after the paper's four, in order.
inline constexpr std::string_view kExtraMetrics[] = {
    MetricKey("rms_velocity_after_convergence_mps"),
    MetricKey("thrust_limit_fraction"),
    MetricKey("torque_limit_fraction"),
    MetricKey("max_abs_psi_rad"),
    MetricKey("max_abs_psidot_radps"),
};

/// What a point's run folder holds.
struct PointReading {
  enum class State {
    kNotRun,       ///< no result yet: no metadata.json (written last) or no metrics.json
    kDone,         ///< a finished run: `result` holds it
    kDamaged,      ///< metrics.json or metadata.json cannot be read, is not JSON or lacks a field
    kInterrupted,  ///< the run was cut short (status "interrupted"): its figures are partial
  };
  State state = State::kNotRun;
  std::optional<PointResult> result;  ///< set when kDone
  /// kDamaged, kInterrupted: one line naming the file and what is wrong with it.
  std::string problem;
};

/// Reads `<run_dir>/metrics.json` and metadata.json. Never throws for what a
/// folder holds: a damaged or interrupted point is a point to run again, not
/// a reason to stop the sweep.
[[nodiscard]] PointReading ReadPoint(const std::filesystem::path& run_dir);

/// ReadPoint(run_dir).result: the point's result if it is done, nullopt otherwise.
[[nodiscard]] std::optional<PointResult> ReadPointResult(const std::filesystem::path& run_dir);

/// The summary table: a header, then one row per point in grid order:
/// point, each axis, status, the Section IV metrics, then the design's cost:
/// total_mass_mg, total_power_mW and each slot's mass and power. `results[i]` belongs to
/// `points[i]`; a nullopt is written with the status `no_result[i]` ("not_run",
/// "failed", "damaged", "interrupted") and empty figures. Deterministic: no
/// wall-clock figures.
[[nodiscard]] std::string SummaryCsv(const SweepSpec& spec, const std::vector<Point>& points,
                                     const std::vector<std::optional<PointResult>>& results,
                                     const std::vector<std::string>& no_result);

/// The non-dominated points (docs/cost-models.md): of the points with every
/// objective finite, those that no other point matches or beats on all of
/// them while beating on one. All objectives are minimised; points equal on
/// every objective are all on the front. Returns one flag per row.
[[nodiscard]] std::vector<bool> ParetoFront(const std::vector<std::vector<double>>& objectives);

/// pareto.csv: summary.csv's header and the rows of the completed points on
/// the front of (max |X'|, convergence time, total power, total mass).
[[nodiscard]] std::string ParetoCsv(const SweepSpec& spec, const std::vector<Point>& points,
                                    const std::vector<std::optional<PointResult>>& results);

/// An estimate of a point's work, in arbitrary units proportional to its
/// wall time on one core, from its resolved configuration and the camera its
/// configured sensor plugin reports (ISensor::Camera): ticks (duration_s x
/// loop_rate_hz) times the per-tick cost of the rendered samples (the camera's
/// width x height x supersample^2), the flow on the sensor's image, and a
/// fixed part. Calibrated on this machine's hover and 256 px runs
/// (docs/performance.md); it only orders points.
[[nodiscard]] double EstimatedWork(const RunConfig& config, const CameraSpec& camera);

/// The order to start points in so that a pool of workers finishes together:
/// longest first by `work` (ties keep their grid order). Returns positions
/// into `work`.
[[nodiscard]] std::vector<std::size_t> LongestFirst(const std::vector<double>& work);

}  // namespace beeloop::sweep
