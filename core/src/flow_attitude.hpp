#pragma once
/// The attitude a vehicle with no attitude sensor knows (`imu: none`): the
/// body rates the flow plugin fits to each frame pair (FlowEstimate::rate_radps),
/// integrated from the true attitude at the first tick (an initial
/// alignment), as a strapdown gyro's would be (docs/architecture.md, the
/// attitude source; docs/flow-algorithms.md, "Body rates from the flow field").

#include <cmath>
#include <cstdint>
#include <limits>
#include <stdexcept>

#include "beeloop/core/types.hpp"

namespace beeloop::detail {

/// The attitude at tick `k`, after its flow, from the one at tick k - 1
/// (`previous`; ignored at k = 0, where the true attitude is taken).
/// `flow.rate_radps` is in the sensor's axes; `body_to_sensor` turns body
/// axes into them (the mount). The rates of a pair with no information (zero
/// confidence: the first frame, a blind or lost frame) are not taken: the
/// last ones are held, and so are they over a pair the fit could not solve
/// (too few valid pixels). `pairs_without_rates` counts the pairs with
/// information that carried none before any did: at kPairsBeforeNoRates of
/// them the flow plugin is taken not to fit rates at all, and this throws.
inline constexpr int kPairsBeforeNoRates = 10;
inline Attitude IntegrateFlowRates(const Attitude& previous, std::int64_t k, double period_s,
                                   const BodyState& truth, const FlowEstimate& flow,
                                   const Quaternion& body_to_sensor, int* pairs_without_rates) {
  const bool planar = std::isfinite(truth.planar_psi_rad);
  Attitude known = k == 0 ? Attitude{truth.orientation, {}, truth.planar_psi_rad} : previous;
  const Vec3& r = flow.rate_radps;
  const bool has_rates = std::isfinite(r.x) || std::isfinite(r.y) || std::isfinite(r.z);
  if (flow.confidence > 0 && !has_rates && *pairs_without_rates >= 0 &&
      ++*pairs_without_rates >= kPairsBeforeNoRates) {
    throw std::runtime_error(
        "imu: none takes the vehicle's attitude from the body rates the flow plugin fits to its "
        "field, and this flow plugin gave none in its first frame pairs (lucas_kanade: set "
        "flow.rate_fit)");
  }
  if (flow.confidence > 0 && has_rates) {
    *pairs_without_rates = -1;  // it fits them: a later pair without is held over
    // An axis the fit holds at zero is zero (a planar fit solves z_s alone).
    const Vec3 sensor = {std::isfinite(r.x) ? r.x : 0.0, std::isfinite(r.y) ? r.y : 0.0,
                         std::isfinite(r.z) ? r.z : 0.0};
    known.angular_velocity_radps = body_to_sensor.Conjugate().Rotate(sensor);
  }
  if (k > 0) {
    // The pair's rates are the mean over the period just ended.
    const Vec3& w = known.angular_velocity_radps;
    if (planar) {
      known = Attitude::Planar(known.planar_psi_rad + w.z * period_s, w.z);
    } else {
      known.orientation =
          (known.orientation * Quaternion::FromRotationVector(w * period_s)).Normalized();
    }
  }
  if (planar) return Attitude::Planar(known.planar_psi_rad, known.angular_velocity_radps.z);
  known.planar_psi_rad = std::numeric_limits<double>::quiet_NaN();
  return known;
}

}  // namespace beeloop::detail
