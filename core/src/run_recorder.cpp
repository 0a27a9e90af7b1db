#include "run_recorder.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include "beeloop/core/errors.hpp"

namespace beeloop::detail {

namespace {

std::vector<std::string> Header(const RunRecorder::Parts& parts, PlantMotion motion,
                                bool hardware) {
  std::vector<std::string> columns = TimeSeriesColumnNames(motion, hardware);
  for (const auto& [slot, component] : parts) {
    for (const std::string& name : component->RecordColumns()) columns.push_back(slot + "_" + name);
  }
  return columns;
}

}  // namespace

RunRecorder::RunRecorder(const std::filesystem::path& dir, const Parts& parts,
                         const Options& options)
    : options_(options),
      series_(dir, Header(parts, options.motion, options.hardware), options.flush_every_s) {
  for (const auto& part : parts) {
    const std::size_t n = part.second->RecordColumns().size();
    if (n == 0) continue;
    recorders_.push_back(part);
    extra_columns_ += n;
  }
  const auto expected = static_cast<std::size_t>(
      std::clamp<std::int64_t>(options.expected_ticks, 0, std::int64_t{1} << 22));
  t_s_.reserve(expected);
  v_.reserve(expected);
  v_est_.reserve(expected);
  psidot_.reserve(expected);
  row_.reserve(kTimeSeriesColumns.size() + extra_columns_);
}

void RunRecorder::Record(std::int64_t tick, const TickRecord& r) {
  // Metrics use every tick, whatever record_every thins the file to.
  const bool x = options_.metrics_axis == 'x';
  t_s_.push_back(r.time_s);
  v_.push_back(x ? r.state.velocity_world_mps.x : r.state.velocity_world_mps.z);
  v_est_.push_back(x ? r.EstimatedXdotWorld() : r.EstimatedZdotWorld());
  // std::clamp returns the bound itself, so a clamped command equals it exactly.
  const CommandLimits& lim = options_.limits;
  if (r.command.thrust_N >= lim.thrust_max_N || r.command.thrust_N <= lim.thrust_min_N) {
    ++thrust_limited_;
  }
  // A tick counts once when any axis is at its limit.
  const Vec3& tau = r.command.torque_body_Nm;
  const bool at_limit[3] = {std::abs(tau.x) >= lim.torque_max_Nm.x,
                            std::abs(tau.y) >= lim.torque_max_Nm.y,
                            std::abs(tau.z) >= lim.torque_max_Nm.z};
  if (at_limit[0] || at_limit[1] || at_limit[2]) ++torque_limited_;
  for (int i = 0; i < 3; ++i) torque_axis_limited_[i] += at_limit[i];
  if (options_.motion == PlantMotion::kSixDof) {
    vh_x_.push_back(r.state.velocity_world_mps.x);
    vh_y_.push_back(r.state.velocity_world_mps.y);
    wh_x_.push_back(r.wind.velocity_world_mps.x);
    wh_y_.push_back(r.wind.velocity_world_mps.y);
  }
  const double psidot = r.state.angular_velocity_body_radps.z;
  psidot_.push_back(psidot);
  max_abs_psi_ = std::max(max_abs_psi_, std::abs(r.state.Planar().psi_rad));
  max_abs_psidot_ = std::max(max_abs_psidot_, std::abs(psidot));
  if (tick % options_.record_every != 0) return;

  row_.clear();
  for (const TimeSeriesColumn& column : kTimeSeriesColumns) {
    if (Writes(column, options_.motion, options_.hardware)) row_.push_back(column.value(r));
  }
  const std::size_t own = row_.size();
  for (const auto& recorder : recorders_) recorder.second->RecordValues(&row_);
  if (row_.size() != own + extra_columns_) {
    throw Error(fmt::format("the plugins that add columns recorded {} values for {} columns",
                            row_.size() - own, extra_columns_));
  }
  series_.Append(row_.data());
}

void TimingAccumulator::AddLateness(double late_s) {
  lateness_sum_ += late_s;
  stats_.lateness_max_s = std::max(stats_.lateness_max_s, late_s);
}

void TimingAccumulator::AddTick(const double (&stamps)[kStamps], double render_s, bool missed) {
  const double busy = stamps[kStamps - 1] - stamps[0];
  busy_sum_ += busy;
  stats_.busy_min_s = any_ ? std::min(stats_.busy_min_s, busy) : busy;
  stats_.busy_max_s = std::max(stats_.busy_max_s, busy);
  any_ = true;
  for (int i = 0; i + 1 < kStamps; ++i) stage_sum_[i] += stamps[i + 1] - stamps[i];
  render_sum_ += render_s;
  if (missed) ++stats_.deadline_misses;
  ++stats_.ticks;
}

TimingStats TimingAccumulator::Finish() const {
  TimingStats t = stats_;
  const double n = std::max<double>(1.0, static_cast<double>(t.ticks));
  t.lateness_mean_s = lateness_sum_ / n;
  t.busy_mean_s = busy_sum_ / n;
  t.sensor_mean_s = stage_sum_[0] / n;
  t.flow_mean_s = stage_sum_[1] / n;
  t.controller_mean_s = stage_sum_[2] / n;
  t.other_mean_s = stage_sum_[3] / n;
  t.plant_mean_s = stage_sum_[4] / n;
  t.render_mean_s = render_sum_ / n;
  return t;
}

}  // namespace beeloop::detail
