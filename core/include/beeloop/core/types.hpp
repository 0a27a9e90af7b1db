#pragma once
/// Small value types that flow between the components each tick.
/// Frames and axes are defined in docs/frames.md.

#include <cmath>
#include <cstdint>
#include <limits>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "beeloop/core/geometry.hpp"
#include "beeloop/core/image.hpp"

namespace beeloop {

/// The paper's planar state (Fig. 3, eqs. 1-3): the motion in the world X-Z
/// plane, psi about z_b from Z to x_b, and the plane's depth Y. A projection of
/// BodyState (BodyState::Planar), so that planar code reads as the paper prints it.
struct PlanarBodyState {
  double x_world_m = 0;       ///< X, horizontal
  double z_world_m = 0;       ///< Z, up
  double psi_rad = 0;         ///< rotation about z_b taking Z to x_b
  double xdot_world_mps = 0;  ///< dX/dt
  double zdot_world_mps = 0;  ///< dZ/dt
  double psidot_radps = 0;    ///< dpsi/dt, the body rate about z_b
  double y_world_m = 0;       ///< depth of the plane of motion

  /// Velocity along the thrust axis x_b.
  [[nodiscard]] double xdot_body_mps() const {
    return xdot_world_mps * std::sin(psi_rad) + zdot_world_mps * std::cos(psi_rad);
  }
  /// Velocity along the lateral axis y_b.
  [[nodiscard]] double ydot_body_mps() const {
    return xdot_world_mps * std::cos(psi_rad) - zdot_world_mps * std::sin(psi_rad);
  }
};

/// True rigid-body state of the bee (docs/frames.md, docs/architecture.md).
struct BodyState {
  Vec3 position_world_m;
  /// Body to world: v_world = orientation.Rotate(v_body). Unit norm.
  Quaternion orientation = kHoverOrientation;
  Vec3 velocity_world_mps;
  /// Body rates about x_b (the lift axis), y_b and z_b (the camera axis).
  Vec3 angular_velocity_body_radps;
  /// The psi `orientation` was made from by PlanarOrientation (FromPlanar sets
  /// it; NaN otherwise): Planar() returns it while it still reproduces the
  /// orientation exactly (PlanarPsi), so planar runs keep their 0.x bytes.
  double planar_psi_rad = std::numeric_limits<double>::quiet_NaN();

  /// The planar projection: X, Z, psi = PlanarPsi(orientation), X', Z', the
  /// rate about z_b, and Y. Exact for a body in the X-Z plane.
  [[nodiscard]] PlanarBodyState Planar() const {
    PlanarBodyState p;
    p.x_world_m = position_world_m.x;
    p.z_world_m = position_world_m.z;
    p.psi_rad = PlanarPsi(orientation, planar_psi_rad);
    p.xdot_world_mps = velocity_world_mps.x;
    p.zdot_world_mps = velocity_world_mps.z;
    p.psidot_radps = angular_velocity_body_radps.z;
    p.y_world_m = position_world_m.y;
    return p;
  }
  /// The body in the plane Y = p.y_world_m with attitude PlanarOrientation(psi).
  [[nodiscard]] static BodyState FromPlanar(const PlanarBodyState& p) {
    BodyState s;
    s.position_world_m = {p.x_world_m, p.y_world_m, p.z_world_m};
    s.orientation = PlanarOrientation(p.psi_rad);
    s.velocity_world_mps = {p.xdot_world_mps, 0, p.zdot_world_mps};
    s.angular_velocity_body_radps = {0, 0, p.psidot_radps};
    s.planar_psi_rad = p.psi_rad;
    return s;
  }
};

/// Pose of a sensor: where it is and how its axes lie in the world. A sensor's
/// axes are named as the body's: it looks along its z, image up along its x,
/// image right along its y (docs/frames.md). The default is the body's own
/// camera at hover.
struct Pose {
  Vec3 position_world_m;
  /// Sensor axes to world. Unit norm.
  Quaternion orientation = kHoverOrientation;
  /// The psi `orientation` was made from (Pose::Planar; NaN otherwise), as BodyState's.
  double planar_psi_rad = std::numeric_limits<double>::quiet_NaN();

  /// The planar pose: at (x, y, z), attitude PlanarOrientation(psi).
  [[nodiscard]] static Pose Planar(double x_world_m, double y_world_m, double z_world_m,
                                   double psi_rad) {
    return {{x_world_m, y_world_m, z_world_m}, PlanarOrientation(psi_rad), psi_rad};
  }
  /// PlanarPsi of the orientation (exact for a planar pose).
  [[nodiscard]] double PlanarPsi() const { return beeloop::PlanarPsi(orientation, planar_psi_rad); }
};

/// `mount` (a pose in the frame of `base`) carried by `base`: the world pose of
/// a sensor mounted at `mount` on a body at `base`.
[[nodiscard]] inline Pose Compose(const Pose& base, const Pose& mount) {
  return {base.position_world_m + base.orientation.Rotate(mount.position_world_m),
          base.orientation * mount.orientation, std::numeric_limits<double>::quiet_NaN()};
}

/// Actuator command in body axes: the lift along x_b and three torques. The
/// paper's planar body takes the thrust and the torque about z_b (eqs. 1 and 3)
/// and ignores the other two.
struct Command {
  double thrust_N = 0;  ///< lift force F along +x_b
  Vec3 torque_body_Nm;  ///< about x_b, y_b and z_b; z is the paper's tau_psi

  /// The paper's command: thrust and the torque about z_b.
  [[nodiscard]] static Command Planar(double thrust_N, double torque_z_Nm) {
    return {thrust_N, {0, 0, torque_z_Nm}};
  }
};

/// The command range a controller clamps to (IController::Limits). The
/// scheduler counts the ticks at a limit (metrics.json). Unbounded by default.
struct CommandLimits {
  double thrust_min_N = -std::numeric_limits<double>::infinity();
  double thrust_max_N = std::numeric_limits<double>::infinity();
  /// |tau| bound per body axis.
  Vec3 torque_max_Nm = {std::numeric_limits<double>::infinity(),
                        std::numeric_limits<double>::infinity(),
                        std::numeric_limits<double>::infinity()};
};

/// Wind: the air's velocity in the world frame.
struct Wind {
  Vec3 velocity_world_mps;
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
/// at every Table I size and field of view (the project's fidelity bound, measured by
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

/// An attitude as a controller or a flow plugin receives it: the orientation
/// of the body (or sensor) axes in the world and the rates about those axes.
/// Ideal in the loop (the plant's true state); see the controller's docs for noise.
struct Attitude {
  Quaternion orientation = kHoverOrientation;  ///< body (sensor) axes to world
  Vec3 angular_velocity_radps;                 ///< about the body (sensor) axes
  /// The psi `orientation` was made from (NaN when not planar), as BodyState's.
  double planar_psi_rad = std::numeric_limits<double>::quiet_NaN();

  /// The true attitude of a body state: its orientation and body rates.
  [[nodiscard]] static Attitude Of(const BodyState& state) {
    return {state.orientation, state.angular_velocity_body_radps, state.planar_psi_rad};
  }
  /// NaN in every component: not measured.
  [[nodiscard]] static Attitude Unknown() {
    constexpr double n = std::numeric_limits<double>::quiet_NaN();
    return {{n, n, n, n}, {n, n, n}, n};
  }
  /// The planar attitude: PlanarOrientation(psi), rate psidot about z.
  [[nodiscard]] static Attitude Planar(double psi_rad, double psidot_radps) {
    return {PlanarOrientation(psi_rad), {0, 0, psidot_radps}, psi_rad};
  }
  /// The paper's psi (PlanarPsi, exact for a planar attitude) and psi' (the rate about z).
  [[nodiscard]] double PlanarPsi() const { return beeloop::PlanarPsi(orientation, planar_psi_rad); }
  [[nodiscard]] double PlanarPsidot() const { return angular_velocity_radps.z; }
};

/// The turn about the optical axis (z) from attitude `from` to attitude `to`:
/// the z component of the rotation vector of from* to, rad. Two planar
/// attitudes (both exact, PlanarPsi) turn by psi(to) - psi(from), computed so.
/// NaN when either orientation is unknown.
[[nodiscard]] inline double TurnAboutOpticalAxis(const Attitude& from, const Attitude& to) {
  if (IsPlanarOrientationOf(from.orientation, from.planar_psi_rad) &&
      IsPlanarOrientationOf(to.orientation, to.planar_psi_rad)) {
    return to.planar_psi_rad - from.planar_psi_rad;
  }
  return (from.orientation.Conjugate() * to.orientation).RotationVector().z;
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

/// Why a sensor delivered no fresh frame at a tick (SensorFrame::loss). The
/// numbers are the codes of the `sensor_loss_reason` column (docs/recording.md).
enum class FrameLoss : std::uint8_t {
  kNone = 0,       ///< a fresh frame
  kTimeout = 1,    ///< nothing answered within the sensor's timeout
  kCorrupt = 2,    ///< the frame arrived but failed its framing, checksum or length checks
  kGeometry = 3,   ///< it answered the request with another size than was asked for
  kBinning = 4,    ///< it answered with another binning than was asked for
  kVersion = 5,    ///< the device speaks another protocol version
  kReadError = 6,  ///< the port or bus read failed
  kOther = 7,      ///< the sensor marked the frame lost without a reason
};
inline constexpr int kFrameLossKinds = 8;
/// "none", "timeout", "corrupt", "geometry", "binning", "version", "read_error", "other".
[[nodiscard]] inline const char* ToString(FrameLoss loss) {
  constexpr const char* kNames[kFrameLossKinds] = {"none",    "timeout", "corrupt",    "geometry",
                                                   "binning", "version", "read_error", "other"};
  const auto i = static_cast<int>(loss);
  return i < kFrameLossKinds ? kNames[i] : "unknown";
}

/// A hardware sensor's link counters since its Start (ISensor::Health): what
/// went wrong below the frames, for metrics.json, the progress line and the
/// end-of-run summary. A simulated sensor's are all zero.
struct SensorHealth {
  std::uint64_t link_errors = 0;    ///< messages that failed framing, checksum, length or version
  std::uint64_t sequence_gaps = 0;  ///< device messages never received
  std::uint64_t duplicates = 0;     ///< device messages received twice
  std::uint64_t reordered = 0;      ///< device messages received after a later one
  std::uint64_t stale_frames = 0;   ///< answers to an earlier request, dropped
  std::uint64_t clock_steps = 0;    ///< device timestamps that stepped (interval from the host)
  /// Frames whose measured interval fell outside the bounds around the ticks'
  /// (the ticks' interval was used instead); catch_up_frames of them were short.
  std::uint64_t interval_fallbacks = 0;
  std::uint64_t catch_up_frames = 0;  ///< intervals under the bound: ticks run back to back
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
  /// Why the frame is not fresh (kNone when it is).
  FrameLoss loss = FrameLoss::kNone;
  /// A fresh frame whose pixels stayed on the device: the bridge board read
  /// it and computed its flow there, and sends the pixels with every Nth
  /// frame only (`board_flow`'s `frame_every`). Its time, exposure and
  /// attitude are this frame's; `image` still holds the last frame whose
  /// pixels came. Only a flow plugin whose TakesFramesOnDevice() is true may
  /// step on it (the framework refuses it to any other), and a frame log
  /// records it without pixels.
  bool image_on_device = false;
  /// A fresh frame with no usable texture (uniform, or under the sensor's
  /// contrast floor: a covered lens, a saturated chip, a bus that reads one
  /// value). The flow is computed but the scheduler hands the controller zero
  /// confidence, so an estimator holds its estimate rather than read zero motion.
  bool blind = false;
  /// Pinhole focal lengths of `image` along u and v, in its pixels (after any
  /// binning): f = (size / 2) / tan(fov / 2) per axis. NaN when the sensor does
  /// not know its optics. Flow plugins take the rotational field of a yaw from
  /// them (docs/frames.md); with NaN they assume square pixels.
  double focal_x_px = std::numeric_limits<double>::quiet_NaN();
  double focal_y_px = std::numeric_limits<double>::quiet_NaN();
  /// The sensor's attitude at this frame: its axes' orientation (set by
  /// ISensor::Capture from the pose, ideal and noise-free; NaN before a
  /// capture) and its body rates (set by the scheduler; NaN where not known).
  /// Flow plugins may take the turn between two frames as a linearisation point
  /// (what a gyro would give on the vehicle; TurnAboutOpticalAxis); their result
  /// still holds the whole flow, so noise in it would only move the point the
  /// solves are linearised about. The controller's attitude noise applies to its
  /// own attitude input, not to this.
  Attitude attitude = Attitude::Unknown();
  /// The pixel response before the 8-bit ADC, in ADC codes (clipped to its
  /// rails, not rounded), row-major like `image` (width x height floats).
  /// Empty unless the sensor was asked to keep it (`virtual_firefly`'s
  /// `keep_response`); flow reads it with `input: response`, which takes the
  /// ADC's quantisation out of the loop (a model-only experiment: a real chip
  /// has no such output, and frame logs hold the 8-bit image). `= {}` keeps
  /// brace-initialised frames that stop before it (`SensorFrame{t, image}`)
  /// free of -Wmissing-field-initializers.
  std::vector<float> response = {};
  /// The response as a view; empty when there is none.
  [[nodiscard]] ResponseView response_view() const {
    if (response.empty()) return {};
    return {response.data(), image.width(), image.height(), image.width()};
  }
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
  /// The sensor's body rates about its own axes (x_s, y_s, z_s: image up,
  /// image right, the optical axis; rad/s) over the frame pair, fitted to the
  /// per-pixel field by the rigid-motion model (docs/flow-algorithms.md,
  /// "Body rates from the flow field"), and their one-sigma uncertainty. NaN
  /// where the plugin does not fit them; an axis the fit holds at zero (a
  /// planar body turns about z_s only) is NaN too. With `imu: none` the
  /// scheduler takes the vehicle's attitude from them.
  Vec3 rate_radps = {std::numeric_limits<double>::quiet_NaN(),
                     std::numeric_limits<double>::quiet_NaN(),
                     std::numeric_limits<double>::quiet_NaN()};
  Vec3 rate_sigma_radps = rate_radps;
  /// The same fit's translation: the sensor's velocity over the distance of
  /// its fit's depth plane (V / d, 1/s; the sensor's axes; for the ground
  /// under a level sensor, V / height), and its one-sigma uncertainty. NaN
  /// where the plugin does not fit it.
  Vec3 translation_over_depth_per_s = rate_radps;
  Vec3 translation_sigma_per_s = rate_radps;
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

/// One sensor's flow at a tick, with where the sensor sits on the body.
struct SensorFlow {
  std::string_view name;  ///< its `sensors:` name; empty with the one-sensor form
  Pose mount;             ///< ISensor::Mount(): in the frame of the body's own camera
  FlowEstimate flow;
  /// Computed from a frame of this tick; false when held (a sensor slower
  /// than the loop between its frames, or a frame lost on its link).
  bool fresh = false;
};

/// What a controller sees each tick.
struct ControlInput {
  double time_s = 0;
  double period_s = 0;  ///< loop period
  FlowEstimate flow;
  Attitude attitude;
  /// The imu slot's accelerometer over the last period (IImu::SpecificForce):
  /// the specific force in body axes, m/s^2; NaN without one.
  Vec3 specific_force_body_mps2 = {std::numeric_limits<double>::quiet_NaN(),
                                   std::numeric_limits<double>::quiet_NaN(),
                                   std::numeric_limits<double>::quiet_NaN()};
  /// The plant's true state at the tick, for laws designed on perfect state
  /// information (the paper designs its K so; `rigid_hover` flies on it) and
  /// as ground truth. A flow-based controller reads `flow` and `attitude`
  /// only. All NaN where no state is known (`beeloop replay`: a frame log
  /// holds none).
  BodyState true_state;
  /// Every sensor's flow this tick, in the order of `sensors:`; the first is
  /// `flow`. One entry with the one-sensor form; empty where the caller has
  /// none to give (`beeloop replay`). Valid for the duration of the call.
  std::span<const SensorFlow> sensors;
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

/// The motion a plant models: the paper's planar body (X-Z plane, psi about
/// z_b) or a free rigid body. A controller may fly one or both
/// (IController::CheckPlant).
enum class PlantMotion { kPlanar, kSixDof };

[[nodiscard]] inline const char* ToString(PlantMotion motion) {
  return motion == PlantMotion::kPlanar ? "planar" : "6-DOF";
}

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
