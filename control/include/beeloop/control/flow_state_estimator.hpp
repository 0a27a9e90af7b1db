#pragma once

#include <cstdint>
#include <random>

#include "beeloop/control/linearization.hpp"
#include "beeloop/core/invalid_config_field.hpp"

namespace beeloop::control {

/// Configuration of FlowStateEstimator (paper Fig. 8).
struct FlowStateEstimatorConfig {
  /// Signed flow gain along image v (rows, down) [px/s per m/s along x_b]: the flow_v measured
  /// while panning at +1 m/s along x_b (up at hover). Positive for the frames of docs/frames.md.
  double gain_v_px_per_m = 1.0;
  /// Signed flow gain along image u (columns, right) [px/s per m/s along y_b]: the flow_u
  /// measured while panning at +1 m/s along y_b. Negative for the frames of docs/frames.md.
  double gain_u_px_per_m = -1.0;
  /// Flow along u produced by yaw alone [px/s per rad/s]: measured by rotating the sensor
  /// about its optical axis. The estimator subtracts rotation_u * psidot_measured before
  /// dividing by the gain. The mean rotational flow is zero only when the texture the flow
  /// algorithm weights is centred in the image; 0 (default) is the paper's estimator.
  double rotation_u_px_per_rad = 0.0;
  /// Same along v [px/s per rad/s].
  double rotation_v_px_per_rad = 0.0;
  /// Standard deviation of zero-mean Gaussian noise added to psi [rad] (0: ideal sensor).
  double attitude_noise_std_rad = 0.0;
  /// Standard deviation of zero-mean Gaussian noise added to psidot [rad/s].
  double attitude_rate_noise_std_radps = 0.0;
  /// Constant bias added to psi [rad].
  double attitude_bias_rad = 0.0;
  /// Constant bias added to psidot [rad/s].
  double attitude_rate_bias_radps = 0.0;
  /// Seed of the std::mt19937_64 that draws the attitude noise.
  std::uint64_t seed = 0;

  /// Throws InvalidConfigField if a gain is zero or not finite, or a noise std is negative.
  void Validate() const;
};

/// Builds the hover-state estimate x_hat = [x, xdot, y, ydot, psi, psidot] from optical flow
/// and an attitude source: xdot_b = flow_v / G_v, ydot_b = flow_u / G_u; x, y integrate them
/// over the loop period (forward Euler: the position is advanced with the newest velocity);
/// the flow is first de-rotated by the rotation gains and the measured psidot (if nonzero);
/// psi and psidot come from the attitude source, optionally with seeded noise and bias.
/// A standard normal sample: Box-Muller on two 53-bit uniforms of `rng`, the
/// same sequence with every standard library. FlowStateEstimator draws its
/// attitude noise so, two samples an update (psi, then psi').
[[nodiscard]] double StandardNormal(std::mt19937_64& rng);

class FlowStateEstimator final {
 public:
  explicit FlowStateEstimator(const FlowStateEstimatorConfig& config = {});

  /// One loop update. flow_u/flow_v along image u (right) and v (down) [px/s]; period_s the
  /// time since the previous update [s] (> 0); psi_rad / psidot_radps the true attitude handed
  /// to the attitude model. Throws std::invalid_argument for a non-positive or non-finite period.
  HoverState Update(double flow_u_px_per_s, double flow_v_px_per_s, double period_s, double psi_rad,
                    double psidot_radps);

  /// As Update, but de-rotates per pixel: with this frame's rotational response
  /// (rotation_u, rotation_v) [px/s per rad/s], the flow the algorithm reads on
  /// this frame's own pixels per rad/s of yaw (FlowEstimate), in place of the
  /// configured rotation gains. flow - psidot_measured * response is the mean of
  /// the per-pixel flow after subtracting each pixel's rotational field.
  HoverState UpdateDerotated(double flow_u_px_per_s, double flow_v_px_per_s,
                             double rotation_u_px_per_rad, double rotation_v_px_per_rad,
                             double period_s, double psi_rad, double psidot_radps);

  /// One loop update without a flow measurement (a blind frame, zero
  /// confidence): the velocities are held at their last estimate, the
  /// positions advance with them, and the attitude is updated (its noise is
  /// drawn as by Update, so the sequence still depends only on the seed and the
  /// number of updates). Throws as Update.
  HoverState Hold(double period_s, double psi_rad, double psidot_radps);
  /// Latest estimate (zero before the first Update).
  [[nodiscard]] const HoverState& estimate() const { return estimate_; }
  /// Zeroes the integrated positions and restarts the noise sequence from the seed.
  void Reset();
  [[nodiscard]] const FlowStateEstimatorConfig& config() const { return config_; }

 private:
  HoverState Advance(double flow_u_px_per_s, double flow_v_px_per_s, double rotation_u_px_per_rad,
                     double rotation_v_px_per_rad, double period_s, double psi_rad,
                     double psidot_radps);

  /// Checks the period and sets psi and psidot from the attitude model.
  void UpdateAttitude(double period_s, double psi_rad, double psidot_radps);

  FlowStateEstimatorConfig config_;
  std::mt19937_64 rng_;
  HoverState estimate_ = HoverState::Zero();
};

}  // namespace beeloop::control
