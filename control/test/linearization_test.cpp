#include "beeloop/control/linearization.hpp"

#include <gtest/gtest.h>

namespace beeloop::control {
namespace {

void ExpectAgree(const physics::BodyParameters& p) {
  const LinearModel analytic = LinearizeHoverAnalytic(p);
  const LinearModel numeric = LinearizeHoverNumeric(p);
  ASSERT_EQ(numeric.A.rows(), 6);
  ASSERT_EQ(numeric.B.cols(), 2);
  EXPECT_LT((analytic.A - numeric.A).cwiseAbs().maxCoeff(), 1e-6 * analytic.A.norm());
  // B's columns differ by six orders of magnitude (1/m vs 1/I_zz): compare each against its
  // own scale, so that a spurious entry in the thrust column cannot hide under 1/I_zz.
  for (int c = 0; c < 2; ++c) {
    EXPECT_LT((analytic.B.col(c) - numeric.B.col(c)).cwiseAbs().maxCoeff(),
              1e-6 * analytic.B.col(c).norm())
        << "column " << c;
  }
  // Column by column too: the 1/m entry is 1e-6 of the 1/I_zz one.
  EXPECT_NEAR(numeric.B(kXDot, 0), 1.0 / p.mass_kg, 1e-6 / p.mass_kg);
  EXPECT_NEAR(numeric.B(kPsiDot, 1), 1.0 / p.inertia_zz_kgm2, 1e-6 / p.inertia_zz_kgm2);
  EXPECT_NEAR(numeric.A(kYDot, kPsi), p.gravity_mps2, 1e-6);
}

TEST(LinearizationTest, NumericMatchesAnalyticAtDefaults) {
  ExpectAgree(physics::BodyParameters{});
}

TEST(LinearizationTest, NumericMatchesAnalyticForOtherBodies) {
  physics::BodyParameters p;
  p.mass_kg = 1.3e-3;
  p.inertia_zz_kgm2 = 4e-9;
  p.gravity_mps2 = 3.7;
  p.drag_model = physics::DragModel::kRelativeVelocity;
  ExpectAgree(p);
}

TEST(LinearizationTest, AnalyticStructure) {
  physics::BodyParameters p;
  const LinearModel m = LinearizeHoverAnalytic(p);
  Eigen::MatrixXd A = Eigen::MatrixXd::Zero(6, 6);
  A(0, 1) = 1.0;
  A(2, 3) = 1.0;
  A(3, 4) = 9.81;
  A(4, 5) = 1.0;
  EXPECT_EQ(m.A, A);
  EXPECT_DOUBLE_EQ(m.B(1, 0), 2000.0);  // 1 / 500 mg
  EXPECT_DOUBLE_EQ(m.B(5, 1), 1.0 / 1.31e-9);
  EXPECT_EQ(m.B.cwiseAbs().sum(), m.B(1, 0) + m.B(5, 1));
}

TEST(LinearizationTest, HoverWorldRoundTrip) {
  HoverState h;
  h << 1.0, 2.0, 3.0, 4.0, 5.0, 6.0;
  const physics::PlanarState w = HoverToWorld(h);
  EXPECT_EQ(w.z_world_m, 1.0);       // x = Z
  EXPECT_EQ(w.x_world_m, 3.0);       // y = X
  EXPECT_EQ(w.xdot_world_mps, 4.0);  // ydot = Xdot
  EXPECT_EQ(WorldToHover(w), h);
}

}  // namespace
}  // namespace beeloop::control
