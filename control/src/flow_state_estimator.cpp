#include "beeloop/control/flow_state_estimator.hpp"

#include <cmath>
#include <sstream>
#include <stdexcept>

namespace beeloop::control {
namespace {

/// `what` is "FIELD: expected ...": FIELD goes into the error for the caller.
void Require(bool ok, const char* what, double found) {
  if (!ok) {
    std::ostringstream message;
    message << "FlowStateEstimatorConfig." << what << ", found " << found;
    const std::string text(what);
    throw InvalidConfigField(text.substr(0, text.find(':')), message.str());
  }
}

}  // namespace

// Box-Muller on the 53-bit uniforms of mt19937_64: unlike std::normal_distribution, whose
// algorithm differs between standard libraries, the sequence is the same everywhere.
double StandardNormal(std::mt19937_64& rng) {
  constexpr double kTwoPi = 6.283185307179586476925286766559;
  const double u1 = (static_cast<double>(rng() >> 11) + 1.0) * 0x1.0p-53;  // (0, 1]
  const double u2 = static_cast<double>(rng() >> 11) * 0x1.0p-53;          // [0, 1)
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(kTwoPi * u2);
}

void FlowStateEstimatorConfig::Validate() const {
  Require(std::isfinite(gain_v_px_per_m) && gain_v_px_per_m != 0.0,
          "gain_v_px_per_m: expected a finite non-zero gain", gain_v_px_per_m);
  Require(std::isfinite(gain_u_px_per_m) && gain_u_px_per_m != 0.0,
          "gain_u_px_per_m: expected a finite non-zero gain", gain_u_px_per_m);
  Require(std::isfinite(attitude_noise_std_rad) && attitude_noise_std_rad >= 0.0,
          "attitude_noise_std_rad: expected a finite value >= 0", attitude_noise_std_rad);
  Require(std::isfinite(attitude_rate_noise_std_radps) && attitude_rate_noise_std_radps >= 0.0,
          "attitude_rate_noise_std_radps: expected a finite value >= 0",
          attitude_rate_noise_std_radps);
  Require(std::isfinite(rotation_u_px_per_rad), "rotation_u_px_per_rad: expected a finite value",
          rotation_u_px_per_rad);
  Require(std::isfinite(rotation_v_px_per_rad), "rotation_v_px_per_rad: expected a finite value",
          rotation_v_px_per_rad);
  Require(std::isfinite(attitude_bias_rad), "attitude_bias_rad: expected a finite value",
          attitude_bias_rad);
  Require(std::isfinite(attitude_rate_bias_radps),
          "attitude_rate_bias_radps: expected a finite value", attitude_rate_bias_radps);
}

FlowStateEstimator::FlowStateEstimator(const FlowStateEstimatorConfig& config)
    : config_(config), rng_(config.seed) {
  config_.Validate();
}

void FlowStateEstimator::Reset() {
  rng_.seed(config_.seed);
  estimate_.setZero();
}

HoverState FlowStateEstimator::Update(double flow_u_px_per_s, double flow_v_px_per_s,
                                      double period_s, double psi_rad, double psidot_radps) {
  return Advance(flow_u_px_per_s, flow_v_px_per_s, config_.rotation_u_px_per_rad,
                 config_.rotation_v_px_per_rad, period_s, psi_rad, psidot_radps);
}

HoverState FlowStateEstimator::UpdateDerotated(double flow_u_px_per_s, double flow_v_px_per_s,
                                               double rotation_u_px_per_rad,
                                               double rotation_v_px_per_rad, double period_s,
                                               double psi_rad, double psidot_radps) {
  if (!std::isfinite(rotation_u_px_per_rad) || !std::isfinite(rotation_v_px_per_rad)) {
    std::ostringstream message;
    message << "FlowStateEstimator::UpdateDerotated: expected a finite rotational response, found ("
            << rotation_u_px_per_rad << ", " << rotation_v_px_per_rad << ")";
    throw std::invalid_argument(message.str());
  }
  return Advance(flow_u_px_per_s, flow_v_px_per_s, rotation_u_px_per_rad, rotation_v_px_per_rad,
                 period_s, psi_rad, psidot_radps);
}

void FlowStateEstimator::UpdateAttitude(double period_s, double psi_rad, double psidot_radps) {
  if (!std::isfinite(period_s) || period_s <= 0.0) {
    std::ostringstream message;
    message << "FlowStateEstimator: expected a finite period_s > 0, found " << period_s;
    throw std::invalid_argument(message.str());
  }
  // Draw both samples every update (even with zero std) so the sequence depends only on the
  // seed and the number of updates.
  const double n_psi = StandardNormal(rng_);
  const double n_rate = StandardNormal(rng_);
  estimate_(kPsi) = psi_rad + config_.attitude_bias_rad + config_.attitude_noise_std_rad * n_psi;
  estimate_(kPsiDot) = psidot_radps + config_.attitude_rate_bias_radps +
                       config_.attitude_rate_noise_std_radps * n_rate;
}

HoverState FlowStateEstimator::Advance(double flow_u_px_per_s, double flow_v_px_per_s,
                                       double rotation_u_px_per_rad, double rotation_v_px_per_rad,
                                       double period_s, double psi_rad, double psidot_radps) {
  UpdateAttitude(period_s, psi_rad, psidot_radps);
  // Remove the flow that the measured yaw rate alone produces (zero gains: the paper's
  // estimator, which uses the flow as it is).
  const double u = flow_u_px_per_s - rotation_u_px_per_rad * estimate_(kPsiDot);
  const double v = flow_v_px_per_s - rotation_v_px_per_rad * estimate_(kPsiDot);
  estimate_(kXDot) = v / config_.gain_v_px_per_m;
  estimate_(kYDot) = u / config_.gain_u_px_per_m;
  estimate_(kX) += estimate_(kXDot) * period_s;
  estimate_(kY) += estimate_(kYDot) * period_s;
  return estimate_;
}

HoverState FlowStateEstimator::Hold(double period_s, double psi_rad, double psidot_radps) {
  UpdateAttitude(period_s, psi_rad, psidot_radps);
  estimate_(kX) += estimate_(kXDot) * period_s;
  estimate_(kY) += estimate_(kYDot) * period_s;
  return estimate_;
}

}  // namespace beeloop::control
