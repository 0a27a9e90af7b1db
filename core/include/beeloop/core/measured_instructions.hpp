#pragma once
/// Instructions the bridge board's ARM binary executes for each flow and each
/// hover-law step, counted under QEMU's -icount (benchmarks/board_instructions.py,
/// docs/data/board_instructions.csv; docs/cost-models.md, "Measured
/// instructions"). The cost model prices computation by these: a plugin's
/// counted operations times the measured instructions per operation of the
/// same code, times cycles per instruction (McuEnergyModel::ForCode).
/// `measured_instructions_test` holds this table to the CSV, and `flow_test`
/// its operations to the flow library's own counts.

#include <cmath>
#include <span>

namespace beeloop {

/// Code whose instructions were counted on the ARM binary.
enum class MeasuredCode {
  kImageInterpolation,  ///< image_interpolation (one shot, shift 1)
  kLucasKanade,         ///< lucas_kanade with one level and one solve
  kHoverLaw,            ///< the planar hover law's step (estimator, K, limits)
};

/// One measured frame size: a square frame of `pixels`, the instructions one
/// flow took, and the operations the host plugin counts for the same work.
struct InstructionMeasurement {
  double pixels;
  double instructions;
  double operations;
};

/// docs/data/board_instructions.csv, 32, 64 and 128 px square (the counts to
/// 40 instructions, the board timer's tick).
inline constexpr InstructionMeasurement kImageInterpolationMeasured[] = {
    {1024, 63480, 11880}, {4096, 254240, 50312}, {16384, 1022720, 207048}};
inline constexpr InstructionMeasurement kLucasKanadeMeasured[] = {
    {1024, 639600, 86016}, {4096, 3125480, 344064}, {16384, 13462280, 1376256}};
/// The hover law's step: the mean of the six cases' 240-280 instructions,
/// and the 80 operations hover_controller counts for it.
inline constexpr InstructionMeasurement kHoverLawMeasured[] = {
    {1, (280 + 280 + 240 + 240 + 240 + 260) / 6.0, 80}};
inline constexpr double kHoverLawInstructionsPerStep = kHoverLawMeasured[0].instructions;
/// The hover law's instructions per counted operation (the step's 80).
inline constexpr double kHoverLawInstructionsPerOperation =
    kHoverLawMeasured[0].instructions / kHoverLawMeasured[0].operations;

[[nodiscard]] inline std::span<const InstructionMeasurement> MeasuredInstructionTable(
    MeasuredCode code) {
  switch (code) {
    case MeasuredCode::kImageInterpolation:
      return kImageInterpolationMeasured;
    case MeasuredCode::kLucasKanade:
      return kLucasKanadeMeasured;
    case MeasuredCode::kHoverLaw:
      break;
  }
  return kHoverLawMeasured;
}

namespace internal {
/// `value(m)` at `pixels`, linear in log pixels between the measured sizes
/// and held beyond them.
template <typename Value>
double InterpolateInLogPixels(std::span<const InstructionMeasurement> ms, double pixels,
                              Value value) {
  if (ms.size() == 1 || pixels <= ms.front().pixels) return value(ms.front());
  for (std::size_t i = 0; i + 1 < ms.size(); ++i) {
    if (pixels <= ms[i + 1].pixels) {
      const double f = std::log(pixels / ms[i].pixels) / std::log(ms[i + 1].pixels / ms[i].pixels);
      return value(ms[i]) + f * (value(ms[i + 1]) - value(ms[i]));
    }
  }
  return value(ms.back());
}
}  // namespace internal

/// Instructions per pixel of a flow on a frame of `pixels` (for the hover
/// law, per step).
[[nodiscard]] inline double MeasuredInstructionsPerPixel(MeasuredCode code, double pixels) {
  return internal::InterpolateInLogPixels(
      MeasuredInstructionTable(code), pixels,
      [](const InstructionMeasurement& m) { return m.instructions / m.pixels; });
}

/// Instructions executed per operation the host plugin counts, for a frame of
/// `pixels`: what turns an operation count into the part's instructions.
[[nodiscard]] inline double MeasuredInstructionsPerOperation(MeasuredCode code, double pixels) {
  return internal::InterpolateInLogPixels(
      MeasuredInstructionTable(code), pixels,
      [](const InstructionMeasurement& m) { return m.instructions / m.operations; });
}

}  // namespace beeloop
