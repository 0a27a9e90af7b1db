#pragma once

#include <Eigen/Core>

namespace beeloop::physics {

/// State vector in the order of PlanarState's fields.
using StateVector = Eigen::Matrix<double, 6, 1>;

/// A vector in the X-Z plane of the world frame (docs/frames.md): x() is X, y() is Z.
using WorldVector = Eigen::Vector2d;

/// A vector in body axes: x() along x_b (thrust axis), y() along y_b (lateral).
using BodyVector = Eigen::Vector2d;

/// Thrust axis x_b = (sin psi, cos psi) in world (X, Z) coordinates.
[[nodiscard]] WorldVector ThrustAxisWorld(double psi_rad);
/// Lateral axis y_b = (cos psi, -sin psi) in world (X, Z) coordinates.
[[nodiscard]] WorldVector LateralAxisWorld(double psi_rad);
/// Projects a world-frame vector onto the body axes: (v . x_b, v . y_b).
[[nodiscard]] BodyVector WorldToBody(const WorldVector& v_world, double psi_rad);
/// Inverse of WorldToBody: v_b.x() x_b + v_b.y() y_b.
[[nodiscard]] WorldVector BodyToWorld(const BodyVector& v_body, double psi_rad);

/// Planar rigid-body state in the world frame (docs/frames.md). psi is the rotation about z_b
/// that takes Z to x_b; positive psi tilts the thrust towards +X.
struct PlanarState {
  double x_world_m = 0.0;       ///< X position [m]
  double z_world_m = 0.0;       ///< Z position (height) [m]
  double psi_rad = 0.0;         ///< attitude [rad]
  double xdot_world_mps = 0.0;  ///< X velocity [m/s]
  double zdot_world_mps = 0.0;  ///< Z velocity [m/s]
  double psidot_radps = 0.0;    ///< attitude rate [rad/s]

  /// World velocity (Xdot, Zdot) [m/s].
  [[nodiscard]] WorldVector VelocityWorld() const { return {xdot_world_mps, zdot_world_mps}; }
  /// Body-frame velocity (xdot_b, ydot_b) = (v_W . x_b, v_W . y_b) [m/s].
  [[nodiscard]] BodyVector VelocityBody() const;
  /// Same as VelocityBody().x(): velocity along the thrust axis [m/s].
  [[nodiscard]] double XdotBodyMps() const { return VelocityBody().x(); }
  /// Same as VelocityBody().y(): lateral velocity [m/s].
  [[nodiscard]] double YdotBodyMps() const { return VelocityBody().y(); }

  /// [X, Z, psi, Xdot, Zdot, psidot].
  [[nodiscard]] StateVector ToVector() const;
  [[nodiscard]] static PlanarState FromVector(const StateVector& v);
  /// True when every field is finite (no NaN or inf).
  [[nodiscard]] bool IsFinite() const;
};

}  // namespace beeloop::physics
