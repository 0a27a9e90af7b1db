#include "beeloop/control/hover_controller.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <complex>
#include <sstream>
#include <stdexcept>
#include <utility>

#include "beeloop/control/lqr.hpp"
#include "beeloop/control/pole_placement.hpp"

namespace beeloop::control {

void ActuatorLimits::Validate(const physics::BodyParameters& parameters) const {
  const double thrust_max = thrust_max_weight_multiple * parameters.WeightN();
  std::ostringstream message;
  if (!std::isfinite(thrust_min_N) || thrust_min_N < 0.0) {
    message << "ActuatorLimits.thrust_min_N: expected a finite value >= 0, found " << thrust_min_N;
  } else if (!std::isfinite(thrust_max) || !(thrust_max > thrust_min_N)) {
    message << "ActuatorLimits.thrust_max_weight_multiple: expected thrust_max = multiple * m g > "
            << "thrust_min_N = " << thrust_min_N << " N, found " << thrust_max << " N";
  } else if (!std::isfinite(torque_max_Nm) || torque_max_Nm <= 0.0) {
    message << "ActuatorLimits.torque_max_Nm: expected a finite value > 0, found " << torque_max_Nm;
  } else if (!(parameters.WeightN() >= thrust_min_N && parameters.WeightN() <= thrust_max)) {
    message << "ActuatorLimits: the hover thrust m g = " << parameters.WeightN()
            << " N must lie within [" << thrust_min_N << ", " << thrust_max << "] N";
  } else {
    return;
  }
  throw std::invalid_argument(message.str());
}

Eigen::VectorXcd DefaultHoverPoles() {
  using C = std::complex<double>;
  Eigen::VectorXcd poles(6);
  poles << C(-4.0, 3.0), C(-4.0, -3.0), C(-3.0, 3.0), C(-3.0, -3.0), C(-6.0, 6.0), C(-6.0, -6.0);
  return poles;
}

Eigen::MatrixXd DefaultLqrStateWeight() {
  Eigen::VectorXd max_deviation(6);
  max_deviation << 0.05, 0.2, 0.1, 0.2, 0.1, 1.0;  // m, m/s, m, m/s, rad, rad/s
  return max_deviation.cwiseInverse().cwiseAbs2().asDiagonal();
}

Eigen::MatrixXd DefaultLqrInputWeight(const physics::BodyParameters& parameters) {
  Eigen::Vector2d max_input(0.25 * parameters.WeightN(), 0.1e-6);  // N, N m
  return max_input.cwiseInverse().cwiseAbs2().asDiagonal();
}

HoverController::HoverController(const physics::BodyParameters& parameters,
                                 const ActuatorLimits& limits)
    : HoverController(WithPoles(parameters, DefaultHoverPoles(), limits)) {}

HoverController::HoverController(const physics::BodyParameters& parameters,
                                 const ActuatorLimits& limits, Eigen::MatrixXd K,
                                 Eigen::VectorXcd requested, Eigen::VectorXcd achieved)
    : model_(LinearizeHoverAnalytic(parameters)),
      limits_(limits),
      K_(std::move(K)),
      requested_(std::move(requested)),
      achieved_(std::move(achieved)),
      u_hover_(parameters.WeightN(), 0.0),
      thrust_max_N_(limits.thrust_max_weight_multiple * parameters.WeightN()) {}

HoverController HoverController::WithPoles(const physics::BodyParameters& parameters,
                                           const Eigen::VectorXcd& poles,
                                           const ActuatorLimits& limits) {
  parameters.Validate();
  limits.Validate(parameters);
  const LinearModel model = LinearizeHoverAnalytic(parameters);
  const PolePlacement placement = PlacePoles(model.A, model.B, poles);
  return HoverController(parameters, limits, placement.K, placement.requested, placement.achieved);
}

HoverController HoverController::WithLqr(const physics::BodyParameters& parameters,
                                         const Eigen::MatrixXd& Q, const Eigen::MatrixXd& R,
                                         const ActuatorLimits& limits) {
  parameters.Validate();
  limits.Validate(parameters);
  const LinearModel model = LinearizeHoverAnalytic(parameters);
  const LqrSolution lqr = SolveLqr(model.A, model.B, Q, R);
  return HoverController(parameters, limits, lqr.K, Eigen::VectorXcd(), lqr.closed_loop_poles);
}

HoverCommand HoverController::Compute(const HoverState& estimate,
                                      const HoverState& setpoint) const {
  const HoverInput u = u_hover_ - K_ * (estimate - setpoint);
  HoverCommand command;
  command.thrust_unsaturated_N = u(0);
  command.torque_unsaturated_Nm = u(1);
  // std::clamp passes NaN through, which is what we want (see the header).
  command.thrust_N = std::clamp(u(0), limits_.thrust_min_N, thrust_max_N_);
  command.torque_Nm = std::clamp(u(1), -limits_.torque_max_Nm, limits_.torque_max_Nm);
  command.thrust_saturated = command.thrust_N != u(0) && !std::isnan(u(0));
  command.torque_saturated = command.torque_Nm != u(1) && !std::isnan(u(1));
  return command;
}

}  // namespace beeloop::control
