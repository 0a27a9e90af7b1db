#pragma once
/// LQR hover law for the 6-DOF body (physics::RigidBodyModel), designed on the model
/// linearised about hover, assuming perfect state information (paper Section II-E).
///
/// Error state, 12 numbers, in this order:
///   [X, Y, Z] - setpoint (world, m), theta (body-axis rotation vector from the hover attitude,
///   rad: q = q_hover exp(theta / 2)), [X', Y', Z'] (world, m/s), omega (body rates, rad/s).
/// Input, 4 numbers: [thrust - m g (N), tau_x, tau_y, tau_z (body axes, N m)].

#include <Eigen/Core>

#include "beeloop/control/linearization.hpp"
#include "beeloop/physics/rigid_body_model.hpp"

namespace beeloop::control {

using RigidHoverState = Eigen::Matrix<double, 12, 1>;
using RigidHoverInput = Eigen::Vector4d;

/// Indices of the first element of each block of RigidHoverState.
enum RigidHoverIndex : Eigen::Index {
  kRigidPosition = 0,
  kRigidAttitude = 3,
  kRigidVelocity = 6,
  kRigidRate = 9
};

/// The error state of `state` about hover at `setpoint_world_m`, with the hover attitude
/// yawed by `hover_yaw_rad` about the lift axis (0: physics::RigidState::PlanarOrientation(0)).
[[nodiscard]] RigidHoverState RigidHoverError(const physics::RigidState& state,
                                              const Eigen::Vector3d& setpoint_world_m,
                                              double hover_yaw_rad = 0.0);
/// Inverse of RigidHoverError.
[[nodiscard]] physics::RigidState RigidStateFromHoverError(const RigidHoverState& error,
                                                           const Eigen::Vector3d& setpoint_world_m,
                                                           double hover_yaw_rad = 0.0);

/// Linearisation about hover (thrust m g, no torque, no wind, at rest) by central differences
/// of RigidBodyModel::Derivative, mapped to the error state. A is 12 x 12, B is 12 x 4.
[[nodiscard]] LinearModel LinearizeRigidHover(const physics::RigidBodyParameters& parameters,
                                              double relative_step = 1e-6);

/// Bryson's-rule weights: the inverse squares of the deviations (and inputs) that count as
/// large. Defaults: 0.05 m, 0.2 rad, 0.2 m/s and 2 rad/s; a quarter of the weight in thrust
/// and 1e-7 N m in each torque (a tenth of the paper's +/- 1e-6 N m limit).
struct RigidHoverWeights {
  double position_m = 0.05;
  double attitude_rad = 0.2;
  double velocity_mps = 0.2;
  double rate_radps = 2.0;
  double thrust_fraction_of_weight = 0.25;
  double torque_Nm = 1e-7;

  /// Throws std::invalid_argument naming the field unless every value is finite and > 0.
  void Validate() const;
  [[nodiscard]] Eigen::MatrixXd Q() const;
  /// Needs the weight m g for the thrust's scale.
  [[nodiscard]] Eigen::MatrixXd R(const physics::RigidBodyParameters& parameters) const;
};

/// A designed hover law: u = -K x about the hover input [m g, 0, 0, 0].
struct RigidHoverDesign {
  LinearModel model;
  Eigen::MatrixXd Q, R;
  Eigen::MatrixXd K;                   ///< 4 x 12
  Eigen::VectorXcd closed_loop_poles;  ///< eig(A - B K)
};

/// Linearises and solves the LQR with the project's Riccati solver (SolveLqr). Throws
/// std::invalid_argument for bad parameters or weights, LqrError if the solve fails.
[[nodiscard]] RigidHoverDesign DesignRigidHover(const physics::RigidBodyParameters& parameters,
                                                const RigidHoverWeights& weights = {});

/// The hover law's command for a true state: thrust (N, along x_b) and torque (body axes, N m),
/// before any limits.
[[nodiscard]] physics::RigidInput RigidHoverCommand(const RigidHoverDesign& design,
                                                    const physics::RigidBodyParameters& parameters,
                                                    const physics::RigidState& state,
                                                    const Eigen::Vector3d& setpoint_world_m,
                                                    double hover_yaw_rad = 0.0);

}  // namespace beeloop::control
