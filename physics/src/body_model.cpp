#include "beeloop/physics/body_model.hpp"

#include <cmath>
#include <sstream>
#include <stdexcept>
#include <string>

namespace beeloop::physics {
namespace {

/// sgn(v)|v|^2: the signed square of eqs. (1)-(2).
double SignedSquare(double v) { return v * std::abs(v); }

}  // namespace

std::string_view ToString(Integrator integrator) {
  switch (integrator) {
    case Integrator::kEuler:
      return "euler";
    case Integrator::kSemiImplicitEuler:
      return "semi_implicit_euler";
    case Integrator::kRk4:
      return "rk4";
  }
  return "unknown";
}

Integrator IntegratorFromString(std::string_view name) {
  for (Integrator candidate :
       {Integrator::kEuler, Integrator::kSemiImplicitEuler, Integrator::kRk4}) {
    if (ToString(candidate) == name) return candidate;
  }
  throw std::invalid_argument(
      "integrator: expected one of euler, semi_implicit_euler, rk4, found '" + std::string(name) +
      "'");
}

BodyModel::BodyModel(const BodyParameters& parameters) : parameters_(parameters) {
  parameters_.Validate();
}

BodyVector BodyModel::NetForceBodyN(const PlanarState& state, const Input& input) const {
  const double psi = state.psi_rad;
  const double weight = parameters_.WeightN();
  const double k = parameters_.DragFactorNs2pm2();
  const BodyVector wind_body = WorldToBody(input.wind_world_mps, psi);
  const BodyVector velocity_body = state.VelocityBody();
  BodyVector aero;
  if (parameters_.drag_model == DragModel::kPaperSuperposition) {
    // Eqs. (1)-(2): wind force and damping force superposed per body axis.
    aero.x() = k * (SignedSquare(wind_body.x()) - SignedSquare(velocity_body.x()));
    aero.y() = k * (SignedSquare(wind_body.y()) - SignedSquare(velocity_body.y()));
  } else {
    aero.x() = k * SignedSquare(wind_body.x() - velocity_body.x());
    aero.y() = k * SignedSquare(wind_body.y() - velocity_body.y());
  }
  // Gravity (0, -m g) in body axes (docs/frames.md): F_gxb = -m g cos psi, F_gyb = m g sin psi.
  // No actuated lateral force: the RoboBee only has lift along x_b.
  return {input.thrust_N - weight * std::cos(psi) + aero.x(), weight * std::sin(psi) + aero.y()};
}

StateVector BodyModel::Derivative(const PlanarState& state, const Input& input) const {
  const WorldVector acceleration_world =
      BodyToWorld(NetForceBodyN(state, input), state.psi_rad) / parameters_.mass_kg;
  StateVector derivative;
  derivative << state.xdot_world_mps, state.zdot_world_mps, state.psidot_radps,
      acceleration_world.x(), acceleration_world.y(),
      input.torque_Nm / parameters_.inertia_zz_kgm2;  // eq. (3)
  return derivative;
}

void BodyModel::CheckStep(double dt_s) {
  if (!std::isfinite(dt_s) || dt_s <= 0.0) {
    std::ostringstream message;
    message << "BodyModel::Step: expected a finite time step dt_s > 0, found " << dt_s;
    throw std::invalid_argument(message.str());
  }
}

PlanarState BodyModel::Step(const PlanarState& state, const Input& input, double dt_s,
                            Integrator integrator) const {
  CheckStep(dt_s);
  const StateVector s = state.ToVector();
  switch (integrator) {
    case Integrator::kEuler:
      return PlanarState::FromVector(s + dt_s * Derivative(state, input));
    case Integrator::kSemiImplicitEuler: {
      // Velocities (indices 3..5) from the current accelerations, then positions (0..2) with
      // the updated velocities: symplectic for the conservative part of the dynamics.
      StateVector next = s;
      next.tail<3>() += dt_s * Derivative(state, input).tail<3>();
      next.head<3>() += dt_s * next.tail<3>();
      return PlanarState::FromVector(next);
    }
    case Integrator::kRk4: {
      const auto f = [&](const StateVector& v) {
        return Derivative(PlanarState::FromVector(v), input);
      };
      const StateVector k1 = f(s);
      const StateVector k2 = f(s + 0.5 * dt_s * k1);
      const StateVector k3 = f(s + 0.5 * dt_s * k2);
      const StateVector k4 = f(s + dt_s * k3);
      return PlanarState::FromVector(s + dt_s / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4));
    }
  }
  throw std::invalid_argument("BodyModel::Step: unknown Integrator value");
}

}  // namespace beeloop::physics
