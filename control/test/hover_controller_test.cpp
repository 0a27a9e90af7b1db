#include "beeloop/control/hover_controller.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <complex>
#include <limits>
#include <stdexcept>

#include "beeloop/control/pole_placement.hpp"
#include "beeloop/physics/body_model.hpp"

namespace beeloop::control {
namespace {

using ::testing::HasSubstr;
using ::testing::ThrowsMessage;
using C = std::complex<double>;

TEST(HoverControllerTest, ReportsDesignAndPlacesDefaultPoles) {
  const physics::BodyParameters p;
  const HoverController controller(p);
  EXPECT_EQ(controller.A(), LinearizeHoverAnalytic(p).A);
  EXPECT_EQ(controller.B(), LinearizeHoverAnalytic(p).B);
  ASSERT_EQ(controller.K().rows(), 2);
  ASSERT_EQ(controller.K().cols(), 6);
  const Eigen::VectorXcd eig =
      Eigen::EigenSolver<Eigen::MatrixXd>(controller.A() - controller.B() * controller.K(), false)
          .eigenvalues();
  for (C pole : DefaultHoverPoles()) {
    double nearest = 1e300;
    for (C e : eig) nearest = std::min(nearest, std::abs(e - pole));
    EXPECT_LT(nearest, 1e-6 * std::abs(pole)) << pole;
  }
  EXPECT_EQ(controller.requested_poles().size(), 6);
  EXPECT_LT((controller.achieved_poles() - controller.requested_poles()).cwiseAbs().maxCoeff(),
            1e-6);
  EXPECT_DOUBLE_EQ(controller.hover_input()(0), p.WeightN());
  EXPECT_DOUBLE_EQ(controller.thrust_max_N(), 2.0 * p.WeightN());
}

TEST(HoverControllerTest, AtSetpointCommandsHoverAndSaturates) {
  const physics::BodyParameters p;
  const HoverController controller(p);
  const HoverCommand hover = controller.Compute(HoverState::Zero());
  EXPECT_DOUBLE_EQ(hover.thrust_N, p.WeightN());
  EXPECT_DOUBLE_EQ(hover.torque_Nm, 0.0);
  EXPECT_FALSE(hover.thrust_saturated || hover.torque_saturated);
  // Same error relative to a shifted setpoint gives the same command.
  HoverState setpoint = HoverState::Zero();
  setpoint(kX) = 2.0;
  HoverState estimate = setpoint;
  estimate(kXDot) = 0.01;
  const HoverCommand shifted = controller.Compute(estimate, setpoint);
  HoverState same_error = HoverState::Zero();
  same_error(kXDot) = 0.01;
  EXPECT_DOUBLE_EQ(shifted.thrust_N, controller.Compute(same_error).thrust_N);
  // Far below the setpoint: thrust clamps at 2 m g; far above: at 0. Big tilt clamps tau.
  HoverState low = HoverState::Zero();
  low(kX) = -100.0;
  const HoverCommand up = controller.Compute(low);
  EXPECT_TRUE(up.thrust_saturated);
  EXPECT_DOUBLE_EQ(up.thrust_N, 2.0 * p.WeightN());
  EXPECT_GT(up.thrust_unsaturated_N, 2.0 * p.WeightN());
  low(kX) = 100.0;
  EXPECT_DOUBLE_EQ(controller.Compute(low).thrust_N, 0.0);
  HoverState tilted = HoverState::Zero();
  tilted(kPsi) = 50.0;
  const HoverCommand back = controller.Compute(tilted);
  EXPECT_TRUE(back.torque_saturated);
  EXPECT_DOUBLE_EQ(std::abs(back.torque_Nm), 1e-6);
  // NaN in, NaN out: the run must be reported diverged, not quietly hovered.
  HoverState nan_state = HoverState::Zero();
  nan_state(kY) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_TRUE(std::isnan(controller.Compute(nan_state).torque_Nm));
}

TEST(HoverControllerTest, DesignFollowsTheBodyParameters) {
  physics::BodyParameters heavy;
  heavy.mass_kg = 1e-3;
  heavy.inertia_zz_kgm2 = 3e-9;
  const HoverController nominal{physics::BodyParameters{}};
  const HoverController other(heavy);
  EXPECT_GT((other.K() - nominal.K()).norm(), 1e-3 * nominal.K().norm());
  // Vertical loop: F = m (w_n^2 x + 2 zeta w_n xdot) = m (25 x + 8 xdot) for -4 +- 3i.
  EXPECT_NEAR(other.K()(0, kXDot), 8.0 * heavy.mass_kg, 1e-6 * heavy.mass_kg);
  EXPECT_NEAR(other.K()(0, kX), 25.0 * heavy.mass_kg, 1e-6 * heavy.mass_kg);
}

TEST(HoverControllerTest, LqrVariantIsStable) {
  const physics::BodyParameters p;
  const HoverController lqr =
      HoverController::WithLqr(p, DefaultLqrStateWeight(), DefaultLqrInputWeight(p));
  EXPECT_EQ(lqr.requested_poles().size(), 0);
  EXPECT_LT(lqr.achieved_poles().real().maxCoeff(), 0.0);
}

TEST(HoverControllerTest, RejectsBadLimitsAndPoles) {
  const physics::BodyParameters p;
  ActuatorLimits limits;
  limits.torque_max_Nm = 0.0;
  EXPECT_THAT([&] { HoverController c(p, limits); },
              ThrowsMessage<std::invalid_argument>(HasSubstr("torque_max_Nm")));
  limits = ActuatorLimits{};
  limits.thrust_max_weight_multiple = 0.5;
  EXPECT_THAT([&] { HoverController c(p, limits); },
              ThrowsMessage<std::invalid_argument>(HasSubstr("hover thrust")));
  Eigen::VectorXcd poles = DefaultHoverPoles();
  poles(1) = C(-4.0, 2.0);
  EXPECT_THROW((void)HoverController::WithPoles(p, poles), PolePlacementError);
}

// ---- Closed loop with perfect state -------------------------------------------------------

enum class Gust { kImpulse, kStep };

// 1 - cos discrete gust along X: rises over L from t0, then falls over another L (impulse) or
// holds V (step).
double GustMps(double t, Gust gust, double v = 3.0, double t0 = 1.0, double l = 1.0) {
  constexpr double kPi = 3.14159265358979323846;
  if (t < t0) return 0.0;
  if (t < t0 + l) return 0.5 * v * (1.0 - std::cos(kPi * (t - t0) / l));
  if (gust == Gust::kStep) return v;
  if (t < t0 + 2.0 * l) return 0.5 * v * (1.0 + std::cos(kPi * (t - t0 - l) / l));
  return 0.0;
}

struct LoopResult {
  double max_abs_xdot_mps = 0.0;
  double converged_at_s = 0.0;  // after this time |Xdot| < 0.1 m/s until the end
  double saturated_fraction = 0.0;
  physics::PlanarState final_state;
  bool finite = true;
};

// Physics (RK4) at 10 kHz; controller sampled at loop_hz with perfect state, its command applied
// one loop period later and held (zero-order hold).
LoopResult RunLoop(const HoverController& controller, double loop_hz, Gust gust,
                   double duration_s = 15.0) {
  const physics::BodyParameters p;
  const physics::BodyModel body(p);
  const double dt = 1e-4;
  const auto steps_per_sample = static_cast<int>(std::lround(1.0 / (loop_hz * dt)));
  const auto steps = static_cast<int>(std::lround(duration_s / dt));
  physics::PlanarState state{0.0, 1.0};
  const HoverState setpoint = WorldToHover(state);
  physics::Input applied{p.WeightN(), 0.0};
  physics::Input pending = applied;
  LoopResult result;
  int samples = 0, saturated = 0;
  for (int i = 0; i < steps; ++i) {
    const double t = i * dt;
    if (i % steps_per_sample == 0) {
      applied = pending;  // computed one period ago
      HoverState perfect = WorldToHover(state);
      perfect(kXDot) = state.XdotBodyMps();
      perfect(kYDot) = state.YdotBodyMps();
      const HoverCommand command = controller.Compute(perfect, setpoint);
      pending.thrust_N = command.thrust_N;
      pending.torque_Nm = command.torque_Nm;
      ++samples;
      saturated += (command.thrust_saturated || command.torque_saturated) ? 1 : 0;
    }
    applied.wind_world_mps = physics::WorldVector(GustMps(t, gust), 0.0);
    state = body.Step(state, applied, dt, physics::Integrator::kRk4);
    if (!state.IsFinite()) {
      result.finite = false;
      break;
    }
    result.max_abs_xdot_mps = std::max(result.max_abs_xdot_mps, std::abs(state.xdot_world_mps));
    if (std::abs(state.xdot_world_mps) >= 0.1) result.converged_at_s = t + dt;
  }
  result.saturated_fraction = static_cast<double>(saturated) / samples;
  result.final_state = state;
  return result;
}

class ClosedLoopTest : public ::testing::TestWithParam<std::tuple<double, Gust>> {};

TEST_P(ClosedLoopTest, RejectsGustWithPerfectState) {
  const auto [loop_hz, gust] = GetParam();
  const physics::BodyParameters p;
  const HoverController controller(p);
  const LoopResult r = RunLoop(controller, loop_hz, gust);
  ASSERT_TRUE(r.finite);
  // The gust peaks at 3 m/s; a hovering controller keeps the bee well below the wind speed.
  // docs/control.md records 0.202-0.204 m/s for every rate and gust shape here.
  EXPECT_NEAR(r.max_abs_xdot_mps, 0.203, 0.03);
  EXPECT_LT(r.converged_at_s, 8.0);
  EXPECT_LT(r.saturated_fraction, 0.02);
  EXPECT_LT(std::abs(r.final_state.xdot_world_mps), 1e-3);
  EXPECT_LT(std::abs(r.final_state.zdot_world_mps), 1e-3);
  if (gust == Gust::kStep) {
    // Held against 3 m/s of wind: lateral body force balance m g sin psi + k (3 cos psi)^2 = 0.
    const double psi = r.final_state.psi_rad;
    const double k = p.DragFactorNs2pm2();
    const double w_yb = 3.0 * std::cos(psi);
    EXPECT_LT(psi, -0.05);  // tilted into the wind
    EXPECT_NEAR(p.WeightN() * std::sin(psi) + k * w_yb * w_yb, 0.0, 1e-3 * p.WeightN());
  } else {
    EXPECT_NEAR(r.final_state.psi_rad, 0.0, 1e-3);
    EXPECT_NEAR(r.final_state.x_world_m, 0.0, 1e-2);  // returns to the setpoint
  }
}

INSTANTIATE_TEST_SUITE_P(LoopRatesAndGusts, ClosedLoopTest,
                         ::testing::Combine(::testing::Values(40.0, 100.0),
                                            ::testing::Values(Gust::kImpulse, Gust::kStep)));

// Poles ten times faster are fine in continuous time but not with 37.5 ms of effective delay
// (one period plus half a period of hold) at 40 Hz: the same loop must then fail.
TEST(HoverControllerTest, TooFastPolesFailInDiscreteTime) {
  const physics::BodyParameters p;
  const HoverController fast = HoverController::WithPoles(p, 10.0 * DefaultHoverPoles());
  const LoopResult r = RunLoop(fast, 40.0, Gust::kImpulse, 6.0);
  EXPECT_TRUE(!r.finite || r.converged_at_s > 5.0 || r.saturated_fraction > 0.2);
}

}  // namespace
}  // namespace beeloop::control
