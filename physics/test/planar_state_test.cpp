#include "beeloop/physics/planar_state.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <numbers>

namespace beeloop::physics {
namespace {

constexpr double kTol = 1e-14;

TEST(PlanarStateTest, AxesFollowFramesDoc) {
  // psi = 0: x_b = +Z, y_b = +X.
  EXPECT_NEAR(ThrustAxisWorld(0.0).x(), 0.0, kTol);
  EXPECT_NEAR(ThrustAxisWorld(0.0).y(), 1.0, kTol);
  EXPECT_NEAR(LateralAxisWorld(0.0).x(), 1.0, kTol);
  EXPECT_NEAR(LateralAxisWorld(0.0).y(), 0.0, kTol);
  // psi = +90 deg tilts the thrust to +X.
  const double quarter = std::numbers::pi / 2.0;
  EXPECT_NEAR(ThrustAxisWorld(quarter).x(), 1.0, kTol);
  EXPECT_NEAR(LateralAxisWorld(quarter).y(), -1.0, kTol);
  // Orthonormal for any angle.
  for (double psi : {-2.0, -0.3, 0.7, 3.0}) {
    EXPECT_NEAR(ThrustAxisWorld(psi).dot(LateralAxisWorld(psi)), 0.0, kTol);
    EXPECT_NEAR(ThrustAxisWorld(psi).norm(), 1.0, kTol);
  }
}

TEST(PlanarStateTest, GravityInBodyAxesMatchesFramesDoc) {
  const double psi = 0.4;
  const BodyVector gravity_body = WorldToBody(WorldVector(0.0, -1.0), psi);
  EXPECT_NEAR(gravity_body.x(), -std::cos(psi), kTol);  // F_gxb = -m g cos psi
  EXPECT_NEAR(gravity_body.y(), std::sin(psi), kTol);   // F_gyb = +m g sin psi
}

TEST(PlanarStateTest, WorldBodyRoundTrip) {
  const WorldVector v(0.3, -1.7);
  for (double psi : {-1.0, 0.0, 0.25, 2.5}) {
    const WorldVector back = BodyToWorld(WorldToBody(v, psi), psi);
    EXPECT_NEAR(back.x(), v.x(), kTol);
    EXPECT_NEAR(back.y(), v.y(), kTol);
  }
}

TEST(PlanarStateTest, BodyVelocityAndVectorRoundTrip) {
  const PlanarState s{1.0, 2.0, std::numbers::pi / 6.0, 2.0, 0.0, 0.5};
  EXPECT_NEAR(s.XdotBodyMps(), 2.0 * std::sin(std::numbers::pi / 6.0), kTol);
  EXPECT_NEAR(s.YdotBodyMps(), 2.0 * std::cos(std::numbers::pi / 6.0), kTol);
  const PlanarState r = PlanarState::FromVector(s.ToVector());
  EXPECT_EQ(r.ToVector(), s.ToVector());
  EXPECT_TRUE(s.IsFinite());
  PlanarState bad = s;
  bad.psidot_radps = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(bad.IsFinite());
}

}  // namespace
}  // namespace beeloop::physics
