// The interface's geometry (geometry.hpp) and the planar projection of the 3-D
// types (types.hpp), against Eigen's implementation of the same maths and
// against the paper's planar axes (docs/frames.md).
#include "beeloop/core/geometry.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <random>

#include "beeloop/core/eigen.hpp"
#include "beeloop/core/types.hpp"

namespace beeloop {
namespace {

constexpr double kPi = 3.14159265358979323846;

Quaternion RandomRotation(std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  return Quaternion{u(rng), u(rng), u(rng), u(rng)}.Normalized();
}

void ExpectNear(const Vec3& a, const Eigen::Vector3d& b, double tolerance) {
  EXPECT_NEAR(a.x, b.x(), tolerance);
  EXPECT_NEAR(a.y, b.y(), tolerance);
  EXPECT_NEAR(a.z, b.z(), tolerance);
}

TEST(GeometryTest, RotationProductsAndAxesAgreeWithEigen) {
  std::mt19937_64 rng(7);
  for (int i = 0; i < 100; ++i) {
    const Quaternion a = RandomRotation(rng), b = RandomRotation(rng);
    const Vec3 v{0.3 * i - 2, 1.5, -0.25 * i};
    ExpectNear(a.Rotate(v), ToEigen(a) * ToEigen(v), 1e-12 * (1 + Norm(v)));
    const Eigen::Matrix3d r = ToEigen(a).toRotationMatrix();
    ExpectNear(a.AxisX(), r.col(0), 1e-14);
    ExpectNear(a.AxisY(), r.col(1), 1e-14);
    ExpectNear(a.AxisZ(), r.col(2), 1e-14);
    const Eigen::Quaterniond product = ToEigen(a) * ToEigen(b);
    const Quaternion ours = a * b;
    EXPECT_NEAR(ours.w, product.w(), 1e-15);
    EXPECT_NEAR(ours.x, product.x(), 1e-15);
    EXPECT_NEAR(ours.y, product.y(), 1e-15);
    EXPECT_NEAR(ours.z, product.z(), 1e-15);
    // The rotation vector is Eigen's angle-axis, the short way round.
    const Eigen::AngleAxisd aa(ToEigen(a));
    const double angle = aa.angle() > kPi ? aa.angle() - 2 * kPi : aa.angle();
    ExpectNear(a.RotationVector(), angle * aa.axis(), 1e-12);
    ExpectNear(Quaternion::FromRotationVector(a.RotationVector()).Rotate(v),
               ToEigen(a) * ToEigen(v), 1e-12 * (1 + Norm(v)));
  }
}

TEST(GeometryTest, RollPitchYawIsIntrinsicZYXAndRoundTrips) {
  const double roll = 0.3, pitch = -0.7, yaw = 2.1;
  const Quaternion q = Quaternion::FromRollPitchYaw(roll, pitch, yaw);
  const Eigen::Matrix3d expected = (Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) *
                                    Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitY()) *
                                    Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitX()))
                                       .toRotationMatrix();
  EXPECT_LT((RotationMatrix(q) - expected).norm(), 1e-14);
  const Vec3 back = q.RollPitchYaw();
  EXPECT_NEAR(back.x, roll, 1e-14);
  EXPECT_NEAR(back.y, pitch, 1e-14);
  EXPECT_NEAR(back.z, yaw, 1e-14);
}

TEST(GeometryTest, TheHoverAttitudeHasThePapersAxesExactly) {
  // x_b (lift) = +Z, y_b = +X, z_b (camera) = +Y, bit for bit: every component is 1/2.
  EXPECT_EQ(kHoverOrientation.AxisX(), (Vec3{0, 0, 1}));
  EXPECT_EQ(kHoverOrientation.AxisY(), (Vec3{1, 0, 0}));
  EXPECT_EQ(kHoverOrientation.AxisZ(), (Vec3{0, 1, 0}));
  EXPECT_EQ(kHoverOrientation.Rotate({0, 1, 0}), (Vec3{1, 0, 0}));
  EXPECT_EQ(PlanarOrientation(0), kHoverOrientation);
}

TEST(GeometryTest, PlanarOrientationHasThePapersTiltedAxes) {
  for (double psi : {0.2, -0.9, 3.0}) {
    const Quaternion q = PlanarOrientation(psi);
    // docs/frames.md: x_b = (sin psi, 0, cos psi), y_b = (cos psi, 0, -sin psi), z_b = +Y.
    ExpectNear(q.AxisX(), Eigen::Vector3d(std::sin(psi), 0, std::cos(psi)), 1e-15);
    ExpectNear(q.AxisY(), Eigen::Vector3d(std::cos(psi), 0, -std::sin(psi)), 1e-15);
    ExpectNear(q.AxisZ(), Eigen::Vector3d(0, 1, 0), 1e-15);
    // The hover attitude turned by psi about its own z_b is the same rotation.
    const Quaternion about_z_b = kHoverOrientation * Quaternion::FromAxisAngle({0, 0, 1}, psi);
    ExpectNear(about_z_b.AxisX(), ToEigen(q.AxisX()), 1e-15);
    // Yaw from hover, as `beeloop render --pose X,Y,Z,0,0,YAW` takes it, is psi.
    EXPECT_NEAR((kHoverOrientation.Conjugate() * q).RollPitchYaw().z, psi, 1e-14);
  }
}

TEST(GeometryTest, PlanarPsiIsExactWhenItsAngleReproducesTheOrientation) {
  for (double psi : {0.1234567890123, -1.0e-3, 2.5}) {
    const Quaternion q = PlanarOrientation(psi);
    EXPECT_EQ(PlanarPsi(q, psi), psi);                 // the exact angle
    EXPECT_NEAR(PlanarPsi(q), psi, 1e-15);             // the projection, rounded
    EXPECT_NEAR(PlanarPsi(q, psi + 0.1), psi, 1e-15);  // a stale angle is not used
  }
  // A body rolled about its lift axis keeps its projection: x_b does not move.
  const Quaternion rolled = PlanarOrientation(0.3) * Quaternion::FromAxisAngle({1, 0, 0}, 0.5);
  EXPECT_NEAR(PlanarPsi(rolled, 0.3), 0.3, 1e-15);
}

TEST(GeometryTest, BodyStatePlanarRoundTripsBitForBit) {
  PlanarBodyState p;
  p.x_world_m = 0.125;
  p.z_world_m = 0.75;
  p.psi_rad = 0.0987654321;
  p.xdot_world_mps = -0.3;
  p.zdot_world_mps = 0.2;
  p.psidot_radps = 1.7;
  p.y_world_m = 2;
  const BodyState s = BodyState::FromPlanar(p);
  EXPECT_EQ(s.position_world_m, (Vec3{0.125, 2, 0.75}));
  EXPECT_EQ(s.angular_velocity_body_radps, (Vec3{0, 0, 1.7}));
  const PlanarBodyState back = s.Planar();
  EXPECT_EQ(back.psi_rad, p.psi_rad);
  EXPECT_EQ(back.xdot_body_mps(), p.xdot_body_mps());
  EXPECT_EQ(back.ydot_body_mps(), p.ydot_body_mps());
  // The body-axis velocities are the projections onto the quaternion's axes.
  EXPECT_NEAR(back.xdot_body_mps(), Dot(s.velocity_world_mps, s.orientation.AxisX()), 1e-15);
  EXPECT_NEAR(back.ydot_body_mps(), Dot(s.velocity_world_mps, s.orientation.AxisY()), 1e-15);
  // Turned out of the plane, the stored angle no longer applies.
  BodyState turned = s;
  turned.orientation = s.orientation * Quaternion::FromAxisAngle({0, 1, 0}, 0.2);
  EXPECT_NE(turned.Planar().psi_rad, p.psi_rad);
}

TEST(GeometryTest, TheTurnAboutTheOpticalAxis) {
  // Planar: the difference of the angles, exactly.
  EXPECT_EQ(TurnAboutOpticalAxis(Attitude::Planar(0.1, 0), Attitude::Planar(0.35, 0)), 0.35 - 0.1);
  // Any attitude: the z component of the relative rotation, in the first frame's axes.
  const Quaternion from = Quaternion::FromRollPitchYaw(0.4, -0.2, 1.0);
  const Quaternion to = from * Quaternion::FromAxisAngle({0, 0, 1}, 0.05);
  EXPECT_NEAR(TurnAboutOpticalAxis({from, {}}, {to, {}}), 0.05, 1e-15);
  EXPECT_TRUE(std::isnan(TurnAboutOpticalAxis(Attitude::Unknown(), {to, {}})));
}

TEST(GeometryTest, AMountIsCarriedByItsBase) {
  // A sensor 1 cm along x_b, pitched -90 deg about y_b: at hover it sits 1 cm up and looks down.
  const Pose base{{1, 2, 0.5}, kHoverOrientation};
  const Pose mount{{0.01, 0, 0}, Quaternion::FromAxisAngle({0, 1, 0}, -kPi / 2)};
  const Pose sensor = Compose(base, mount);
  ExpectNear(sensor.position_world_m, Eigen::Vector3d(1, 2, 0.51), 1e-15);
  ExpectNear(sensor.orientation.AxisZ(), Eigen::Vector3d(0, 0, -1), 1e-15);
  // Its image up is the body's camera axis, +Y at hover.
  ExpectNear(sensor.orientation.AxisX(), Eigen::Vector3d(0, 1, 0), 1e-15);
}

}  // namespace
}  // namespace beeloop
