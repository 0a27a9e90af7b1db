#include "beeloop/control/rigid_hover.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <cmath>

namespace beeloop::control {
namespace {

using ::testing::HasSubstr;
using ::testing::ThrowsMessage;

/// The linearisation of the stroke-averaged body about hover, derived by hand (docs/control.md):
/// tilting by theta_z (about z_b = +Y) turns the lift towards +X, by theta_y (about y_b = +X)
/// towards -Y; the wing drag -b_w (v + omega x r_w) acts in the stroke plane at r_w above the
/// centre of mass; the rotational drag c_w damps the spin about the lift axis.
LinearModel ClosedForm(const physics::RigidBodyParameters& p) {
  const double m = p.mass_kg, g = p.gravity_mps2, b = p.wing_drag_Nspm, r = p.wing_offset_m;
  const Eigen::Vector3d J = p.inertia_kgm2;
  LinearModel lin{Eigen::MatrixXd::Zero(12, 12), Eigen::MatrixXd::Zero(12, 4)};
  auto& A = lin.A;
  for (int i = 0; i < 3; ++i) {
    A(kRigidPosition + i, kRigidVelocity + i) = 1;
    A(kRigidAttitude + i, kRigidRate + i) = 1;
  }
  // X'' = g theta_z - (b/m)(X' + r omega_z); Y'' = -g theta_y - (b/m)(Y' - r omega_y).
  A(kRigidVelocity + 0, kRigidAttitude + 2) = g;
  A(kRigidVelocity + 0, kRigidVelocity + 0) = -b / m;
  A(kRigidVelocity + 0, kRigidRate + 2) = -b * r / m;
  A(kRigidVelocity + 1, kRigidAttitude + 1) = -g;
  A(kRigidVelocity + 1, kRigidVelocity + 1) = -b / m;
  A(kRigidVelocity + 1, kRigidRate + 1) = b * r / m;
  // J_x omega_x' = tau_x - c_w omega_x; J_y omega_y' = tau_y + r b (Y' - r omega_y);
  // J_z omega_z' = tau_z - r b (X' + r omega_z).
  A(kRigidRate + 0, kRigidRate + 0) = -p.RotationalDragNms() / J.x();
  A(kRigidRate + 1, kRigidVelocity + 1) = r * b / J.y();
  A(kRigidRate + 1, kRigidRate + 1) = -r * r * b / J.y();
  A(kRigidRate + 2, kRigidVelocity + 0) = -r * b / J.z();
  A(kRigidRate + 2, kRigidRate + 2) = -r * r * b / J.z();
  lin.B(kRigidVelocity + 2, 0) = 1 / m;
  for (int i = 0; i < 3; ++i) lin.B(kRigidRate + i, 1 + i) = 1 / J(i);
  return lin;
}

TEST(RigidHoverTest, ErrorStateRoundTrips) {
  RigidHoverState e;
  e << 0.1, -0.2, 0.3, 0.05, -0.1, 0.2, 1, 2, 3, -0.5, 0.4, 0.3;
  const Eigen::Vector3d setpoint(1, 2, 0.5);
  for (double yaw : {0.0, 0.7}) {
    const RigidHoverState back =
        RigidHoverError(RigidStateFromHoverError(e, setpoint, yaw), setpoint, yaw);
    EXPECT_LT((back - e).norm(), 1e-14);
  }
}

TEST(RigidHoverTest, NumericLinearisationMatchesTheClosedForm) {
  const physics::RigidBodyParameters p;
  const LinearModel numeric = LinearizeRigidHover(p);
  const LinearModel closed = ClosedForm(p);
  for (int i = 0; i < 12; ++i) {
    for (int j = 0; j < 12; ++j) {
      EXPECT_NEAR(numeric.A(i, j), closed.A(i, j), 1e-6 * std::max(1.0, std::abs(closed.A(i, j))))
          << "A(" << i << ", " << j << ")";
    }
    for (int j = 0; j < 4; ++j) {
      EXPECT_NEAR(numeric.B(i, j), closed.B(i, j), 1e-6 * std::max(1.0, std::abs(closed.B(i, j))))
          << "B(" << i << ", " << j << ")";
    }
  }
}

/// Flies the nonlinear model under the hover law for `seconds` and returns the final error.
RigidHoverState Fly(const physics::RigidBodyParameters& p, const RigidHoverDesign& design,
                    physics::RigidState state, double seconds, const Eigen::Vector3d& wind,
                    double* worst_norm_error) {
  const physics::RigidBodyModel model(p);
  const Eigen::Vector3d setpoint(0, 0, 0.5);
  const double dt = 1e-4;
  for (int i = 0; i < static_cast<int>(seconds / dt); ++i) {
    physics::RigidInput u = RigidHoverCommand(design, p, state, setpoint);
    u.wind_world_mps = wind;
    state = model.Step(state, u, dt, physics::Integrator::kRk4);
    *worst_norm_error = std::max(*worst_norm_error, std::abs(state.orientation.norm() - 1));
  }
  return RigidHoverError(state, setpoint);
}

TEST(RigidHoverTest, ClosedLoopIsStableAndRecoversFromAnUpset) {
  const physics::RigidBodyParameters p;
  const RigidHoverDesign design = DesignRigidHover(p);
  EXPECT_LT(design.closed_loop_poles.real().maxCoeff(), 0.0);
  // The open loop is not: the wing drag's moment makes hover an unstable oscillation.
  EXPECT_GT(Eigen::EigenSolver<Eigen::MatrixXd>(design.model.A).eigenvalues().real().maxCoeff(),
            0.0);
  RigidHoverState upset = RigidHoverState::Zero();
  upset << 0.02, -0.03, 0.01, 0.15, -0.1, 0.3, 0.1, 0.1, -0.1, 1.0, -1.0, 0.5;
  double worst_norm = 0;
  const RigidHoverState end =
      Fly(p, design, RigidStateFromHoverError(upset, Eigen::Vector3d(0, 0, 0.5)), 6.0,
          Eigen::Vector3d::Zero(), &worst_norm);
  EXPECT_LT(end.norm(), 1e-3 * upset.norm());
  EXPECT_LT(worst_norm, 1e-12);
}

TEST(RigidHoverTest, ASteadyCrossWindGivesTheLinearModelsOffset) {
  const physics::RigidBodyParameters p;
  const RigidHoverDesign design = DesignRigidHover(p);
  const Eigen::Vector3d wind(0.04, -0.03, 0.0);
  double worst_norm = 0;
  const RigidHoverState end =
      Fly(p, design, RigidStateFromHoverError(RigidHoverState::Zero(), {0, 0, 0.5}), 10.0, wind,
          &worst_norm);
  // A proportional law holds a steady wind with a steady offset. The wind enters the aero terms
  // as -v does, so its input matrix is minus the velocity columns of A in the force and moment
  // rows, and the offset of the linear loop is x = -(A - B K)^-1 E w.
  Eigen::MatrixXd E = Eigen::MatrixXd::Zero(12, 3);
  E.bottomRows(6) = -design.model.A.block(6, kRigidVelocity, 6, 3);
  const RigidHoverState predicted =
      -(design.model.A - design.model.B * design.K).partialPivLu().solve(E * wind);
  EXPECT_GT(predicted.segment<3>(kRigidPosition).norm(), 5e-3);  // the wind does push
  EXPECT_LT((end - predicted).norm(), 0.02 * predicted.norm());
  EXPECT_LT(end.segment<3>(kRigidVelocity).norm(), 1e-4);
}

TEST(RigidHoverTest, WeightsAreCheckedByName) {
  RigidHoverWeights w;
  w.torque_Nm = 0;
  EXPECT_THAT([&] { (void)DesignRigidHover(physics::RigidBodyParameters{}, w); },
              ThrowsMessage<std::invalid_argument>(HasSubstr("torque_Nm")));
}

}  // namespace
}  // namespace beeloop::control
