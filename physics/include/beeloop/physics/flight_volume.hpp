#pragma once

#include <string_view>

#include "beeloop/physics/planar_state.hpp"

namespace beeloop::physics {

/// Outcome of CheckFlight, in order of precedence.
enum class FlightStatus {
  kInside,      ///< within the volume, all values finite
  kHitGround,   ///< z below z_min_m (the ground)
  kLeftVolume,  ///< X outside [x_min_m, x_max_m] or z above z_max_m
  kDiverged,    ///< a state value is NaN or infinite
};

/// "inside", "hit_ground", "left_volume", "diverged".
[[nodiscard]] std::string_view ToString(FlightStatus status);

/// Box in the world X-Z plane that a run must stay in [m].
struct FlightVolume {
  double x_min_m = -10.0;
  double x_max_m = 10.0;
  double z_min_m = 0.0;  ///< the ground
  double z_max_m = 10.0;

  /// Throws std::invalid_argument unless all bounds are finite and min < max.
  void Validate() const;
};

/// Classifies the state: kDiverged first (any NaN/inf), then kHitGround, then kLeftVolume.
/// Never throws for any state.
[[nodiscard]] FlightStatus CheckFlight(const FlightVolume& volume, const PlanarState& state);

}  // namespace beeloop::physics
