#pragma once
/// Optical flow on the bridge board: Srinivasan's Image Interpolation and
/// Lucas-Kanade in integer arithmetic (32- and 64-bit adds, multiplies,
/// shifts and divides: what a Cortex-M0 runs, in software where it lacks the
/// instruction), one flow vector per frame pair as the host's flow plugins give.
///
/// Q formats (docs/hardware.md, "Flow on the board"):
///   - flow and rotational response: Q16.16 signed (int32), px per frame and
///     px per rad; a result beyond +-32767 px saturates;
///   - confidence: Q0.16 unsigned (uint16), 65535 for 1;
///   - min_eigenvalue and focal_ratio (the host's doubles): Q16.16 unsigned.
///
/// Both algorithms keep their sums exact (integers), so the flow's only
/// rounding is in the final divisions, to 2^-16 px; II's rotational response
/// shortens each of its two products to 31 bits first (a relative error under
/// 2^-30 of each). The test against the host's float plugins bounds what that
/// and the different summation order cost.
///
/// Portable and freestanding (no exceptions, no heap, no floating point).

#include <cstddef>
#include <cstdint>

namespace beeloop::firmware {

/// Which flow the board computes (FlowConfig::algorithm).
enum class FlowAlgorithmId : std::uint8_t {
  kNone = 0,
  /// One-shot Image Interpolation: the host's `image_interpolation` with
  /// iterations 1 and no turn prior (its defaults).
  kImageInterpolation = 1,
  /// Dense Lucas-Kanade on one level, one solve, averaged: the host's
  /// `lucas_kanade` with pyramid_levels 1, iterations 1, no prefilter and no
  /// turn prior.
  kLucasKanade = 2,
};
[[nodiscard]] const char* ToString(FlowAlgorithmId id);

inline constexpr std::uint32_t kQ16One = 1u << 16;
/// The largest frame the flow takes: the whole chip, 128 x 256 pixels.
inline constexpr std::uint32_t kMaxFlowPixels = 128 * 256;

/// The flow's parameters, as the kSetFlow message carries them.
struct FlowConfig {
  FlowAlgorithmId algorithm = FlowAlgorithmId::kNone;
  std::uint8_t shift_px = 1;   ///< II: the reference shift s, 1..4
  std::uint8_t border_px = 0;  ///< II: extra border beyond s, px
  std::uint8_t window_px = 5;  ///< LK: side of the summation window, odd, 3..15
  /// II: smaller eigenvalue of the per-pixel normal matrix, (levels/px)^2;
  /// LK: that of the window-mean structure tensor. Q16.16.
  std::uint32_t min_eigenvalue_q16 = kQ16One / 20;
  /// focal_x / focal_y of the frames (the rotational field's shape), Q16.16, > 0.
  std::uint32_t focal_ratio_q16 = kQ16One;
};

/// Why a FlowConfig is refused (kOk: accepted).
enum class FlowConfigStatus : std::uint8_t {
  kOk = 0,
  kUnknownAlgorithm,
  kShift,          ///< shift_px outside 1..4
  kWindow,         ///< window_px even or outside 3..15
  kEigenvalue,     ///< min_eigenvalue_q16 is 0
  kFocalRatio,     ///< focal_ratio_q16 outside 1/16 .. 16
  kFrameTooSmall,  ///< the frame has no pixel inside the algorithm's border
  kFrameSize,      ///< the two frames differ in size, or exceed kMaxFlowPixels
  kScratch,        ///< the scratch memory is too small for the frame's width
};
[[nodiscard]] const char* ToString(FlowConfigStatus status);
[[nodiscard]] FlowConfigStatus ValidateFlowConfig(const FlowConfig& config);

/// One flow vector for the frame pair (the host's flow::FlowResult, in Q formats).
struct FixedFlowResult {
  std::int32_t dx_q16 = 0;  ///< mean displacement along u (right), px per frame
  std::int32_t dy_q16 = 0;  ///< along v (down)
  std::uint16_t confidence_q16 = 0;
  std::uint32_t valid_pixels = 0;
  /// The result per radian the camera turns about its optical axis (px per
  /// rad), valid when rotation_known.
  std::int32_t rotation_dx_q16 = 0;
  std::int32_t rotation_dy_q16 = 0;
  bool rotation_known = false;
};

/// An 8-bit frame in memory the caller owns.
struct GrayView {
  const std::uint8_t* data = nullptr;
  std::uint16_t width = 0;
  std::uint16_t height = 0;
  std::uint32_t stride = 0;  ///< bytes from one row to the next
  [[nodiscard]] const std::uint8_t* row(int y) const {
    return data + static_cast<std::ptrdiff_t>(y) * stride;
  }
};

/// 32-bit words of scratch the flow needs for frames `width` pixels wide
/// (II none; LK five running column sums).
[[nodiscard]] constexpr std::size_t FlowScratchWords(FlowAlgorithmId id, std::size_t width) {
  return id == FlowAlgorithmId::kLucasKanade ? 5 * width : 0;
}

/// The flow from `previous` to `current` (same size). Returns kOk with the
/// result (zero flow, zero confidence for a textureless pair, as the host's),
/// or why the pair could not be taken. `scratch` holds FlowScratchWords words.
[[nodiscard]] FlowConfigStatus ComputeFixedFlow(const FlowConfig& config, GrayView previous,
                                                GrayView current, std::int32_t* scratch,
                                                std::size_t scratch_words, FixedFlowResult* out);

/// The integer pieces, exposed for their tests.
namespace fixed {
/// round(num * mult / den * 2^16), saturated to int32; den > 0, 1 <= mult <= 2^10.
/// Within one unit of the last place for any num; exact unless den is longer
/// than 46 - bit_length(mult) bits, when den and num are shortened alike.
[[nodiscard]] std::int32_t DivQ16(std::int64_t num, std::uint32_t mult, std::int64_t den);
/// floor(sqrt(v)).
[[nodiscard]] std::uint64_t Isqrt(std::uint64_t v);
}  // namespace fixed

}  // namespace beeloop::firmware
