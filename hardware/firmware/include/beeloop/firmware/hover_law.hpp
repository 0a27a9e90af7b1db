#pragma once
/// The paper's hover law on the bridge board (Fig. 8): the flow-based state
/// estimate and the state feedback u = u_hover - K x with the actuator
/// limits, in single precision for the Cortex-M4F's FPU. The host designs K
/// (pole placement or LQR on the hover linearisation, beeloop::control) and
/// sends it with the limits and the flow gains (kSetControl); each tick it
/// sends the flow and the attitude (kControlStep) and the board answers with
/// the command (kCommand). State order: [x, x', y, y', psi, psi'] in body
/// axes, as control::HoverState.
///
/// The arithmetic is the host's FlowStateEstimator and HoverController term
/// for term, in float; built with -ffp-contract=off on both sides so that the
/// host-compiled core and the ARM binary give the same bits.
///
/// Portable and freestanding (no exceptions, no heap).

#include <cstddef>
#include <cstdint>

namespace beeloop::firmware {

/// kSetControl payload, 80 bytes of little-endian IEEE-754 singles.
struct HoverLawConfig {
  static constexpr std::size_t kBytes = 80;
  float k[2][6] = {};        ///< K: rows thrust and torque, columns the state
  float thrust_hover_N = 0;  ///< u_hover's thrust: m g
  float thrust_min_N = 0;    ///< the limits the command is clamped to
  float thrust_max_N = 0;
  float torque_max_Nm = 0;    ///< |tau| <= this
  float gain_u_px_per_m = 0;  ///< flow u per m/s along y_b (px/s per m/s), non-zero
  float gain_v_px_per_m = 0;  ///< flow v per m/s along x_b, non-zero
  std::uint32_t reserved[2] = {0, 0};
};

/// Why a HoverLawConfig is refused (kOk: accepted).
enum class HoverLawStatus : std::uint8_t {
  kOk = 0,
  kNotFinite,  ///< a value is NaN or infinite
  kGain,       ///< a flow gain is zero
  kLimits,     ///< thrust_min > thrust_max, or torque_max <= 0
};
[[nodiscard]] const char* ToString(HoverLawStatus status);
[[nodiscard]] HoverLawStatus ValidateHoverLaw(const HoverLawConfig& config);

/// HoverLawInput::flags.
/// No information in this tick's flow (a blind or textureless frame, or none
/// yet): hold the velocity estimate, integrate the position, take the attitude.
inline constexpr std::uint8_t kControlHold = 1;

/// kControlStep payload, 32 bytes.
struct HoverLawInput {
  static constexpr std::size_t kBytes = 32;
  std::uint8_t flags = 0;
  float period_s = 0;         ///< the tick's period, > 0
  float flow_u_px_per_s = 0;  ///< the flow vector (image u right, v down)
  float flow_v_px_per_s = 0;
  float rotation_u_px_per_rad = 0;  ///< the flow per rad/s of psi' to take out (0: none)
  float rotation_v_px_per_rad = 0;
  float psi_rad = 0;  ///< the attitude source's yaw and yaw rate
  float psidot_radps = 0;
};

/// kCommand's content.
struct HoverLawOutput {
  float thrust_N = 0;
  float torque_Nm = 0;
  float estimate[6] = {};
  bool thrust_saturated = false;
  bool torque_saturated = false;
};

class HoverLaw {
 public:
  /// Takes a validated configuration and zeroes the estimate.
  void Configure(const HoverLawConfig& config);
  [[nodiscard]] bool configured() const { return configured_; }
  /// One tick: the estimate from the flow and attitude, then the command.
  HoverLawOutput Step(const HoverLawInput& input);

 private:
  HoverLawConfig config_{};
  float estimate_[6] = {};
  bool configured_ = false;
};

void EncodeHoverLawConfig(const HoverLawConfig& in, std::uint8_t* out);
[[nodiscard]] bool DecodeHoverLawConfig(const std::uint8_t* p, std::size_t n, HoverLawConfig* out);
void EncodeHoverLawInput(const HoverLawInput& in, std::uint8_t* out);
[[nodiscard]] bool DecodeHoverLawInput(const std::uint8_t* p, std::size_t n, HoverLawInput* out);

}  // namespace beeloop::firmware
