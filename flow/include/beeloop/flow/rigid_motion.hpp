#pragma once
/// Body rates (and translation over depth) from dense optical flow: a
/// least-squares fit of the rigid-motion flow model to the per-pixel fields
/// of one or more cameras on one body (docs/flow-algorithms.md, "Body rates
/// from the flow field").
///
/// The model (Longuet-Higgins and Prazdny), derived for beeloop's axes
/// (docs/frames.md): in camera axes (c_u along image right, c_v along image
/// down, c_z the optical axis; a right-handed frame), with the pixel's
/// normalised coordinates x = (u - cx) / f_x, y = (v - cy) / f_y, the camera's
/// velocity V and rate w, and the scene point's depth Z along the optical axis,
///
///   du/dt / f_x = (-V_u + x V_z) / Z + x y w_u - (1 + x^2) w_v + y w_z
///   dv/dt / f_y = (-V_v + y V_z) / Z + (1 + y^2) w_u - x y w_v - x w_z.
///
/// The rotational part does not depend on depth. Depth comes from a plane
/// per camera: the pixel's ray (x, y, 1) meets the plane n . P = d at
/// 1 / Z = g / d with g = (x, y, 1) . n; the fit solves for V / d. Pixels
/// whose ray misses the plane (g <= 0: above its horizon) are taken as far
/// (translation moves them not at all), which is right for a sky. The
/// default n = (0, 0, 1) is a plane facing the camera at one depth.
///
/// The sensor's own axes (x_s image up, y_s image right, z_s the optical axis)
/// relate to the camera axes by c_u = y_s, c_v = -x_s, c_z = z_s.

#include <array>
#include <cstdint>
#include <span>
#include <vector>

#include "beeloop/flow/flow_algorithm.hpp"

namespace beeloop::flow {

/// One camera's field and geometry.
struct RigidFlowView {
  int width = 0;
  int height = 0;
  /// Per-pixel flow in px/s along u and v, row-major, width * height each.
  std::span<const float> u_px_per_s;
  std::span<const float> v_px_per_s;
  /// 1 where the pixel has an estimate; the others are left out.
  std::span<const std::uint8_t> valid;
  double focal_x_px = 0;
  double focal_y_px = 0;
  /// The rotation from the sensor's axes to the body's (row-major 3 x 3: the
  /// sensor's x_s, y_s and z_s in body axes are its columns). Identity: the
  /// body's own camera, or a fit in the sensor's own axes.
  std::array<double, 9> sensor_to_body = {1, 0, 0, 0, 1, 0, 0, 0, 1};
  /// The depth plane's unit normal in camera axes (c_u, c_v, c_z), pointing
  /// from the camera to the plane.
  std::array<double, 3> plane_normal_camera = {0, 0, 1};
};

struct RigidMotionOptions {
  /// Which body rates are solved for (x_b, y_b, z_b); the others are held at
  /// known_rate_body_radps (zero: a planar body turns about z_b only; a gyro's
  /// reading: none solved, the translation alone fitted to what the turn leaves).
  std::array<bool, 3> solve_rate = {true, true, true};
  std::array<double, 3> known_rate_body_radps = {0, 0, 0};
  /// Side of the square patch over which the flow's errors are correlated
  /// (a Lucas-Kanade window's side): the uncertainty counts one independent
  /// residual per patch rather than per pixel.
  double correlation_px = 1;
  /// Huber reweighting passes after the first solve (0: plain least squares).
  /// They take the weight off pixels whose flow the model does not explain
  /// (occlusion edges, parallax off the plane).
  int robust_iterations = 2;
};

struct RigidMotionFit {
  /// False when too few pixels or a singular system: every number is then NaN.
  bool ok = false;
  /// Body rates about x_b, y_b, z_b (rad/s); NaN for those not solved.
  std::array<double, 3> rate_radps{};
  /// Their one-sigma uncertainty (rad/s), from the weighted residuals and the
  /// system's inverse; NaN for those not solved.
  std::array<double, 3> rate_sigma_radps{};
  /// Per view: the camera's velocity over the plane's distance, V / d (1/s),
  /// in the sensor's axes (x_s, y_s, z_s), and its one-sigma uncertainty.
  std::vector<std::array<double, 3>> translation_over_depth_per_s;
  std::vector<std::array<double, 3>> translation_sigma_per_s;
  /// RMS of the weighted residuals (px/s) and the pixels behind the fit.
  double residual_rms_px_per_s = 0;
  int pixels = 0;
};

/// Fits the rates shared by every view and one translation per view.
[[nodiscard]] RigidMotionFit FitRigidMotion(std::span<const RigidFlowView> views,
                                            const RigidMotionOptions& options);

/// The model's flow (px/s along u and v) at pixel (u_px, v_px) of `view` for
/// body rates `rate_body_radps` and the camera's translation over depth
/// `translation_over_depth_per_s` (sensor axes): what FitRigidMotion fits.
[[nodiscard]] std::array<double, 2> RigidMotionFlow(
    const RigidFlowView& view, double u_px, double v_px,
    const std::array<double, 3>& rate_body_radps,
    const std::array<double, 3>& translation_over_depth_per_s);

/// What FitRatesThroughWarp gives: the last pass's flow and field, and its fit.
struct WarpedRateFit {
  FlowResult flow;
  RigidMotionFit fit;
  int passes = 0;
};

/// A dense flow algorithm's field of a frame pair with the body rates fitted
/// to it, the turn about the optical axis iterated through the algorithm's
/// own warp. A per-pixel field holds its departures from the warp as a
/// one-step estimate, which on fine texture reads with a gain above 1 (1.2-1.5
/// on the rendered meadow: the gradient filter's response falls at high
/// spatial frequencies); warping by the turn leaves only the last pass's
/// error to that gain. Each of `passes` passes sets the turn prior (the first
/// to `initial_turn_rad`, the turn between the frames as best known; then the
/// last fitted turn), warps by it at any size (LucasKanade::SetTurnWarpMinPx
/// 0, restored after) and fits. `geometry` gives the focal lengths, mount and
/// plane; its field spans are filled from `field` (px per frame times
/// `frame_rate_hz`, kept in `field_px_per_s`).
[[nodiscard]] WarpedRateFit FitRatesThroughWarp(
    FlowAlgorithm& algorithm, ImageView previous, ImageView current, double frame_rate_hz,
    double initial_turn_rad, RigidFlowView geometry, const RigidMotionOptions& options, int passes,
    DenseField* field, std::vector<float>* field_u_px_per_s, std::vector<float>* field_v_px_per_s);

}  // namespace beeloop::flow
