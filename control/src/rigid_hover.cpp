#include "beeloop/control/rigid_hover.hpp"

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <cmath>
#include <sstream>
#include <stdexcept>

#include "beeloop/control/lqr.hpp"

namespace beeloop::control {
namespace {

Eigen::Quaterniond HoverAttitude(double hover_yaw_rad) {
  return physics::RigidState::PlanarOrientation(0.0) *
         Eigen::Quaterniond(Eigen::AngleAxisd(hover_yaw_rad, Eigen::Vector3d::UnitX()));
}

/// exp of a rotation vector as a unit quaternion.
Eigen::Quaterniond FromRotationVector(const Eigen::Vector3d& theta) {
  const double angle = theta.norm();
  if (angle == 0.0) return Eigen::Quaterniond::Identity();
  return Eigen::Quaterniond(Eigen::AngleAxisd(angle, theta / angle));
}

/// log of a unit quaternion as a rotation vector, the short way round.
Eigen::Vector3d ToRotationVector(Eigen::Quaterniond q) {
  if (q.w() < 0) q.coeffs() = -q.coeffs();
  const double s = q.vec().norm();
  if (s == 0.0) return Eigen::Vector3d::Zero();
  return 2.0 * std::atan2(s, q.w()) * q.vec() / s;
}

/// d theta / dt for q = q_hover exp(theta) turning at body rates omega: J_r(theta)^-1 omega, with
/// J_r^-1 = I + [theta]x / 2 + (1 / |theta|^2 - (1 + cos|theta|) / (2 |theta| sin|theta|))
/// [theta]x^2 (the inverse right Jacobian of SO(3)).
Eigen::Vector3d RotationVectorRate(const Eigen::Vector3d& theta, const Eigen::Vector3d& omega) {
  const double angle = theta.norm();
  const Eigen::Vector3d first = omega + 0.5 * theta.cross(omega);
  // Series of the coefficient below 1e-4 rad: 1/12 + angle^2 / 720.
  const double c = angle < 1e-4 ? 1.0 / 12.0 + angle * angle / 720.0
                                : 1.0 / (angle * angle) -
                                      (1.0 + std::cos(angle)) / (2.0 * angle * std::sin(angle));
  return first + c * theta.cross(theta.cross(omega));
}

}  // namespace

RigidHoverState RigidHoverError(const physics::RigidState& state,
                                const Eigen::Vector3d& setpoint_world_m, double hover_yaw_rad) {
  RigidHoverState e;
  e.segment<3>(kRigidPosition) = state.position_world_m - setpoint_world_m;
  e.segment<3>(kRigidAttitude) =
      ToRotationVector(HoverAttitude(hover_yaw_rad).conjugate() * state.orientation.normalized());
  e.segment<3>(kRigidVelocity) = state.velocity_world_mps;
  e.segment<3>(kRigidRate) = state.angular_velocity_body_radps;
  return e;
}

physics::RigidState RigidStateFromHoverError(const RigidHoverState& error,
                                             const Eigen::Vector3d& setpoint_world_m,
                                             double hover_yaw_rad) {
  physics::RigidState s;
  s.position_world_m = setpoint_world_m + error.segment<3>(kRigidPosition);
  s.orientation =
      HoverAttitude(hover_yaw_rad) * FromRotationVector(error.segment<3>(kRigidAttitude));
  s.velocity_world_mps = error.segment<3>(kRigidVelocity);
  s.angular_velocity_body_radps = error.segment<3>(kRigidRate);
  return s;
}

LinearModel LinearizeRigidHover(const physics::RigidBodyParameters& parameters,
                                double relative_step) {
  const physics::RigidBodyModel model(parameters);
  const Eigen::Vector3d origin = Eigen::Vector3d::Zero();
  // d/dt of the error state: the position, velocity and rate blocks are the model's own; the
  // attitude error's is the rotation vector's rate for the body rates.
  const auto error_rate = [&](const RigidHoverState& x, const RigidHoverInput& u) {
    const physics::RigidState s = RigidStateFromHoverError(x, origin);
    physics::RigidInput input;
    input.thrust_N = parameters.WeightN() + u(0);
    input.torque_body_Nm = u.tail<3>();
    const physics::RigidStateVector d = model.Derivative(s, input);
    RigidHoverState rate;
    rate.segment<3>(kRigidPosition) = d.segment<3>(0);
    rate.segment<3>(kRigidVelocity) = d.segment<3>(7);
    rate.segment<3>(kRigidRate) = d.segment<3>(10);
    rate.segment<3>(kRigidAttitude) =
        RotationVectorRate(x.segment<3>(kRigidAttitude), x.segment<3>(kRigidRate));
    return rate;
  };
  // Per-variable scales: 1 m, 1 rad, 1 m/s, 1 rad/s; m g and 1e-6 N m for the inputs.
  LinearModel linear{Eigen::MatrixXd(12, 12), Eigen::MatrixXd(12, 4)};
  const RigidHoverInput u0 = RigidHoverInput::Zero();
  for (int j = 0; j < 12; ++j) {
    RigidHoverState dx = RigidHoverState::Zero();
    dx(j) = relative_step;
    linear.A.col(j) = (error_rate(dx, u0) - error_rate(-dx, u0)) / (2 * relative_step);
  }
  const RigidHoverState x0 = RigidHoverState::Zero();
  for (int j = 0; j < 4; ++j) {
    const double step = relative_step * (j == 0 ? parameters.WeightN() : 1e-6);
    RigidHoverInput du = RigidHoverInput::Zero();
    du(j) = step;
    linear.B.col(j) = (error_rate(x0, du) - error_rate(x0, -du)) / (2 * step);
  }
  return linear;
}

void RigidHoverWeights::Validate() const {
  const auto check = [](const char* field, double value) {
    if (!std::isfinite(value) || value <= 0.0) {
      std::ostringstream message;
      message << "RigidHoverWeights: " << field << " must be finite and > 0, found " << value;
      throw std::invalid_argument(message.str());
    }
  };
  check("position_m", position_m);
  check("attitude_rad", attitude_rad);
  check("velocity_mps", velocity_mps);
  check("rate_radps", rate_radps);
  check("thrust_fraction_of_weight", thrust_fraction_of_weight);
  check("torque_Nm", torque_Nm);
}

Eigen::MatrixXd RigidHoverWeights::Q() const {
  Eigen::VectorXd scale(12);
  scale << Eigen::Vector3d::Constant(position_m), Eigen::Vector3d::Constant(attitude_rad),
      Eigen::Vector3d::Constant(velocity_mps), Eigen::Vector3d::Constant(rate_radps);
  return scale.cwiseInverse().cwiseAbs2().asDiagonal();
}

Eigen::MatrixXd RigidHoverWeights::R(const physics::RigidBodyParameters& parameters) const {
  Eigen::Vector4d scale(thrust_fraction_of_weight * parameters.WeightN(), torque_Nm, torque_Nm,
                        torque_Nm);
  return scale.cwiseInverse().cwiseAbs2().asDiagonal();
}

RigidHoverDesign DesignRigidHover(const physics::RigidBodyParameters& parameters,
                                  const RigidHoverWeights& weights) {
  parameters.Validate();
  weights.Validate();
  RigidHoverDesign design;
  design.model = LinearizeRigidHover(parameters);
  design.Q = weights.Q();
  design.R = weights.R(parameters);
  const LqrSolution solution = SolveLqr(design.model.A, design.model.B, design.Q, design.R);
  design.K = solution.K;
  design.closed_loop_poles = solution.closed_loop_poles;
  return design;
}

physics::RigidInput RigidHoverCommand(const RigidHoverDesign& design,
                                      const physics::RigidBodyParameters& parameters,
                                      const physics::RigidState& state,
                                      const Eigen::Vector3d& setpoint_world_m,
                                      double hover_yaw_rad) {
  const RigidHoverInput u = -design.K * RigidHoverError(state, setpoint_world_m, hover_yaw_rad);
  physics::RigidInput input;
  input.thrust_N = parameters.WeightN() + u(0);
  input.torque_body_Nm = u.tail<3>();
  return input;
}

}  // namespace beeloop::control
