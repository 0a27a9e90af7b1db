#include "beeloop/firmware/hover_law.hpp"

#include "beeloop/firmware/protocol.hpp"

namespace beeloop::firmware {
namespace {

constexpr int kX = 0, kXDot = 1, kY = 2, kYDot = 3, kPsi = 4, kPsiDot = 5;

bool Finite(float v) { return v == v && v - v == 0.0F; }  // not NaN, not infinite

}  // namespace

const char* ToString(HoverLawStatus status) {
  switch (status) {
    case HoverLawStatus::kOk:
      return "ok";
    case HoverLawStatus::kNotFinite:
      return "a value of the hover law is not finite";
    case HoverLawStatus::kGain:
      return "a flow gain is zero";
    case HoverLawStatus::kLimits:
      return "thrust_min above thrust_max, or torque_max not above 0";
  }
  return "unknown";
}

HoverLawStatus ValidateHoverLaw(const HoverLawConfig& c) {
  const float scalars[] = {c.thrust_hover_N, c.thrust_min_N,    c.thrust_max_N,
                           c.torque_max_Nm,  c.gain_u_px_per_m, c.gain_v_px_per_m};
  for (const float v : scalars) {
    if (!Finite(v)) return HoverLawStatus::kNotFinite;
  }
  for (const auto& row : c.k) {
    for (const float v : row) {
      if (!Finite(v)) return HoverLawStatus::kNotFinite;
    }
  }
  if (c.gain_u_px_per_m == 0 || c.gain_v_px_per_m == 0) return HoverLawStatus::kGain;
  if (c.thrust_min_N > c.thrust_max_N || !(c.torque_max_Nm > 0)) return HoverLawStatus::kLimits;
  return HoverLawStatus::kOk;
}

void HoverLaw::Configure(const HoverLawConfig& config) {
  config_ = config;
  for (float& e : estimate_) e = 0;
  configured_ = true;
}

// control::FlowStateEstimator::Advance / Hold, then HoverController::Compute.
HoverLawOutput HoverLaw::Step(const HoverLawInput& in) {
  estimate_[kPsi] = in.psi_rad;
  estimate_[kPsiDot] = in.psidot_radps;
  if ((in.flags & kControlHold) == 0) {
    // The flow that the measured yaw rate alone produces, taken out.
    const float u = in.flow_u_px_per_s - in.rotation_u_px_per_rad * estimate_[kPsiDot];
    const float v = in.flow_v_px_per_s - in.rotation_v_px_per_rad * estimate_[kPsiDot];
    estimate_[kXDot] = v / config_.gain_v_px_per_m;
    estimate_[kYDot] = u / config_.gain_u_px_per_m;
  }
  estimate_[kX] += estimate_[kXDot] * in.period_s;
  estimate_[kY] += estimate_[kYDot] * in.period_s;
  HoverLawOutput out;
  float thrust = config_.thrust_hover_N;
  float torque = 0;
  for (int j = 0; j < 6; ++j) {
    thrust -= config_.k[0][j] * estimate_[j];
    torque -= config_.k[1][j] * estimate_[j];
    out.estimate[j] = estimate_[j];
  }
  // Clamped as std::clamp would: NaN passes through, unsaturated.
  out.thrust_N = thrust < config_.thrust_min_N   ? config_.thrust_min_N
                 : thrust > config_.thrust_max_N ? config_.thrust_max_N
                                                 : thrust;
  out.torque_Nm = torque < -config_.torque_max_Nm  ? -config_.torque_max_Nm
                  : torque > config_.torque_max_Nm ? config_.torque_max_Nm
                                                   : torque;
  out.thrust_saturated = out.thrust_N != thrust && thrust == thrust;
  out.torque_saturated = out.torque_Nm != torque && torque == torque;
  return out;
}

void EncodeHoverLawConfig(const HoverLawConfig& in, std::uint8_t* out) {
  std::uint8_t* p = out;
  for (const auto& row : in.k) {
    for (const float v : row) {
      PutF32(p, v);
      p += 4;
    }
  }
  const float scalars[] = {in.thrust_hover_N, in.thrust_min_N,    in.thrust_max_N,
                           in.torque_max_Nm,  in.gain_u_px_per_m, in.gain_v_px_per_m};
  for (const float v : scalars) {
    PutF32(p, v);
    p += 4;
  }
  PutU32(p, in.reserved[0]);
  PutU32(p + 4, in.reserved[1]);
}

bool DecodeHoverLawConfig(const std::uint8_t* p, std::size_t n, HoverLawConfig* out) {
  if (n != HoverLawConfig::kBytes) return false;
  for (auto& row : out->k) {
    for (float& v : row) {
      v = GetF32(p);
      p += 4;
    }
  }
  float* scalars[] = {&out->thrust_hover_N, &out->thrust_min_N,    &out->thrust_max_N,
                      &out->torque_max_Nm,  &out->gain_u_px_per_m, &out->gain_v_px_per_m};
  for (float* v : scalars) {
    *v = GetF32(p);
    p += 4;
  }
  out->reserved[0] = GetU32(p);
  out->reserved[1] = GetU32(p + 4);
  return true;
}

void EncodeHoverLawInput(const HoverLawInput& in, std::uint8_t* out) {
  out[0] = in.flags;
  out[1] = out[2] = out[3] = 0;
  const float values[] = {in.period_s,
                          in.flow_u_px_per_s,
                          in.flow_v_px_per_s,
                          in.rotation_u_px_per_rad,
                          in.rotation_v_px_per_rad,
                          in.psi_rad,
                          in.psidot_radps};
  for (int i = 0; i < 7; ++i) PutF32(out + 4 + 4 * i, values[i]);
}

bool DecodeHoverLawInput(const std::uint8_t* p, std::size_t n, HoverLawInput* out) {
  if (n != HoverLawInput::kBytes) return false;
  out->flags = p[0];
  float* values[] = {&out->period_s,
                     &out->flow_u_px_per_s,
                     &out->flow_v_px_per_s,
                     &out->rotation_u_px_per_rad,
                     &out->rotation_v_px_per_rad,
                     &out->psi_rad,
                     &out->psidot_radps};
  for (int i = 0; i < 7; ++i) *values[i] = GetF32(p + 4 + 4 * i);
  return Finite(out->period_s) && out->period_s > 0;
}

}  // namespace beeloop::firmware
