#pragma once
// The interpolation kernel both warping estimators use (LucasKanade's warp,
// ImageInterpolation's iterations). Internal to the flow library.

#include <cmath>

namespace beeloop::flow::detail {

/// Interpolation taps -2 .. 3 around the source pixel.
inline constexpr int kFirstTap = -2;
inline constexpr int kTaps = 6;

/// Normalised Lanczos-3 weights for a shift by fraction t in [0, 1). Not
/// bilinear or Keys cubic: both shift the phase of 4-6 px periods by 0.02-0.05
/// px at quarter-pixel fractions, and warp iterations converge onto that
/// error; Lanczos-3 keeps it below 0.01 px for periods >= 4 px.
inline void Lanczos3Weights(double t, float* weights) {
  constexpr double kPi = 3.14159265358979323846;
  auto sinc = [](double x) { return x == 0.0 ? 1.0 : std::sin(kPi * x) / (kPi * x); };
  double total = 0.0;
  double w[kTaps];
  for (int j = 0; j < kTaps; ++j) {
    const double x = t - (j + kFirstTap);
    w[j] = sinc(x) * sinc(x / 3.0);
    total += w[j];
  }
  for (int j = 0; j < kTaps; ++j) weights[j] = static_cast<float>(w[j] / total);
}

}  // namespace beeloop::flow::detail
