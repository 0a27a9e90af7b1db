#pragma once

#include <Eigen/Core>

#include "beeloop/physics/body_parameters.hpp"
#include "beeloop/physics/planar_state.hpp"

namespace beeloop::control {

/// Hover state in the paper's order [x, xdot, y, ydot, psi, psidot] (Section II-E): x along x_b
/// (vertical at hover, = Z), y along y_b (lateral, = X at hover) [m, m/s, rad, rad/s].
using HoverState = Eigen::Matrix<double, 6, 1>;
/// Control input [F, tau] [N, N m].
using HoverInput = Eigen::Vector2d;

/// Indices into HoverState.
enum HoverIndex : Eigen::Index { kX = 0, kXDot = 1, kY = 2, kYDot = 3, kPsi = 4, kPsiDot = 5 };

/// Continuous-time linear model xdot = A x + B u about hover.
struct LinearModel {
  Eigen::MatrixXd A;  ///< 6 x 6
  Eigen::MatrixXd B;  ///< 6 x 2
};

/// Maps a hover-coordinate state to the world state. The hover coordinates are the body axes
/// frozen at the hover attitude psi = 0: x = Z, xdot = Zdot, y = X, ydot = Xdot (to first
/// order about hover these equal the body-frame quantities, since the velocities are zero there).
[[nodiscard]] physics::PlanarState HoverToWorld(const HoverState& hover);
/// Inverse of HoverToWorld.
[[nodiscard]] HoverState WorldToHover(const physics::PlanarState& world);

/// Analytic linearisation of eqs. (1)-(3) about hover (F = m g, tau = 0, zero velocity, zero
/// wind): xddot = dF / m, yddot = g psi, psiddot = tau / I_zz. The quadratic drag has zero slope
/// at v = 0, so A has no damping terms.
[[nodiscard]] LinearModel LinearizeHoverAnalytic(const physics::BodyParameters& parameters);

/// Numerical linearisation by central differences of physics::BodyModel::Derivative in hover
/// coordinates. Steps are `relative_step` times a per-variable scale (1 m, 1 m/s, 1 rad, 1 rad/s,
/// m g, I_zz * 1 rad/s^2).
[[nodiscard]] LinearModel LinearizeHoverNumeric(const physics::BodyParameters& parameters,
                                                double relative_step = 1e-6);

}  // namespace beeloop::control
