#pragma once
/// Conversions between the interface's plain geometry types
/// (beeloop/core/geometry.hpp) and Eigen's, for plugins that compute with
/// Eigen. Header-only; include it only where Eigen is available.

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "beeloop/core/geometry.hpp"

namespace beeloop {

[[nodiscard]] inline Eigen::Vector3d ToEigen(const Vec3& v) { return {v.x, v.y, v.z}; }
[[nodiscard]] inline Eigen::Quaterniond ToEigen(const Quaternion& q) {
  return Eigen::Quaterniond(q.w, q.x, q.y, q.z);
}
[[nodiscard]] inline Vec3 FromEigen(const Eigen::Vector3d& v) { return {v.x(), v.y(), v.z()}; }
[[nodiscard]] inline Quaternion FromEigen(const Eigen::Quaterniond& q) {
  return {q.w(), q.x(), q.y(), q.z()};
}
/// The rotation matrix of a unit quaternion: its columns are the rotated frame's
/// axes (Quaternion::AxisX, AxisY, AxisZ) in the outer frame.
[[nodiscard]] inline Eigen::Matrix3d RotationMatrix(const Quaternion& q) {
  Eigen::Matrix3d r;
  r.col(0) = ToEigen(q.AxisX());
  r.col(1) = ToEigen(q.AxisY());
  r.col(2) = ToEigen(q.AxisZ());
  return r;
}

}  // namespace beeloop
