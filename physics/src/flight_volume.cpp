#include "beeloop/physics/flight_volume.hpp"

#include <cmath>
#include <sstream>
#include <stdexcept>

namespace beeloop::physics {

std::string_view ToString(FlightStatus status) {
  switch (status) {
    case FlightStatus::kInside:
      return "inside";
    case FlightStatus::kHitGround:
      return "hit_ground";
    case FlightStatus::kLeftVolume:
      return "left_volume";
    case FlightStatus::kDiverged:
      return "diverged";
  }
  return "unknown";
}

void FlightVolume::Validate() const {
  const auto check = [](const char* axis, double lo, double hi) {
    if (!std::isfinite(lo) || !std::isfinite(hi) || !(lo < hi)) {
      std::ostringstream message;
      message << "FlightVolume: expected finite " << axis << "_min_m < " << axis
              << "_max_m, found [" << lo << ", " << hi << "]";
      throw std::invalid_argument(message.str());
    }
  };
  check("x", x_min_m, x_max_m);
  check("z", z_min_m, z_max_m);
}

FlightStatus CheckFlight(const FlightVolume& volume, const PlanarState& state) {
  if (!state.IsFinite()) return FlightStatus::kDiverged;
  if (state.z_world_m < volume.z_min_m) return FlightStatus::kHitGround;
  if (state.x_world_m < volume.x_min_m || state.x_world_m > volume.x_max_m ||
      state.z_world_m > volume.z_max_m) {
    return FlightStatus::kLeftVolume;
  }
  return FlightStatus::kInside;
}

}  // namespace beeloop::physics
