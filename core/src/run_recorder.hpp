#pragma once
/// The recording half of a run, apart from the loop that produces it:
/// `RunRecorder` streams timeseries.csv (the core's columns, then those of
/// plugins that add their own) and keeps, for every tick whatever
/// `run.record_every` thins the file to, the samples the Section IV metrics
/// need; `TimingAccumulator` turns per-tick wall-clock stamps into
/// `TimingStats`.

#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "beeloop/core/component.hpp"
#include "beeloop/core/recording.hpp"
#include "beeloop/core/simulation.hpp"
#include "timeseries_writer.hpp"

namespace beeloop::detail {

class RunRecorder {
 public:
  /// The slots, in order, whose components may add columns (`RecordColumns`).
  using Parts = std::vector<std::pair<std::string, Component*>>;

  struct Options {
    int record_every = 1;      ///< one row of the file per this many ticks
    char metrics_axis = 'x';   ///< 'x' or 'z': the velocity the metrics use
    double flush_every_s = 0;  ///< wall seconds between flushes; 0 = when 64 KiB wait
    std::int64_t expected_ticks = 0;
    CommandLimits limits;                       ///< the controller's, for the ticks at a limit
    PlantMotion motion = PlantMotion::kPlanar;  ///< which columns (Writes)
    bool hardware = false;                      ///< a hardware plugin's columns too (Writes)
  };

  /// Opens `dir`/timeseries.partial.csv with the header. Throws Error.
  RunRecorder(const std::filesystem::path& dir, const Parts& parts, const Options& options);

  /// One tick: metric samples always, a row when the tick is due for one.
  /// Throws Error when a plugin's columns do not match its values or the disk
  /// refuses the row.
  void Record(std::int64_t tick, const TickRecord& record);

  /// Flushes, fsyncs and renames the series to timeseries.csv.
  void Finish() { series_.Finish(); }

  /// Per tick: time, true and estimated velocity along the metrics axis.
  [[nodiscard]] const std::vector<double>& times_s() const { return t_s_; }
  [[nodiscard]] const std::vector<double>& velocity_mps() const { return v_; }
  [[nodiscard]] const std::vector<double>& velocity_estimate_mps() const { return v_est_; }
  /// Per tick: the true yaw rate psi'.
  [[nodiscard]] const std::vector<double>& yaw_rate_radps() const { return psidot_; }
  /// Ticks whose computed command was at a limit (thrust either bound, |torque| its bound).
  [[nodiscard]] std::int64_t thrust_limited_ticks() const { return thrust_limited_; }
  [[nodiscard]] std::int64_t torque_limited_ticks() const { return torque_limited_; }
  /// Ticks with the torque about x_b, y_b, z_b at its limit.
  [[nodiscard]] const std::int64_t* torque_axis_limited_ticks() const {
    return torque_axis_limited_;
  }
  /// A 6-DOF plant's: the horizontal true velocity and wind at each tick (empty for planar).
  [[nodiscard]] const std::vector<double>& horizontal_velocity_x() const { return vh_x_; }
  [[nodiscard]] const std::vector<double>& horizontal_velocity_y() const { return vh_y_; }
  [[nodiscard]] const std::vector<double>& horizontal_wind_x() const { return wh_x_; }
  [[nodiscard]] const std::vector<double>& horizontal_wind_y() const { return wh_y_; }
  /// Largest true |psi| and |psi'| over the ticks.
  [[nodiscard]] double max_abs_psi_rad() const { return max_abs_psi_; }
  [[nodiscard]] double max_abs_psidot_radps() const { return max_abs_psidot_; }

 private:
  std::vector<std::pair<std::string, Component*>> recorders_;  ///< parts that add columns
  std::size_t extra_columns_ = 0;
  Options options_;
  TimeSeriesWriter series_;
  std::vector<double> row_;
  std::vector<double> t_s_, v_, v_est_, psidot_;
  std::int64_t thrust_limited_ = 0, torque_limited_ = 0;
  std::int64_t torque_axis_limited_[3] = {0, 0, 0};
  std::vector<double> vh_x_, vh_y_, wh_x_, wh_y_;
  double max_abs_psi_ = 0, max_abs_psidot_ = 0;
};

/// Sums of per-tick wall-clock figures, and the statistics made from them.
class TimingAccumulator {
 public:
  /// How late a real-time tick started after its deadline (>= 0).
  void AddLateness(double late_s);
  static constexpr int kStamps = 6;
  /// One tick's stamps: start, after capture, after flow, after control,
  /// after the tick's bookkeeping and record (commands due, the wind, the
  /// time-series row), after the plant; `render_s` of the capture was the
  /// environment's render; `missed` when it ended after the next deadline.
  void AddTick(const double (&stamps)[kStamps], double render_s, bool missed);
  /// The tick's frame as the sensor delivered it: a lost one (by kind), a blind one.
  void AddFrame(const SensorFrame& frame) {
    if (!frame.fresh) {
      ++stats_.frames_held;
      ++stats_.frames_lost_by_kind[static_cast<int>(frame.loss)];
    } else if (frame.blind) {
      ++stats_.frames_blind;
    }
  }
  [[nodiscard]] std::int64_t ticks() const { return stats_.ticks; }
  /// The counts so far (ticks, misses, frames held, lost and blind); the means
  /// are Finish's.
  [[nodiscard]] const TimingStats& counts() const { return stats_; }
  /// Means over the ticks so far (zeros when there were none).
  [[nodiscard]] TimingStats Finish() const;

 private:
  TimingStats stats_;
  double lateness_sum_ = 0;
  double busy_sum_ = 0;
  double stage_sum_[kStamps - 1] = {};
  double render_sum_ = 0;
  bool any_ = false;
};

}  // namespace beeloop::detail
