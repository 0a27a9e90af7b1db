#pragma once
/// A sensor's place on the body as two parameters, for sensor plugins to join
/// to their own (beeloop::JoinParams) and return from ISensor::DoMount; the
/// bundled `virtual_firefly` and `centeye_firefly` do.

#include <cmath>

#include "beeloop/core/parameters.hpp"
#include "beeloop/core/plugin_abi.hpp"
#include "beeloop/core/types.hpp"

namespace beeloop {

inline constexpr ParamSpec kSensorMountParams[] = {
    {"mount_position_mm", ParamType::kDoubleList, "mm", "[0, 0, 0]", -1000, 1000, nullptr,
     "Where the sensor sits, along x_b (the lift axis), y_b and z_b from the body centre"},
    {"mount_rpy_deg", ParamType::kDoubleList, "deg", "[0, 0, 0]", -360, 360, nullptr,
     "How it is turned from the body's own camera (looking along z_b, image up x_b): roll, "
     "pitch, yaw about x_b, y_b, z_b, yaw first (docs/frames.md); [0, -90, 0] looks down"},
};

/// The mount the two parameters give: a pose in the body camera's frame.
/// Throws ParameterError unless each list holds 3 numbers.
[[nodiscard]] inline Pose ReadSensorMount(const ParameterSet& p) {
  constexpr double kRadPerDeg = 3.14159265358979323846 / 180;
  const Vec3 rpy = p.GetVec3("mount_rpy_deg");
  Pose mount{1e-3 * p.GetVec3("mount_position_mm"), Quaternion{}};
  if (rpy != Vec3{}) {
    mount.orientation =
        Quaternion::FromRollPitchYaw(rpy.x * kRadPerDeg, rpy.y * kRadPerDeg, rpy.z * kRadPerDeg);
  }
  return mount;
}

}  // namespace beeloop
