#include "beeloop/physics/body_model.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace beeloop::physics {
namespace {

using ::testing::HasSubstr;
using ::testing::ThrowsMessage;

constexpr Integrator kAllIntegrators[] = {Integrator::kEuler, Integrator::kSemiImplicitEuler,
                                          Integrator::kRk4};

PlanarState Simulate(const BodyModel& model, PlanarState state, const Input& input, double t_s,
                     double dt_s, Integrator integrator) {
  const auto steps = static_cast<int>(std::llround(t_s / dt_s));
  for (int i = 0; i < steps; ++i) state = model.Step(state, input, dt_s, integrator);
  return state;
}

TEST(BodyModelTest, FreeFallWithoutDragIsParabolic) {
  BodyParameters p;
  p.area_m2 = 1e-15;  // drag 1e-11 times smaller than the default: negligible
  const BodyModel model(p);
  const PlanarState start{0.0, 5.0, 0.0, 0.5, 1.0, 0.0};
  // RK4 integrates a quadratic exactly; z(t) = z0 + v0 t - g t^2 / 2.
  const double t = 0.8;
  const PlanarState end = Simulate(model, start, Input{}, t, 1e-3, Integrator::kRk4);
  EXPECT_NEAR(end.z_world_m, 5.0 + 1.0 * t - 0.5 * 9.81 * t * t, 1e-9);
  EXPECT_NEAR(end.zdot_world_mps, 1.0 - 9.81 * t, 1e-9);
  EXPECT_NEAR(end.x_world_m, 0.5 * t, 1e-9);
}

// One step from rest, no thrust, no drag (at zero velocity): each scheme's
// own answer, which tells the three apart. Explicit Euler moves with the old
// velocity (z1 = z0), semi-implicit Euler with the new one (z1 = z0 - g dt^2),
// RK4 exactly (z1 = z0 - g dt^2 / 2); every one gives v1 = -g dt.
TEST(BodyModelTest, OneStepFromRestIsEachSchemesOwnAnswer) {
  BodyParameters p;
  p.area_m2 = 1e-15;
  const BodyModel model(p);
  const PlanarState start{0.0, 5.0, 0.0, 0.0, 0.0, 0.0};
  const double dt = 1e-2, g = 9.81;
  const PlanarState euler = model.Step(start, Input{}, dt, Integrator::kEuler);
  const PlanarState symplectic = model.Step(start, Input{}, dt, Integrator::kSemiImplicitEuler);
  const PlanarState rk4 = model.Step(start, Input{}, dt, Integrator::kRk4);
  EXPECT_NEAR(euler.z_world_m, 5.0, 1e-12);
  EXPECT_NEAR(symplectic.z_world_m, 5.0 - g * dt * dt, 1e-12);
  EXPECT_NEAR(rk4.z_world_m, 5.0 - 0.5 * g * dt * dt, 1e-12);
  for (const PlanarState& s : {euler, symplectic, rk4})
    EXPECT_NEAR(s.zdot_world_mps, -g * dt, 1e-12);
}

TEST(BodyModelTest, FallingBodyApproachesTerminalVelocity) {
  const BodyParameters p;
  const BodyModel model(p);
  const double v_t = std::sqrt(2.0 * p.mass_kg * p.gravity_mps2 /
                               (p.air_density_kgpm3 * p.drag_coefficient * p.area_m2));
  // m v' = -m g + k v^2 with v(0) = 0 has v(t) = -v_t tanh(g t / v_t).
  const PlanarState at_half =
      Simulate(model, PlanarState{0.0, 100.0}, Input{}, 0.5, 1e-4, Integrator::kRk4);
  EXPECT_NEAR(at_half.zdot_world_mps, -v_t * std::tanh(9.81 * 0.5 / v_t), 1e-8);
  const PlanarState late =
      Simulate(model, PlanarState{0.0, 100.0}, Input{}, 10.0, 1e-3, Integrator::kSemiImplicitEuler);
  EXPECT_NEAR(late.zdot_world_mps, -v_t, 1e-3 * v_t);
}

TEST(BodyModelTest, LevelBodyInConstantWindTendsToWindSpeed) {
  const BodyParameters p;
  const BodyModel model(p);
  const double w = 2.0;
  const Input input{p.WeightN(), 0.0, WorldVector(w, 0.0)};
  // Lateral eq. (2) at psi = 0: m v' = k (w^2 - v^2), v(0) = 0: v = w tanh(k w t / m).
  const double k = p.DragFactorNs2pm2();
  const PlanarState at_1s =
      Simulate(model, PlanarState{0.0, 1.0}, input, 1.0, 1e-4, Integrator::kRk4);
  EXPECT_NEAR(at_1s.xdot_world_mps, w * std::tanh(k * w * 1.0 / p.mass_kg), 1e-8);
  EXPECT_NEAR(at_1s.z_world_m, 1.0, 1e-12);  // vertical forces balance exactly
  const PlanarState late =
      Simulate(model, PlanarState{0.0, 1.0}, input, 30.0, 1e-3, Integrator::kEuler);
  EXPECT_NEAR(late.xdot_world_mps, w, 1e-3);
}

TEST(BodyModelTest, HoverAtWeightStaysPut) {
  const BodyParameters p;
  const BodyModel model(p);
  const PlanarState hover{0.3, 1.5, 0.0, 0.0, 0.0, 0.0};
  for (Integrator integrator : kAllIntegrators) {
    const PlanarState end = Simulate(model, hover, Input{p.WeightN()}, 2.0, 1e-3, integrator);
    EXPECT_EQ(end.ToVector(), hover.ToVector()) << ToString(integrator);
  }
}

TEST(BodyModelTest, YawAccelerationIsTorqueOverInertia) {
  const BodyParameters p;
  const BodyModel model(p);
  const double torque = 3e-8;
  const StateVector d = model.Derivative(PlanarState{0.0, 1.0, 0.2}, Input{0.0, torque});
  EXPECT_DOUBLE_EQ(d(5), torque / p.inertia_zz_kgm2);
  const double t = 0.1;
  const PlanarState end =
      Simulate(model, PlanarState{0.0, 1.0}, Input{p.WeightN(), torque}, t, 1e-4, Integrator::kRk4);
  EXPECT_NEAR(end.psidot_radps, torque / p.inertia_zz_kgm2 * t, 1e-9);
  EXPECT_NEAR(end.psi_rad, 0.5 * torque / p.inertia_zz_kgm2 * t * t, 1e-9);
}

TEST(BodyModelTest, TiltedThrustAcceleratesTowardsPositiveX) {
  const BodyParameters p;
  const BodyModel model(p);
  const double psi = 0.3;
  const StateVector d =
      model.Derivative(PlanarState{0.0, 1.0, psi}, Input{p.WeightN() / std::cos(psi)});
  EXPECT_NEAR(d(4), 0.0, 1e-12);                             // vertical component balances gravity
  EXPECT_NEAR(d(3), p.gravity_mps2 * std::tan(psi), 1e-12);  // horizontal: g tan psi
}

TEST(BodyModelTest, WindIsProjectedOnBodyAxes) {
  BodyParameters p;
  const BodyModel paper(p);
  p.drag_model = DragModel::kRelativeVelocity;
  const BodyModel relative(p);
  const double k = p.DragFactorNs2pm2();
  const double psi = 0.5;
  const Input input{0.0, 0.0, WorldVector(3.0, 0.0)};
  // At rest both models give k sgn(w)|w|^2 per body axis with w_b = (3 sin psi, 3 cos psi).
  const PlanarState rest{0.0, 1.0, psi};
  const BodyVector gravity = p.WeightN() * BodyVector(-std::cos(psi), std::sin(psi));
  const BodyVector f = paper.NetForceBodyN(rest, input) - gravity;
  EXPECT_NEAR(f.x(), k * 9.0 * std::sin(psi) * std::sin(psi), 1e-15);
  EXPECT_NEAR(f.y(), k * 9.0 * std::cos(psi) * std::cos(psi), 1e-15);
  EXPECT_NEAR((relative.NetForceBodyN(rest, input) - gravity - f).norm(), 0.0, 1e-15);
  // Moving at psi = 0 with Xdot = 1 in a 3 m/s wind: paper k (9 - 1), relative k (3 - 1)^2.
  const PlanarState moving{0.0, 1.0, 0.0, 1.0, 0.0, 0.0};
  EXPECT_NEAR(paper.NetForceBodyN(moving, input).y(), 8.0 * k, 1e-15);
  EXPECT_NEAR(relative.NetForceBodyN(moving, input).y(), 4.0 * k, 1e-15);
}

// Global error at t = T of a smooth trajectory (no velocity component crosses zero, so the
// |v| v drag terms are smooth) against RK4 with a tiny step; the slope of log error vs log dt is
// the order of the method.
double ObservedOrder(Integrator integrator) {
  const BodyParameters p;
  const BodyModel model(p);
  const PlanarState start{0.0, 1.0, 0.2, 1.5, 0.8, 0.5};
  const Input input{1.2 * p.WeightN(), 2e-10, WorldVector(3.0, 0.5)};
  const double t = 0.2;
  const PlanarState reference = Simulate(model, start, input, t, 1e-5, Integrator::kRk4);
  const double coarse_dt = integrator == Integrator::kRk4 ? 0.02 : 0.004;
  const double e1 =
      (Simulate(model, start, input, t, coarse_dt, integrator).ToVector() - reference.ToVector())
          .norm();
  const double e2 = (Simulate(model, start, input, t, coarse_dt / 2.0, integrator).ToVector() -
                     reference.ToVector())
                        .norm();
  return std::log2(e1 / e2);
}

TEST(BodyModelTest, ConvergenceOrders) {
  EXPECT_NEAR(ObservedOrder(Integrator::kEuler), 1.0, 0.15);
  EXPECT_NEAR(ObservedOrder(Integrator::kSemiImplicitEuler), 1.0, 0.15);
  EXPECT_NEAR(ObservedOrder(Integrator::kRk4), 4.0, 0.3);
}

// The same in a gust that varies within each step: the paper's 1 - cos
// discrete gust (peak 3 m/s over 0.2 s, starting at 0.05 s), evaluated where
// each stage needs it. Holding it over a step instead (sampled at the step's
// start) makes even RK4 first order; with the wind at the stage times it
// stays fourth order.
double ObservedOrderInGust(bool wind_at_stages) {
  const BodyParameters p;
  const BodyModel model(p);
  const PlanarState start{0.0, 1.0, 0.2, 1.5, 0.8, 0.5};
  const Input input{1.2 * p.WeightN(), 2e-10, WorldVector::Zero()};
  const double kPi = 3.14159265358979323846;
  const auto gust = [&](double t, const PlanarState&) {
    const double u = std::clamp((t - 0.05) / 0.2, 0.0, 1.0);
    return WorldVector(1.5 * (1 - std::cos(2 * kPi * u)), 0.0);
  };
  const double t_end = 0.3;
  auto simulate = [&](double dt, bool at_stages) {
    PlanarState s = start;
    const auto steps = static_cast<int>(std::llround(t_end / dt));
    for (int i = 0; i < steps; ++i) {
      const double t = i * dt;
      if (at_stages) {
        s = model.StepInWind(s, input, t, dt, Integrator::kRk4, gust);
      } else {
        Input held = input;
        held.wind_world_mps = gust(t, s);
        s = model.Step(s, held, dt, Integrator::kRk4);
      }
    }
    return s.ToVector();
  };
  const auto reference = simulate(1e-5, true);
  const double e1 = (simulate(0.01, wind_at_stages) - reference).norm();
  const double e2 = (simulate(0.005, wind_at_stages) - reference).norm();
  return std::log2(e1 / e2);
}

TEST(BodyModelTest, Rk4StaysFourthOrderWithTheWindAtItsStages) {
  EXPECT_NEAR(ObservedOrderInGust(true), 4.0, 0.3);
  EXPECT_NEAR(ObservedOrderInGust(false), 1.0, 0.2);
}

TEST(BodyModelTest, EulerStepInWindSamplesTheWindOnceAtTheStart) {
  const BodyModel model{BodyParameters{}};
  const PlanarState start{0.0, 1.0, 0.0, 0.3, 0.0, 0.0};
  int calls = 0;
  const PlanarState a = model.StepInWind(start, Input{}, 2.0, 1e-3, Integrator::kEuler,
                                         [&](double t, const PlanarState&) {
                                           ++calls;
                                           EXPECT_EQ(t, 2.0);
                                           return WorldVector(1.0, 0.0);
                                         });
  EXPECT_EQ(calls, 1);
  const PlanarState b =
      model.Step(start, Input{0, 0, WorldVector(1.0, 0.0)}, 1e-3, Integrator::kEuler);
  EXPECT_EQ(a.ToVector(), b.ToVector());
}

TEST(BodyModelTest, BadStepThrowsNonFiniteStatePropagates) {
  const BodyModel model{BodyParameters{}};
  EXPECT_THAT([&] { (void)model.Step(PlanarState{}, Input{}, 0.0); },
              ThrowsMessage<std::invalid_argument>(HasSubstr("dt_s > 0, found 0")));
  EXPECT_THAT(
      [&] { (void)model.Step(PlanarState{}, Input{}, std::numeric_limits<double>::quiet_NaN()); },
      ThrowsMessage<std::invalid_argument>(HasSubstr("dt_s")));
  PlanarState nan_state;
  nan_state.psi_rad = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(model.Step(nan_state, Input{}, 1e-3).IsFinite());
  BodyParameters bad;
  bad.mass_kg = -1.0;
  EXPECT_THAT([&] { BodyModel m(bad); },
              ThrowsMessage<std::invalid_argument>(HasSubstr("mass_kg")));
}

TEST(BodyModelTest, IntegratorNamesRoundTrip) {
  for (Integrator integrator : kAllIntegrators) {
    EXPECT_EQ(IntegratorFromString(ToString(integrator)), integrator);
  }
  EXPECT_THAT([] { (void)IntegratorFromString("rk45"); },
              ThrowsMessage<std::invalid_argument>(HasSubstr("found 'rk45'")));
}

}  // namespace
}  // namespace beeloop::physics
