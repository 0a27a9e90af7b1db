#pragma once
/// What a run records at each tick, and the columns of its timeseries.csv,
/// declared once.
///
/// `kTimeSeriesColumns` is the one list of the time series' columns: the
/// recorder writes the header and every row from it, and `beeloop columns`
/// generates from it the column table of docs/recording.md and the Python
/// module of names the plot scripts use (core/python/beeloop_columns.py);
/// tests check that both generated files are current. A new column is one
/// line here (plus the regenerated files); nothing else has to agree.

#include <array>
#include <cmath>
#include <string>
#include <string_view>
#include <vector>

#include "beeloop/core/types.hpp"

namespace beeloop {

/// Everything the loop knows at the end of one tick's control step.
struct TickRecord {
  double time_s = 0;
  BodyState state;         ///< true state at the tick, before the plant steps
  BodyState initial;       ///< state at the first tick (origin of the position estimate)
  StateEstimate estimate;  ///< the controller's estimate after its step
  FlowEstimate flow;       ///< the flow used this tick (held when no fresh frame came)
  Command command;         ///< computed at this tick
  Command applied;         ///< in force over the tick's first plant step (differs with latency)
  Wind wind;               ///< at the tick
  FrameLoss frame_loss = FrameLoss::kNone;  ///< why the tick's frame was not fresh
  bool frame_blind = false;                 ///< the tick's frame had no usable texture

  /// The estimated body velocities rotated to world axes by the estimated psi.
  [[nodiscard]] double EstimatedXdotWorld() const {
    return estimate.xdot_body_mps * std::sin(estimate.psi_rad) +
           estimate.ydot_body_mps * std::cos(estimate.psi_rad);
  }
  [[nodiscard]] double EstimatedZdotWorld() const {
    return estimate.xdot_body_mps * std::cos(estimate.psi_rad) -
           estimate.ydot_body_mps * std::sin(estimate.psi_rad);
  }
};

/// One column of timeseries.csv.
struct TimeSeriesColumn {
  std::string_view name;     ///< header text; a valid identifier in C++ and Python
  std::string_view meaning;  ///< one line for docs/recording.md
  double (*value)(const TickRecord&);
  /// Written only for a 6-DOF plant (PlantMotion::kSixDof): a planar run keeps
  /// the columns, names and values of 0.x.
  bool six_dof_only = false;
  /// Written only for a run with a hardware plugin (ClassInfo::requires_real_time).
  bool hardware_only = false;
};

/// The attitude as roll, pitch, yaw about x_b, y_b, z_b from the hover
/// attitude (docs/frames.md): yaw is the paper's psi.
[[nodiscard]] inline Vec3 RollPitchYawFromHover(const Quaternion& orientation) {
  return (kHoverOrientation.Conjugate() * orientation).RollPitchYaw();
}

// clang-format off
inline constexpr std::array kTimeSeriesColumns = {
    TimeSeriesColumn{"t_s", "virtual time of the tick",
                     [](const TickRecord& r) { return r.time_s; }},
    TimeSeriesColumn{"X_m", "true position X (world, docs/frames.md)",
                     [](const TickRecord& r) { return r.state.position_world_m.x; }},
    TimeSeriesColumn{"Z_m", "true position Z (up)",
                     [](const TickRecord& r) { return r.state.position_world_m.z; }},
    TimeSeriesColumn{"psi_rad", "true attitude psi (the planar projection, PlanarPsi)",
                     [](const TickRecord& r) { return r.state.Planar().psi_rad; }},
    TimeSeriesColumn{"Xdot_mps", "true world velocity X'",
                     [](const TickRecord& r) { return r.state.velocity_world_mps.x; }},
    TimeSeriesColumn{"Zdot_mps", "true world velocity Z'",
                     [](const TickRecord& r) { return r.state.velocity_world_mps.z; }},
    TimeSeriesColumn{"psidot_radps", "true yaw rate psi' (the body rate about z_b)",
                     [](const TickRecord& r) { return r.state.angular_velocity_body_radps.z; }},
    TimeSeriesColumn{"xdot_b_mps", "true velocity along the body axis x_b",
                     [](const TickRecord& r) { return r.state.Planar().xdot_body_mps(); }},
    TimeSeriesColumn{"ydot_b_mps", "true velocity along the body axis y_b",
                     [](const TickRecord& r) { return r.state.Planar().ydot_body_mps(); }},
    TimeSeriesColumn{"est_x_b_m", "the controller's estimate of the paper's state x (body axes)",
                     [](const TickRecord& r) { return r.estimate.x_body_m; }},
    TimeSeriesColumn{"est_xdot_b_mps", "estimate of x'",
                     [](const TickRecord& r) { return r.estimate.xdot_body_mps; }},
    TimeSeriesColumn{"est_y_b_m", "estimate of y",
                     [](const TickRecord& r) { return r.estimate.y_body_m; }},
    TimeSeriesColumn{"est_ydot_b_mps", "estimate of y'",
                     [](const TickRecord& r) { return r.estimate.ydot_body_mps; }},
    TimeSeriesColumn{"est_psi_rad", "estimate of psi",
                     [](const TickRecord& r) { return r.estimate.psi_rad; }},
    TimeSeriesColumn{"est_psidot_radps", "estimate of psi'",
                     [](const TickRecord& r) { return r.estimate.psidot_radps; }},
    // Small-angle world position estimate: body axes ~ world axes about hover.
    TimeSeriesColumn{"est_X_m", "start point X plus the integrated body displacement y",
                     [](const TickRecord& r) { return r.initial.position_world_m.x + r.estimate.y_body_m; }},
    TimeSeriesColumn{"est_Z_m", "start point Z plus the integrated body displacement x",
                     [](const TickRecord& r) { return r.initial.position_world_m.z + r.estimate.x_body_m; }},
    TimeSeriesColumn{"est_Xdot_mps", "estimated body velocities rotated to world by the estimated psi: X'",
                     [](const TickRecord& r) { return r.EstimatedXdotWorld(); }},
    TimeSeriesColumn{"est_Zdot_mps", "the same: Z'",
                     [](const TickRecord& r) { return r.EstimatedZdotWorld(); }},
    TimeSeriesColumn{"flow_x_px_per_s", "the flow plugin's output along image u (right)",
                     [](const TickRecord& r) { return r.flow.flow_x_px_per_s; }},
    TimeSeriesColumn{"flow_y_px_per_s", "the flow plugin's output along image v (down)",
                     [](const TickRecord& r) { return r.flow.flow_y_px_per_s; }},
    TimeSeriesColumn{"flow_confidence", "the flow plugin's confidence in [0, 1]",
                     [](const TickRecord& r) { return r.flow.confidence; }},
    TimeSeriesColumn{"flow_valid_px", "pixels the flow plugin used",
                     [](const TickRecord& r) { return static_cast<double>(r.flow.valid_pixels); }},
    TimeSeriesColumn{"cmd_thrust_N", "thrust F computed at this tick",
                     [](const TickRecord& r) { return r.command.thrust_N; }},
    TimeSeriesColumn{"cmd_torque_Nm", "torque tau about z_b computed at this tick",
                     [](const TickRecord& r) { return r.command.torque_body_Nm.z; }},
    TimeSeriesColumn{"applied_thrust_N", "thrust in force over this tick's first plant step (differs with latency)",
                     [](const TickRecord& r) { return r.applied.thrust_N; }},
    TimeSeriesColumn{"applied_torque_Nm", "torque about z_b in force over this tick's first plant step",
                     [](const TickRecord& r) { return r.applied.torque_body_Nm.z; }},
    TimeSeriesColumn{"wind_X_mps", "wind X at the tick",
                     [](const TickRecord& r) { return r.wind.velocity_world_mps.x; }},
    TimeSeriesColumn{"wind_Z_mps", "wind Z at the tick",
                     [](const TickRecord& r) { return r.wind.velocity_world_mps.z; }},
    // The 6-DOF body's own: what the planar projection above leaves out.
    TimeSeriesColumn{"Y_m", "true position Y (6-DOF)",
                     [](const TickRecord& r) { return r.state.position_world_m.y; }, true},
    TimeSeriesColumn{"Ydot_mps", "true world velocity Y' (6-DOF)",
                     [](const TickRecord& r) { return r.state.velocity_world_mps.y; }, true},
    TimeSeriesColumn{"q_w", "orientation quaternion, body to world: w (6-DOF)",
                     [](const TickRecord& r) { return r.state.orientation.w; }, true},
    TimeSeriesColumn{"q_x", "the same: x", [](const TickRecord& r) { return r.state.orientation.x; }, true},
    TimeSeriesColumn{"q_y", "the same: y", [](const TickRecord& r) { return r.state.orientation.y; }, true},
    TimeSeriesColumn{"q_z", "the same: z", [](const TickRecord& r) { return r.state.orientation.z; }, true},
    TimeSeriesColumn{"roll_rad", "roll about x_b from hover (intrinsic z-y'-x'', docs/frames.md; 6-DOF)",
                     [](const TickRecord& r) { return RollPitchYawFromHover(r.state.orientation).x; }, true},
    TimeSeriesColumn{"pitch_rad", "pitch about y_b from hover (6-DOF)",
                     [](const TickRecord& r) { return RollPitchYawFromHover(r.state.orientation).y; }, true},
    TimeSeriesColumn{"yaw_rad", "yaw about z_b from hover, the paper's psi for a planar attitude (6-DOF)",
                     [](const TickRecord& r) { return RollPitchYawFromHover(r.state.orientation).z; }, true},
    TimeSeriesColumn{"omega_x_b_radps", "true body rate about x_b, the lift axis (6-DOF; about z_b: psidot_radps)",
                     [](const TickRecord& r) { return r.state.angular_velocity_body_radps.x; }, true},
    TimeSeriesColumn{"omega_y_b_radps", "true body rate about y_b (6-DOF)",
                     [](const TickRecord& r) { return r.state.angular_velocity_body_radps.y; }, true},
    TimeSeriesColumn{"cmd_torque_x_Nm", "torque about x_b computed at this tick (6-DOF; about z_b: cmd_torque_Nm)",
                     [](const TickRecord& r) { return r.command.torque_body_Nm.x; }, true},
    TimeSeriesColumn{"cmd_torque_y_Nm", "torque about y_b computed at this tick (6-DOF)",
                     [](const TickRecord& r) { return r.command.torque_body_Nm.y; }, true},
    TimeSeriesColumn{"applied_torque_x_Nm", "torque about x_b in force over this tick's first plant step (6-DOF)",
                     [](const TickRecord& r) { return r.applied.torque_body_Nm.x; }, true},
    TimeSeriesColumn{"applied_torque_y_Nm", "torque about y_b in force over this tick's first plant step (6-DOF)",
                     [](const TickRecord& r) { return r.applied.torque_body_Nm.y; }, true},
    TimeSeriesColumn{"wind_Y_mps", "wind Y at the tick (6-DOF)",
                     [](const TickRecord& r) { return r.wind.velocity_world_mps.y; }, true},
    TimeSeriesColumn{"sensor_loss_reason", "why the tick had no fresh frame: 0 fresh, 1 timeout, 2 corrupt, 3 geometry, 4 binning, 5 version, 6 read error, 7 other (hardware)",
                     [](const TickRecord& r) { return double(static_cast<int>(r.frame_loss)); }, false, true},
    TimeSeriesColumn{"sensor_blind", "1 when the tick's frame had no usable texture: the flow was handed on with zero confidence (hardware)",
                     [](const TickRecord& r) { return r.frame_blind ? 1.0 : 0.0; }, false, true},
};
// clang-format on

/// Whether a run of a plant of `motion`, with a hardware plugin or not, writes `column`.
[[nodiscard]] inline bool Writes(const TimeSeriesColumn& column, PlantMotion motion,
                                 bool hardware = false) {
  return (!column.six_dof_only || motion == PlantMotion::kSixDof) &&
         (!column.hardware_only || hardware);
}

/// The column names in order (the header of timeseries.csv before any
/// plugin's own columns) for a plant of `motion`, with a hardware plugin or not.
[[nodiscard]] std::vector<std::string> TimeSeriesColumnNames(
    PlantMotion motion = PlantMotion::kPlanar, bool hardware = false);

/// The column table as Markdown (the section of docs/recording.md between its
/// generated-section markers).
[[nodiscard]] std::string TimeSeriesColumnsMarkdown();

/// A Python module naming every column (core/python/beeloop_columns.py).
[[nodiscard]] std::string TimeSeriesColumnsPython();

}  // namespace beeloop
