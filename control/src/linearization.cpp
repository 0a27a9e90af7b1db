#include "beeloop/control/linearization.hpp"

#include <cmath>
#include <stdexcept>

#include "beeloop/physics/body_model.hpp"

namespace beeloop::control {

physics::PlanarState HoverToWorld(const HoverState& hover) {
  physics::PlanarState world;
  world.x_world_m = hover(kY);
  world.z_world_m = hover(kX);
  world.psi_rad = hover(kPsi);
  world.xdot_world_mps = hover(kYDot);
  world.zdot_world_mps = hover(kXDot);
  world.psidot_radps = hover(kPsiDot);
  return world;
}

HoverState WorldToHover(const physics::PlanarState& world) {
  HoverState hover;
  hover << world.z_world_m, world.zdot_world_mps, world.x_world_m, world.xdot_world_mps,
      world.psi_rad, world.psidot_radps;
  return hover;
}

LinearModel LinearizeHoverAnalytic(const physics::BodyParameters& parameters) {
  parameters.Validate();
  LinearModel model{Eigen::MatrixXd::Zero(6, 6), Eigen::MatrixXd::Zero(6, 2)};
  model.A(kX, kXDot) = 1.0;
  model.A(kY, kYDot) = 1.0;
  model.A(kYDot, kPsi) = parameters.gravity_mps2;  // m yddot = m g sin psi ~ m g psi
  model.A(kPsi, kPsiDot) = 1.0;
  model.B(kXDot, 0) = 1.0 / parameters.mass_kg;            // m xddot = F - m g cos psi ~ dF
  model.B(kPsiDot, 1) = 1.0 / parameters.inertia_zz_kgm2;  // eq. (3)
  return model;
}

LinearModel LinearizeHoverNumeric(const physics::BodyParameters& parameters, double relative_step) {
  if (!std::isfinite(relative_step) || relative_step <= 0.0) {
    throw std::invalid_argument("LinearizeHoverNumeric: expected relative_step > 0");
  }
  const physics::BodyModel body(parameters);
  const HoverInput u_hover(parameters.WeightN(), 0.0);
  const auto f = [&](const HoverState& x, const HoverInput& u) {
    const physics::StateVector d =
        body.Derivative(HoverToWorld(x), physics::Input{u(0), u(1), physics::WorldVector::Zero()});
    // World derivative [Xdot, Zdot, psidot, Xddot, Zddot, psiddot] in hover order.
    HoverState out;
    out << d(1), d(4), d(0), d(3), d(2), d(5);
    return out;
  };
  LinearModel model{Eigen::MatrixXd::Zero(6, 6), Eigen::MatrixXd::Zero(6, 2)};
  for (Eigen::Index j = 0; j < 6; ++j) {
    HoverState dx = HoverState::Zero();
    dx(j) = relative_step;  // unit scales: 1 m, 1 m/s, 1 rad, 1 rad/s
    model.A.col(j) = (f(dx, u_hover) - f(-dx, u_hover)) / (2.0 * relative_step);
  }
  const double input_scale[2] = {parameters.WeightN(), parameters.inertia_zz_kgm2};
  for (Eigen::Index j = 0; j < 2; ++j) {
    HoverInput du = HoverInput::Zero();
    du(j) = relative_step * input_scale[j];
    model.B.col(j) =
        (f(HoverState::Zero(), u_hover + du) - f(HoverState::Zero(), u_hover - du)) / (2.0 * du(j));
  }
  return model;
}

}  // namespace beeloop::control
