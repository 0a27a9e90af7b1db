#include "beeloop/physics/planar_state.hpp"

#include <cmath>

namespace beeloop::physics {

WorldVector ThrustAxisWorld(double psi_rad) { return {std::sin(psi_rad), std::cos(psi_rad)}; }

WorldVector LateralAxisWorld(double psi_rad) { return {std::cos(psi_rad), -std::sin(psi_rad)}; }

BodyVector WorldToBody(const WorldVector& v_world, double psi_rad) {
  return {v_world.dot(ThrustAxisWorld(psi_rad)), v_world.dot(LateralAxisWorld(psi_rad))};
}

WorldVector BodyToWorld(const BodyVector& v_body, double psi_rad) {
  return v_body.x() * ThrustAxisWorld(psi_rad) + v_body.y() * LateralAxisWorld(psi_rad);
}

BodyVector PlanarState::VelocityBody() const { return WorldToBody(VelocityWorld(), psi_rad); }

StateVector PlanarState::ToVector() const {
  StateVector v;
  v << x_world_m, z_world_m, psi_rad, xdot_world_mps, zdot_world_mps, psidot_radps;
  return v;
}

PlanarState PlanarState::FromVector(const StateVector& v) {
  return PlanarState{v(0), v(1), v(2), v(3), v(4), v(5)};
}

bool PlanarState::IsFinite() const { return ToVector().allFinite(); }

}  // namespace beeloop::physics
