#pragma once

#include <string_view>

#include "beeloop/physics/body_parameters.hpp"
#include "beeloop/physics/planar_state.hpp"

namespace beeloop::physics {

/// Inputs held constant over one integration step (zero-order hold).
struct Input {
  double thrust_N = 0.0;   ///< lift force F along +x_b [N] (eq. (1))
  double torque_Nm = 0.0;  ///< yaw torque tau about z_b [N m] (eq. (3))
  /// Wind velocity in the world frame (X, Z) [m/s]; projected onto the body axes in eqs. (1)-(2).
  WorldVector wind_world_mps = WorldVector::Zero();
};

/// Integration scheme of BodyModel::Step.
enum class Integrator {
  kEuler,              ///< explicit Euler, first order (what the paper uses)
  kSemiImplicitEuler,  ///< symplectic Euler: velocities first, positions with the new velocity
  kRk4,                ///< classical fourth-order Runge-Kutta
};

/// "euler", "semi_implicit_euler", "rk4".
[[nodiscard]] std::string_view ToString(Integrator integrator);
/// Inverse of ToString; throws std::invalid_argument listing the accepted names.
[[nodiscard]] Integrator IntegratorFromString(std::string_view name);

/// Nonlinear planar body model of paper eqs. (1)-(3). The body-axis forces of eqs. (1)-(2) are
/// rotated to the world frame and Newton's law is integrated there (docs/physics.md says why).
class BodyModel final {
 public:
  /// Throws std::invalid_argument if the parameters fail BodyParameters::Validate().
  explicit BodyModel(const BodyParameters& parameters);

  [[nodiscard]] const BodyParameters& parameters() const { return parameters_; }

  /// Net force in body axes [N]: (thrust + gravity + wind - damping along x_b,
  /// gravity + wind - damping along y_b), the left-hand sides of eqs. (1)-(2).
  [[nodiscard]] BodyVector NetForceBodyN(const PlanarState& state, const Input& input) const;

  /// Time derivative of state.ToVector(): [Xdot, Zdot, psidot, Xddot, Zddot, psiddot].
  [[nodiscard]] StateVector Derivative(const PlanarState& state, const Input& input) const;

  /// Advances the state by dt_s with the input held constant. Throws std::invalid_argument if
  /// dt_s is not finite and positive. A non-finite state or input is propagated, not thrown:
  /// CheckFlight() reports it as FlightStatus::kDiverged.
  [[nodiscard]] PlanarState Step(const PlanarState& state, const Input& input, double dt_s,
                                 Integrator integrator = Integrator::kRk4) const;

  /// As Step, with the wind taken from `wind_at(time, stage state)` (a
  /// callable returning WorldVector) where each stage of the scheme needs it;
  /// `input.wind_world_mps` is not used. The Euler schemes sample it once, at
  /// (time_s, state); RK4 at its four stages (time_s, time_s + dt/2 twice,
  /// time_s + dt), so that it stays fourth order in a wind that varies over
  /// the step (docs/physics.md).
  template <typename WindAt>
  [[nodiscard]] PlanarState StepInWind(const PlanarState& state, Input input, double time_s,
                                       double dt_s, Integrator integrator, WindAt&& wind_at) const {
    if (integrator != Integrator::kRk4) {
      input.wind_world_mps = wind_at(time_s, state);
      return Step(state, input, dt_s, integrator);
    }
    CheckStep(dt_s);
    const auto f = [&](double t, const StateVector& v) {
      const PlanarState stage = PlanarState::FromVector(v);
      input.wind_world_mps = wind_at(t, stage);
      return Derivative(stage, input);
    };
    const StateVector s = state.ToVector();
    const StateVector k1 = f(time_s, s);
    const StateVector k2 = f(time_s + 0.5 * dt_s, s + 0.5 * dt_s * k1);
    const StateVector k3 = f(time_s + 0.5 * dt_s, s + 0.5 * dt_s * k2);
    const StateVector k4 = f(time_s + dt_s, s + dt_s * k3);
    return PlanarState::FromVector(s + dt_s / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4));
  }

 private:
  /// Throws std::invalid_argument unless dt_s is finite and positive.
  static void CheckStep(double dt_s);

  BodyParameters parameters_;
};

}  // namespace beeloop::physics
