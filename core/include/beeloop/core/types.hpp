#pragma once
/// Small value types that flow between the components each tick.
/// Frames and axes are defined in docs/frames.md.

#include <cmath>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "beeloop/core/image.hpp"

namespace beeloop {

/// True rigid-body state of the bee in the world X-Z plane (docs/frames.md).
struct BodyState {
  double x_world_m = 0;       ///< X, horizontal
  double z_world_m = 0;       ///< Z, up
  double psi_rad = 0;         ///< rotation about z_b taking Z to x_b
  double xdot_world_mps = 0;  ///< dX/dt
  double zdot_world_mps = 0;  ///< dZ/dt
  double psidot_radps = 0;    ///< dpsi/dt
  double y_world_m = 0;       ///< depth of the plane of motion (constant)

  /// Velocity along the thrust axis x_b.
  [[nodiscard]] double xdot_body_mps() const {
    return xdot_world_mps * std::sin(psi_rad) + zdot_world_mps * std::cos(psi_rad);
  }
  /// Velocity along the lateral axis y_b.
  [[nodiscard]] double ydot_body_mps() const {
    return xdot_world_mps * std::cos(psi_rad) - zdot_world_mps * std::sin(psi_rad);
  }
};

/// Pose of the sensor: at the body centre, looking along z_b, image up along x_b.
struct Pose {
  double x_world_m = 0;
  double y_world_m = 0;
  double z_world_m = 0;
  double psi_rad = 0;
};

/// Actuator command in the body frame (paper eqs. 1 and 3).
struct Command {
  double thrust_N = 0;   ///< lift force F along +x_b
  double torque_Nm = 0;  ///< yaw torque tau about +z_b
};

/// The command range a controller clamps to (IController::Limits). The
/// scheduler counts the ticks at a limit (metrics.json). Unbounded by default.
struct CommandLimits {
  double thrust_min_N = -std::numeric_limits<double>::infinity();
  double thrust_max_N = std::numeric_limits<double>::infinity();
  double torque_max_Nm = std::numeric_limits<double>::infinity();  ///< |tau| bound
};

/// Wind velocity in the world frame.
struct Wind {
  double x_world_mps = 0;
  double z_world_mps = 0;
};

/// Limits and defaults of a CameraSpec: what a sensor may ask of its
/// environment and every environment must render. One place for the sensor
/// plugins' parameter tables (ParamSpec min/max), the sensor model, the
/// renderer and IEnvironment::Render's check, so that a value the schema
/// accepts is one the renderer draws.
/// Full field of view, deg. 170 deg: a pinhole's image grows as tan(fov / 2),
/// so beyond it nearly the whole image is the rim (tan 85 deg = 11.4).
inline constexpr double kMinFovDeg = 1;
inline constexpr double kMaxFovDeg = 170;
inline constexpr double kDefaultFovDeg = 90;  ///< Table I's middle value
/// Pixel integration, rendered samples per output pixel along each axis.
inline constexpr int kMaxSupersample = 8;
/// A CameraSpec's own default: 2 x 2 exact supersampling, what the sensors
/// choose from 128 px up (SupersampleForSize).
inline constexpr int kDefaultSupersample = 2;
/// A sensor's `supersample: 0`, its default: the factor is chosen by the
/// rendered image's size (SupersampleForSize).
inline constexpr int kSupersampleBySize = 0;

/// The smallest exact-supersampling factor whose 8-bit sensor image stays
/// within 1 ADC code mean of an 8 x 8 supersampled reference of the same view
/// at every Table I size and field of view (#12's fidelity bound, measured by
/// tests/pixel_integration_fidelity_test.cpp, figures in docs/environment.md):
/// 3 x 3 for images whose larger side is under 128 px, 2 x 2 from 128 px.
/// Small images pay more samples per pixel but are cheap to render.
constexpr int SupersampleForSize(int width_px, int height_px) {
  return (width_px > height_px ? width_px : height_px) < 128 ? 3 : 2;
}

/// A sensor's `supersample` parameter made concrete for an image of the given size.
constexpr int ResolveSupersample(int requested, int width_px, int height_px) {
  return requested == kSupersampleBySize ? SupersampleForSize(width_px, height_px) : requested;
}

/// Pinhole camera of a sensor: square or rectangular image, full field of view across the width.
struct CameraSpec {
  int width_px = 64;
  int height_px = 64;
  double fov_deg = kDefaultFovDeg;  ///< [kMinFovDeg, kMaxFovDeg]
  /// Rendered samples per output pixel along each axis (pixel integration), [1, kMaxSupersample];
  /// 1 = point sampling.
  int supersample = kDefaultSupersample;
};

/// One 8-bit intensity image from a sensor.
struct SensorFrame {
  double time_s = 0;  ///< the tick the frame was taken for (set by ISensor::Capture)
  Image image;        ///< 1 channel
  /// When the device exposed the frame, on the run's time axis: set by
  /// hardware sensors from the device's own clock; NaN for simulated sensors,
  /// whose frame is exactly at time_s. Flow divides by the interval between
  /// two exposures when both are known, by the loop period otherwise.
  double exposure_time_s = std::numeric_limits<double>::quiet_NaN();
  /// false when the device delivered no new frame this tick (lost or
  /// corrupted on the link): `image` then still holds the last good frame and
  /// the scheduler holds the last flow instead of computing flow of a repeat.
  bool fresh = true;
  /// Pinhole focal lengths of `image` along u and v, in its pixels (after any
  /// binning): f = (size / 2) / tan(fov / 2) per axis. NaN when the sensor does
  /// not know its optics. Flow plugins take the rotational field of a yaw from
  /// them (docs/frames.md); with NaN they assume square pixels.
  double focal_x_px = std::numeric_limits<double>::quiet_NaN();
  double focal_y_px = std::numeric_limits<double>::quiet_NaN();
  /// The sensor's attitude psi (its turn about the optical axis) at this
  /// frame: the pose's, ideal and noise-free, set by ISensor::Capture (NaN
  /// before a capture). Flow plugins may take the turn between two frames as
  /// a linearisation point (what a gyro would give on the vehicle); their
  /// result still holds the whole flow, so noise in it would only move the
  /// point the solves are linearised about. The controller's attitude noise
  /// applies to its own attitude input, not to this.
  double psi_rad = std::numeric_limits<double>::quiet_NaN();
};

/// One flow vector for the whole sensor, in image axes (u right, v down).
struct FlowEstimate {
  double time_s = 0;
  double flow_x_px_per_s = 0;
  double flow_y_px_per_s = 0;
  double confidence = 0;  ///< in [0, 1]; 0 when the frame carried no usable texture
  int valid_pixels = 0;
  /// The flow this estimate would hold per rad/s of yaw psi' (rotation about
  /// the optical axis), from the same pixels and weights: the plugin's own
  /// reduction applied to the rotational field psi' x r of each pixel. A
  /// controller subtracts psi' times it to de-rotate per pixel before the mean
  /// (docs/control.md). NaN when the plugin does not compute it.
  double rotation_x_px_per_s_per_radps = std::numeric_limits<double>::quiet_NaN();
  double rotation_y_px_per_s_per_radps = std::numeric_limits<double>::quiet_NaN();
};

/// Optional per-pixel flow of the last Step (px/s, image axes), for
/// algorithms that compute one (dense Lucas-Kanade). Row-major.
struct DenseFlowField {
  int width = 0;
  int height = 0;
  std::vector<float> u_px_per_s;
  std::vector<float> v_px_per_s;
  std::vector<std::uint8_t> valid;  ///< 1 where the pixel has an estimate
};

/// Measured attitude handed to the controller (ideal: the true psi; see the controller's docs).
struct Attitude {
  double psi_rad = 0;
  double psidot_radps = 0;
};

/// What a controller sees each tick.
struct ControlInput {
  double time_s = 0;
  double period_s = 0;  ///< loop period
  FlowEstimate flow;
  Attitude attitude;
};

/// The controller's estimate of the paper's state vector [x, x', y, y', psi, psi'] in body axes.
struct StateEstimate {
  double x_body_m = 0;
  double xdot_body_mps = 0;
  double y_body_m = 0;
  double ydot_body_mps = 0;
  double psi_rad = 0;
  double psidot_radps = 0;
};

/// Flow-to-velocity gains G (paper Section II-E), signed: the flow a 1 m/s motion produces.
struct FlowGain {
  double lateral_px_per_s_per_mps = 0;   ///< flow u per m/s of motion along +y_b (+X at hover)
  double vertical_px_per_s_per_mps = 0;  ///< flow v per m/s of motion along +x_b (+Z at hover)
  /// Flow u and v per rad/s of yaw about the optical axis alone: zero for texture centred in
  /// the image, not zero when the algorithm's weight sits off-centre (ground below, sky above).
  double rotation_u_px_per_s_per_radps = 0;
  double rotation_v_px_per_s_per_radps = 0;
};

/// Mass and power a component adds to the vehicle, for weighing performance
/// against cost in sweeps. NaN means unknown.
struct CostEstimate {
  double mass_mg = std::numeric_limits<double>::quiet_NaN();
  double power_mW = std::numeric_limits<double>::quiet_NaN();
};

/// How a plant ends a run.
enum class PlantStatus { kOk, kHitGround, kLeftVolume, kDiverged };

[[nodiscard]] inline const char* ToString(PlantStatus status) {
  switch (status) {
    case PlantStatus::kOk:
      return "ok";
    case PlantStatus::kHitGround:
      return "hit_ground";
    case PlantStatus::kLeftVolume:
      return "left_flight_volume";
    case PlantStatus::kDiverged:
      return "diverged";
  }
  return "unknown";
}

/// One entry of a component's run metadata: a matrix of numbers or a text.
struct MetadataEntry {
  std::string key;
  std::string text;            ///< used when `values` is empty
  std::vector<double> values;  ///< row-major
  int rows = 0;
  int cols = 0;
};

}  // namespace beeloop
