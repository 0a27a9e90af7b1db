#include "beeloop/physics/rigid_body_model.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "beeloop/physics/body_model.hpp"

namespace beeloop::physics {
namespace {

using ::testing::HasSubstr;
using ::testing::ThrowsMessage;

RigidState Simulate(const RigidBodyModel& model, RigidState state, const RigidInput& input,
                    double t_s, double dt_s, Integrator integrator) {
  const auto steps = static_cast<int>(std::llround(t_s / dt_s));
  for (int i = 0; i < steps; ++i) state = model.Step(state, input, dt_s, integrator);
  return state;
}

/// An attitude that turns body axis `axis` (0 = x_b, 1 = y_b, 2 = z_b) to point along -Z.
Eigen::Quaterniond PointingDown(int axis) {
  const double half_pi = std::acos(0.0);
  switch (axis) {
    case 0:
      return Eigen::Quaterniond(Eigen::AngleAxisd(half_pi, Eigen::Vector3d::UnitY()));
    case 1:
      return Eigen::Quaterniond(Eigen::AngleAxisd(-half_pi, Eigen::Vector3d::UnitX()));
    default:
      return Eigen::Quaterniond(Eigen::AngleAxisd(2 * half_pi, Eigen::Vector3d::UnitX()));
  }
}

RigidBodyParameters Vacuum() {
  RigidBodyParameters p;
  p.gravity_mps2 = 0.0;
  p.drag_model = RigidDragModel::kNone;
  return p;
}

TEST(RigidBodyModelTest, PlanarOrientationMatchesThePlanarAxes) {
  for (double psi : {0.0, 0.3, -1.2, 2.9}) {
    const Eigen::Quaterniond q = RigidState::PlanarOrientation(psi);
    const Eigen::Vector3d x_b = q * Eigen::Vector3d::UnitX();
    const Eigen::Vector3d y_b = q * Eigen::Vector3d::UnitY();
    const Eigen::Vector3d z_b = q * Eigen::Vector3d::UnitZ();
    // body_model.hpp's axes in world (X, Z), with z_b along +Y throughout.
    EXPECT_NEAR(x_b.x(), ThrustAxisWorld(psi).x(), 1e-15);
    EXPECT_NEAR(x_b.z(), ThrustAxisWorld(psi).y(), 1e-15);
    EXPECT_NEAR(x_b.y(), 0.0, 1e-15);
    EXPECT_NEAR(y_b.x(), LateralAxisWorld(psi).x(), 1e-15);
    EXPECT_NEAR(y_b.z(), LateralAxisWorld(psi).y(), 1e-15);
    EXPECT_NEAR((z_b - Eigen::Vector3d::UnitY()).norm(), 0.0, 1e-15);
  }
}

TEST(RigidBodyModelTest, TorqueFreeRotationConservesMomentumAndEnergy) {
  RigidBodyParameters p = Vacuum();
  p.inertia_kgm2 = Eigen::Vector3d(0.5e-9, 1.4e-9, 1.5e-9);
  const RigidBodyModel model(p);
  RigidState start;
  start.orientation =
      Eigen::Quaterniond(Eigen::AngleAxisd(0.4, Eigen::Vector3d(1, 2, 3).normalized()));
  start.angular_velocity_body_radps = Eigen::Vector3d(3.0, -2.0, 1.5);
  const Eigen::Vector3d momentum0 = model.AngularMomentumWorld(start);
  const double energy0 = model.KineticEnergyJ(start);
  RigidState state = start;
  double worst_momentum = 0, worst_energy = 0, worst_norm = 0;
  for (int i = 0; i < 100000; ++i) {  // 10 s at 0.1 ms
    state = model.Step(state, RigidInput{}, 1e-4, Integrator::kRk4);
    if (i % 100 == 0) {
      worst_momentum =
          std::max(worst_momentum,
                   (model.AngularMomentumWorld(state) - momentum0).norm() / momentum0.norm());
      worst_energy = std::max(worst_energy, std::abs(model.KineticEnergyJ(state) / energy0 - 1));
      worst_norm = std::max(worst_norm, std::abs(state.orientation.norm() - 1));
    }
  }
  EXPECT_LT(worst_momentum, 1e-9);
  EXPECT_LT(worst_energy, 1e-9);
  EXPECT_LT(worst_norm, 1e-12);
  // The body rates did change (the test would pass trivially for a spin about a principal axis).
  EXPECT_GT((state.angular_velocity_body_radps - start.angular_velocity_body_radps).norm(), 0.1);
}

TEST(RigidBodyModelTest, SpinAboutTheIntermediateAxisFlips) {
  // The tennis-racket theorem: a spin about the axis of middle inertia is unstable; a small
  // perturbation grows until the body turns over and the spin reverses sign, periodically.
  RigidBodyParameters p = Vacuum();
  p.inertia_kgm2 = Eigen::Vector3d(1e-9, 2e-9, 3e-9);
  const RigidBodyModel model(p);
  RigidState state;
  state.angular_velocity_body_radps = Eigen::Vector3d(1e-4, 10.0, 1e-4);
  double min_rate_y = 10.0;
  for (int i = 0; i < 40000; ++i) {  // 4 s
    state = model.Step(state, RigidInput{}, 1e-4, Integrator::kRk4);
    min_rate_y = std::min(min_rate_y, state.angular_velocity_body_radps.y());
  }
  EXPECT_LT(min_rate_y, -9.9);
  // Spins about the largest and the smallest axes stay put under the same perturbation.
  for (int axis : {0, 2}) {
    RigidState stable;
    stable.angular_velocity_body_radps = Eigen::Vector3d::Constant(1e-4);
    stable.angular_velocity_body_radps(axis) = 10.0;
    double min_rate = 10.0;
    for (int i = 0; i < 40000; ++i) {
      stable = model.Step(stable, RigidInput{}, 1e-4, Integrator::kRk4);
      min_rate = std::min(min_rate, stable.angular_velocity_body_radps(axis));
    }
    EXPECT_GT(min_rate, 9.99) << "axis " << axis;
  }
}

TEST(RigidBodyModelTest, PaperDragTerminalVelocityAlongEachBodyAxis) {
  RigidBodyParameters p;
  p.drag_model = RigidDragModel::kPaper;
  const RigidBodyModel model(p);
  const double v_t = std::sqrt(p.WeightN() / p.DragFactorNs2pm2());
  for (int axis = 0; axis < 3; ++axis) {
    // Turn the body so that body axis `axis` points down: the fall is along it alone, the
    // paper's drag has no moment, and m v' = m g - k v^2 gives v(t) = v_t tanh(g t / v_t).
    RigidState state;
    state.orientation = PointingDown(axis);
    state.position_world_m.z() = 100.0;
    const RigidState half = Simulate(model, state, RigidInput{}, 0.5, 1e-4, Integrator::kRk4);
    EXPECT_NEAR(half.velocity_world_mps.z(), -v_t * std::tanh(p.gravity_mps2 * 0.5 / v_t), 1e-8)
        << "axis " << axis;
    EXPECT_NEAR(half.angular_velocity_body_radps.norm(), 0.0, 1e-15);
    const RigidState late = Simulate(model, state, RigidInput{}, 8.0, 1e-3, Integrator::kRk4);
    EXPECT_NEAR(late.velocity_world_mps.z(), -v_t, 1e-6 * v_t) << "axis " << axis;
  }
}

TEST(RigidBodyModelTest, StrokeAveragedDragTerminalVelocities) {
  RigidBodyParameters p;
  // Inertia large enough that the wing drag's moment leaves the attitude fixed: the
  // translation alone is then m v' = m g - b_w v, v(t) = (m g / b_w)(1 - exp(-b_w t / m)).
  p.inertia_kgm2 = Eigen::Vector3d::Constant(1e3);
  const RigidBodyModel model(p);
  const double v_t = p.WeightN() / p.wing_drag_Nspm;
  const double tau = p.mass_kg / p.wing_drag_Nspm;
  for (int axis : {1, 2}) {
    RigidState state;
    state.orientation = PointingDown(axis);
    state.position_world_m.z() = 100.0;
    const RigidState at_tau =
        Simulate(model, state, RigidInput{}, tau, tau / 2000, Integrator::kRk4);
    EXPECT_NEAR(at_tau.velocity_world_mps.z(), -v_t * (1 - std::exp(-1.0)), 1e-7 * v_t)
        << "axis " << axis;
    const RigidState late =
        Simulate(model, state, RigidInput{}, 20 * tau, tau / 200, Integrator::kRk4);
    EXPECT_NEAR(late.velocity_world_mps.z(), -v_t, 1e-7 * v_t) << "axis " << axis;
  }
  // Along the lift axis b_w does not act: a fall along x_b is free, v = -g t.
  RigidState along_lift;
  along_lift.orientation = PointingDown(0);
  const RigidState fallen = Simulate(model, along_lift, RigidInput{}, 0.3, 1e-3, Integrator::kRk4);
  EXPECT_NEAR(fallen.velocity_world_mps.z(), -p.gravity_mps2 * 0.3, 1e-12);
  // Spin about the lift axis under a constant torque: the wings' centre of pressure is on
  // that axis, so omega x r_w = 0 and J_x omega' = tau - c_w omega, omega -> tau / c_w.
  RigidBodyParameters spin_p;
  spin_p.gravity_mps2 = 0.0;
  const RigidBodyModel spin_model(spin_p);
  RigidInput torque;
  torque.torque_body_Nm.x() = 1e-8;
  const double c_w = spin_p.RotationalDragNms();
  const double spin_tau = spin_p.inertia_kgm2.x() / c_w;
  const RigidState spun =
      Simulate(spin_model, RigidState{}, torque, 20 * spin_tau, spin_tau / 500, Integrator::kRk4);
  EXPECT_NEAR(spun.angular_velocity_body_radps.x(), 1e-8 / c_w, 1e-7 * 1e-8 / c_w);
  EXPECT_NEAR(c_w, std::pow(1.25e-3 + 10e-3, 2) * 2e-4, 1e-20);
}

TEST(RigidBodyModelTest, SidewaysMotionThroughAirPitchesTheBody) {
  // The moment r_w x f of the wing drag: drifting along +y_b puts a drag along -y_b above the
  // centre of mass, which turns the body about +z_b by r_w b_w v (the cause of the
  // instability an insect-scale hover law must handle).
  const RigidBodyParameters p;
  const RigidBodyModel model(p);
  RigidState state;
  state.velocity_world_mps = Eigen::Vector3d(0, 0.2, 0);  // +y_b at the identity attitude
  const BodyWrench wrench = model.AeroWrenchBody(state, Eigen::Vector3d::Zero());
  EXPECT_NEAR(wrench.force_N.y(), -p.wing_drag_Nspm * 0.2, 1e-18);
  EXPECT_NEAR(wrench.torque_Nm.z(), -p.wing_offset_m * p.wing_drag_Nspm * 0.2, 1e-20);
  EXPECT_NEAR(wrench.torque_Nm.x(), 0.0, 1e-20);
  EXPECT_NEAR(wrench.torque_Nm.y(), 0.0, 1e-20);
}

/// A gust in the X-Z plane that varies within every step, for the planar and order tests.
Eigen::Vector3d Gust(double t) {
  return Eigen::Vector3d(1.5 * (1 - std::cos(2.0 * t)), 0.0, 0.4 * std::sin(3.0 * t));
}

TEST(RigidBodyModelTest, ConfinedToThePlaneItFollowsThePlanarModel) {
  BodyParameters planar_p;  // the paper's planar body (500 mg, I_zz = 1.31 g mm^2)
  RigidBodyParameters p;
  p.mass_kg = planar_p.mass_kg;
  p.inertia_kgm2 = Eigen::Vector3d(0.4e-9, 1.2e-9, planar_p.inertia_zz_kgm2);
  p.drag_model = RigidDragModel::kPaper;
  const BodyModel planar(planar_p);
  const RigidBodyModel rigid(p);
  for (Integrator integrator : {Integrator::kRk4, Integrator::kSemiImplicitEuler}) {
    PlanarState a{0.1, 0.5, 0.05, 0.2, -0.1, 0.3};
    RigidState b;
    b.position_world_m = Eigen::Vector3d(a.x_world_m, 0.0, a.z_world_m);
    b.orientation = RigidState::PlanarOrientation(a.psi_rad);
    b.velocity_world_mps = Eigen::Vector3d(a.xdot_world_mps, 0.0, a.zdot_world_mps);
    b.angular_velocity_body_radps = Eigen::Vector3d(0, 0, a.psidot_radps);
    const double dt = 1e-3;
    double worst = 0;
    for (int i = 0; i < 3000; ++i) {
      const double t = i * dt;
      // A command that varies: thrust about the weight, a z_b torque that turns back and forth.
      Input u;
      u.thrust_N = planar_p.WeightN() * (1.0 + 0.1 * std::sin(5 * t));
      u.torque_Nm = 2e-8 * std::cos(4 * t);
      RigidInput v;
      v.thrust_N = u.thrust_N;
      v.torque_body_Nm = Eigen::Vector3d(0, 0, u.torque_Nm);
      a = planar.StepInWind(a, u, t, dt, integrator, [](double time, const PlanarState&) {
        const Eigen::Vector3d g = Gust(time);
        return WorldVector(g.x(), g.z());
      });
      b = rigid.StepInWind(b, v, t, dt, integrator,
                           [](double time, const RigidState&) { return Gust(time); });
      const Eigen::Vector3d x_b = b.orientation * Eigen::Vector3d::UnitX();
      const double psi = std::atan2(x_b.x(), x_b.z());
      worst = std::max({worst, std::abs(b.position_world_m.x() - a.x_world_m),
                        std::abs(b.position_world_m.z() - a.z_world_m),
                        std::abs(b.velocity_world_mps.x() - a.xdot_world_mps),
                        std::abs(b.velocity_world_mps.z() - a.zdot_world_mps),
                        std::abs(psi - a.psi_rad),
                        std::abs(b.angular_velocity_body_radps.z() - a.psidot_radps),
                        std::abs(b.position_world_m.y()), std::abs(b.velocity_world_mps.y()),
                        std::abs(b.angular_velocity_body_radps.x()),
                        std::abs(b.angular_velocity_body_radps.y())});
    }
    EXPECT_LT(worst, 1e-9) << ToString(integrator);
    // The flight went somewhere: the comparison is not of two bodies at rest.
    EXPECT_GT(std::abs(a.psi_rad - 0.05), 0.01);
  }
}

TEST(RigidBodyModelTest, Rk4IsFourthOrderUnderAGust) {
  const RigidBodyParameters p;  // stroke-averaged: the drag moment couples every state
  const RigidBodyModel model(p);
  RigidState start;
  start.orientation = RigidState::PlanarOrientation(0.1);
  start.angular_velocity_body_radps = Eigen::Vector3d(0.5, -1.0, 2.0);
  RigidInput input;
  input.thrust_N = p.WeightN();
  input.torque_body_Nm = Eigen::Vector3d(1e-8, -2e-8, 1e-8);
  const auto gust3d = [](double t, const RigidState&) {
    return Eigen::Vector3d(1.5 * (1 - std::cos(8.0 * t)), 0.8 * std::sin(6.0 * t), 0.3 * t);
  };
  const auto run = [&](int steps) {
    RigidState s = start;
    const double dt = 0.5 / steps;
    for (int i = 0; i < steps; ++i)
      s = model.StepInWind(s, input, i * dt, dt, Integrator::kRk4, gust3d);
    return s.ToVector();
  };
  const RigidStateVector reference = run(8192);
  const double e1 = (run(64) - reference).norm();
  const double e2 = (run(128) - reference).norm();
  const double e3 = (run(256) - reference).norm();
  EXPECT_GT(e1, 1e-10);  // far above the reference's own error and rounding
  EXPECT_NEAR(std::log2(e1 / e2), 4.0, 0.3);
  EXPECT_NEAR(std::log2(e2 / e3), 4.0, 0.3);
}

TEST(RigidBodyModelTest, SemiImplicitEulerIsFirstOrder) {
  const RigidBodyParameters p;
  const RigidBodyModel model(p);
  RigidState start;
  start.angular_velocity_body_radps = Eigen::Vector3d(0.5, -1.0, 2.0);
  RigidInput input;
  input.thrust_N = 1.2 * p.WeightN();
  input.wind_world_mps = Eigen::Vector3d(1.0, 0.5, 0.0);
  const auto run = [&](int steps, Integrator integrator) {
    return Simulate(model, start, input, 0.5, 0.5 / steps, integrator).ToVector();
  };
  const RigidStateVector reference = run(4096, Integrator::kRk4);
  const double e1 = (run(256, Integrator::kSemiImplicitEuler) - reference).norm();
  const double e2 = (run(512, Integrator::kSemiImplicitEuler) - reference).norm();
  EXPECT_NEAR(std::log2(e1 / e2), 1.0, 0.2);
}

TEST(RigidBodyModelTest, ParametersAreCheckedByName) {
  RigidBodyParameters p;
  p.inertia_kgm2.y() = 0;
  EXPECT_THAT([&] { RigidBodyModel model(p); },
              ThrowsMessage<std::invalid_argument>(HasSubstr("inertia_kgm2.y")));
  p = RigidBodyParameters{};
  p.wing_offset_m = std::nan("");
  EXPECT_THAT([&] { RigidBodyModel model(p); },
              ThrowsMessage<std::invalid_argument>(HasSubstr("wing_offset_m")));
  p = RigidBodyParameters{};
  p.gravity_mps2 = -1;
  EXPECT_THAT([&] { RigidBodyModel model(p); },
              ThrowsMessage<std::invalid_argument>(HasSubstr("gravity_mps2")));
  const RigidBodyModel model(RigidBodyParameters{});
  EXPECT_THAT([&] { (void)model.Step(RigidState{}, RigidInput{}, 0.0); },
              ThrowsMessage<std::invalid_argument>(HasSubstr("dt_s > 0")));
}

}  // namespace
}  // namespace beeloop::physics
