#pragma once
#include "beeloop/core/component.hpp"
#include "beeloop/core/environment.hpp"

namespace beeloop {

/// A vision sensor: simulated (renders through the environment and models the
/// chip) or hardware (shows the rendered world on a display and reads the real
/// chip). Both fill the same slot; hardware declares requires_real_time.
class ISensor : public Component {
 public:
  static constexpr const char* kSlot = "sensor";

  /// Take one frame at time_s from a sensor at `pose`. The frame's image is an
  /// 8-bit intensity image; `frame` is reused across calls to avoid allocation.
  /// Before DoCapture the framework sets exposure_time_s to NaN, fresh to
  /// true, loss to kNone and blind to false; a hardware sensor sets the
  /// exposure time from its device's clock, and marks a tick whose frame was
  /// lost with fresh = false and the loss's kind (keeping the last good
  /// image), or throws to end the run. A lost frame without a kind is kOther.
  void Capture(double time_s, const Pose& pose, IEnvironment& environment, SensorFrame* frame);

  /// The camera this sensor sees the world through (valid once configured).
  [[nodiscard]] CameraSpec Camera() const { return DoCamera(); }

  /// Where the sensor sits on the body, as a pose in the frame of the body's
  /// own camera (IPlant::SensorPose: at the body centre with the body's axes):
  /// the scheduler captures at Compose(plant.SensorPose(), Mount()). The
  /// default is identity, the paper's sensor along z_b at the centre; the
  /// bundled sensors read it from `mount_position_mm` and `mount_rpy_deg`.
  [[nodiscard]] Pose Mount() const { return DoMount(); }

  /// The sensor's link counters since its Start (all zero for a simulated
  /// sensor): the run reports them in metrics.json and on its progress line.
  [[nodiscard]] SensorHealth Health() const { return DoHealth(); }

  /// The pose a sensor at `mount` captures from on a body whose own camera is at
  /// `body_camera`: Compose(body_camera, mount), and `body_camera` itself, bit for
  /// bit, for the identity mount (so that a planar pose stays planar).
  [[nodiscard]] static Pose Mounted(const Pose& body_camera, const Pose& mount) {
    if (mount.position_world_m == Vec3{} && mount.orientation == Quaternion{}) return body_camera;
    return Compose(body_camera, mount);
  }

 private:
  virtual Pose DoMount() const { return {{}, Quaternion{}}; }
  virtual SensorHealth DoHealth() const { return {}; }
  virtual void DoCapture(double time_s, const Pose& pose, IEnvironment& environment,
                         SensorFrame* frame) = 0;
  virtual CameraSpec DoCamera() const = 0;
};

}  // namespace beeloop
