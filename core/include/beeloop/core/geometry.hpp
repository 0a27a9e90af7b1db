#pragma once
/// 3-vectors and unit quaternions as they cross the plugin interfaces.
///
/// Plain structs of doubles, not Eigen types: a plugin and the host may be
/// built with different vectorisation flags (-mavx, -march=native), which
/// change Eigen's alignment of fixed-size types such as Eigen::Quaterniond and
/// so the layout of any struct that holds one. These structs have one layout
/// under every flag. beeloop/core/eigen.hpp converts both ways for plugins that
/// compute with Eigen.

#include <cmath>

namespace beeloop {

/// Three components; the frame and unit are in the name of whatever holds it
/// (`velocity_world_mps`, `torque_body_Nm`).
struct Vec3 {
  double x = 0;
  double y = 0;
  double z = 0;
};

[[nodiscard]] constexpr Vec3 operator+(const Vec3& a, const Vec3& b) {
  return {a.x + b.x, a.y + b.y, a.z + b.z};
}
[[nodiscard]] constexpr Vec3 operator-(const Vec3& a, const Vec3& b) {
  return {a.x - b.x, a.y - b.y, a.z - b.z};
}
[[nodiscard]] constexpr Vec3 operator-(const Vec3& a) { return {-a.x, -a.y, -a.z}; }
[[nodiscard]] constexpr Vec3 operator*(double s, const Vec3& a) {
  return {s * a.x, s * a.y, s * a.z};
}
[[nodiscard]] constexpr Vec3 operator*(const Vec3& a, double s) { return s * a; }
[[nodiscard]] constexpr bool operator==(const Vec3& a, const Vec3& b) {
  return a.x == b.x && a.y == b.y && a.z == b.z;
}
[[nodiscard]] constexpr bool operator!=(const Vec3& a, const Vec3& b) { return !(a == b); }
[[nodiscard]] constexpr double Dot(const Vec3& a, const Vec3& b) {
  return a.x * b.x + a.y * b.y + a.z * b.z;
}
[[nodiscard]] constexpr Vec3 Cross(const Vec3& a, const Vec3& b) {
  return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}
[[nodiscard]] inline double Norm(const Vec3& a) { return std::sqrt(Dot(a, a)); }
[[nodiscard]] inline bool IsFinite(const Vec3& a) {
  return std::isfinite(a.x) && std::isfinite(a.y) && std::isfinite(a.z);
}

/// A rotation as the quaternion w + x i + y j + z k (Hamilton's convention).
/// An orientation named `orientation` rotates its frame's axes into the world:
/// v_world = orientation.Rotate(v_frame). Unit norm is the caller's to keep;
/// Normalized() restores it.
struct Quaternion {
  double w = 1;
  double x = 0;
  double y = 0;
  double z = 0;

  /// The rotation by `angle_rad` about the unit vector `axis` (right-hand rule).
  [[nodiscard]] static Quaternion FromAxisAngle(const Vec3& axis, double angle_rad) {
    const double s = std::sin(0.5 * angle_rad);
    return {std::cos(0.5 * angle_rad), s * axis.x, s * axis.y, s * axis.z};
  }
  /// The rotation by |v| about v / |v| (identity for v = 0).
  [[nodiscard]] static Quaternion FromRotationVector(const Vec3& v) {
    const double angle = beeloop::Norm(v);
    if (angle == 0) return {};
    return FromAxisAngle((1.0 / angle) * v, angle);
  }

  /// Roll, pitch and yaw about the frame's own x, y and z axes, applied yaw
  /// first (intrinsic z-y'-x'': R = R_z(yaw) R_y(pitch) R_x(roll)).
  [[nodiscard]] static Quaternion FromRollPitchYaw(double roll_rad, double pitch_rad,
                                                   double yaw_rad);
  /// The inverse of FromRollPitchYaw: (roll, pitch, yaw) in rad, pitch in
  /// [-pi/2, pi/2].
  [[nodiscard]] Vec3 RollPitchYaw() const {
    const Vec3 ax = AxisX(), ay = AxisY(), az = AxisZ();
    const double sin_pitch = -ax.z;
    return {std::atan2(ay.z, az.z),
            std::asin(sin_pitch < -1  ? -1
                      : sin_pitch > 1 ? 1
                                      : sin_pitch),
            std::atan2(ax.y, ax.x)};
  }

  [[nodiscard]] constexpr Quaternion Conjugate() const { return {w, -x, -y, -z}; }
  [[nodiscard]] double Norm() const { return std::sqrt(w * w + x * x + y * y + z * z); }
  [[nodiscard]] Quaternion Normalized() const {
    const double n = Norm();
    return {w / n, x / n, y / n, z / n};
  }
  /// v rotated by this (unit) quaternion: q v q*.
  [[nodiscard]] constexpr Vec3 Rotate(const Vec3& v) const {
    // v + 2 w (u x v) + 2 u x (u x v), u the vector part.
    const Vec3 u{x, y, z};
    const Vec3 t = 2.0 * Cross(u, v);
    return v + w * t + Cross(u, t);
  }
  /// The rotated frame's axes in the outer frame (the columns of the rotation matrix).
  [[nodiscard]] constexpr Vec3 AxisX() const {
    return {1 - 2 * (y * y + z * z), 2 * (x * y + w * z), 2 * (x * z - w * y)};
  }
  [[nodiscard]] constexpr Vec3 AxisY() const {
    return {2 * (x * y - w * z), 1 - 2 * (x * x + z * z), 2 * (y * z + w * x)};
  }
  [[nodiscard]] constexpr Vec3 AxisZ() const {
    return {2 * (x * z + w * y), 2 * (y * z - w * x), 1 - 2 * (x * x + y * y)};
  }
  /// The rotation vector (axis times angle, the angle in [0, pi]) of this unit quaternion.
  [[nodiscard]] Vec3 RotationVector() const {
    const double sign = w < 0 ? -1.0 : 1.0;
    const Vec3 u{sign * x, sign * y, sign * z};
    const double s = beeloop::Norm(u);
    if (s == 0) return {};
    return (2.0 * std::atan2(s, sign * w) / s) * u;
  }
};

/// The composition "b, then a" (a * b): rotates by b first, then by a.
[[nodiscard]] constexpr Quaternion operator*(const Quaternion& a, const Quaternion& b) {
  return {
      a.w * b.w - a.x * b.x - a.y * b.y - a.z * b.z, a.w * b.x + a.x * b.w + a.y * b.z - a.z * b.y,
      a.w * b.y - a.x * b.z + a.y * b.w + a.z * b.x, a.w * b.z + a.x * b.y - a.y * b.x + a.z * b.w};
}
[[nodiscard]] constexpr bool operator==(const Quaternion& a, const Quaternion& b) {
  return a.w == b.w && a.x == b.x && a.y == b.y && a.z == b.z;
}
[[nodiscard]] constexpr bool operator!=(const Quaternion& a, const Quaternion& b) {
  return !(a == b);
}

inline Quaternion Quaternion::FromRollPitchYaw(double roll_rad, double pitch_rad, double yaw_rad) {
  return FromAxisAngle({0, 0, 1}, yaw_rad) * FromAxisAngle({0, 1, 0}, pitch_rad) *
         FromAxisAngle({1, 0, 0}, roll_rad);
}

/// The body at hover (docs/frames.md): x_b (the lift axis) = +Z, y_b = +X,
/// z_b (the camera axis) = +Y. A rotation by -120 deg about (1, 1, 1): every
/// component is exactly 1/2, so the hover attitude rotates vectors without
/// rounding.
inline constexpr Quaternion kHoverOrientation{0.5, -0.5, -0.5, -0.5};

/// The paper's planar attitude (Fig. 3): the hover attitude turned by psi about
/// z_b (= +Y), so that x_b = (sin psi, 0, cos psi) and y_b = (cos psi, 0, -sin psi).
[[nodiscard]] inline Quaternion PlanarOrientation(double psi_rad) {
  return Quaternion::FromAxisAngle({0, 1, 0}, psi_rad) * kHoverOrientation;
}

/// The planar projection of an orientation: the angle psi from Z to x_b
/// measured about +Y, atan2(x_b . X, x_b . Z). For a body that has rolled or
/// pitched out of the X-Z plane it is the angle of x_b's projection onto that
/// plane.
///
/// `exact_psi_rad` is the angle the orientation was made from, when it was made
/// by PlanarOrientation (BodyState, Pose and Attitude carry it as
/// `planar_psi_rad`): it is returned when PlanarOrientation(exact_psi_rad)
/// reproduces `orientation` bit for bit, so that the paper's planar arithmetic
/// sees the psi its plant integrated and not one rounded through a quaternion;
/// a stale or absent (NaN) value is never used.
/// Whether `orientation` is PlanarOrientation(`psi_rad`) bit for bit (false for
/// a NaN angle): when a planar angle carried beside a quaternion may be used.
[[nodiscard]] inline bool IsPlanarOrientationOf(const Quaternion& orientation, double psi_rad) {
  return std::isfinite(psi_rad) && PlanarOrientation(psi_rad) == orientation;
}

[[nodiscard]] inline double PlanarPsi(const Quaternion& orientation,
                                      double exact_psi_rad = std::nan("")) {
  if (IsPlanarOrientationOf(orientation, exact_psi_rad)) return exact_psi_rad;
  const Vec3 x_b = orientation.AxisX();
  return std::atan2(x_b.x, x_b.z);
}

}  // namespace beeloop
