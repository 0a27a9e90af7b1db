#pragma once
/// Shared fixtures for the flow tests: exactly shifted analytic texture pairs.

#include <cmath>
#include <cstdint>
#include <numbers>
#include <vector>

#include "beeloop/core/image.hpp"
#include "beeloop/flow/flow_algorithm.hpp"
#include "beeloop/flow/synthetic.hpp"

namespace beeloop::flow::testing {

struct Shift {
  double dx_px;
  double dy_px;
};

/// Shift magnitudes the accuracy tests sweep, px per frame.
inline const std::vector<double>& ShiftMagnitudesPx() {
  static const std::vector<double> magnitudes = {0.0, 0.25, 0.5, 1.0, 1.5, 2.0};
  return magnitudes;
}

/// `count` directions, offset by half a step so no case is axis-aligned only.
inline Shift ShiftAt(double magnitude_px, int direction, int count = 8) {
  const double angle = (direction + 0.5) * 2.0 * std::numbers::pi / count;
  return {magnitude_px * std::cos(angle), magnitude_px * std::sin(angle)};
}

struct FramePair {
  Image previous;
  Image current;
};

/// previous = texture, current = texture moved by `shift` (rendered exactly).
inline FramePair ShiftedPair(int size_px, Shift shift, std::uint64_t seed) {
  const SyntheticTexture texture(seed);
  return {texture.Render(size_px, size_px),
          texture.Render(size_px, size_px, shift.dx_px, shift.dy_px)};
}

inline double FlowErrorPx(const FlowResult& result, Shift truth) {
  return std::hypot(result.dx_px - truth.dx_px, result.dy_px - truth.dy_px);
}

inline Image ConstantImage(int width, int height, std::uint8_t level) {
  Image image(width, height, 1);
  for (int y = 0; y < height; ++y) {
    for (int x = 0; x < width; ++x) image.at(x, y) = level;
  }
  return image;
}

/// Vertical stripes, 128 + 100 sin(0.9 x): the gradient is along u only, so
/// every window fails an aperture-problem (smaller-eigenvalue) test.
inline Image VerticalStripes(int width, int height) {
  Image image(width, height, 1);
  for (int y = 0; y < height; ++y) {
    for (int x = 0; x < width; ++x) {
      image.at(x, y) = static_cast<std::uint8_t>(128 + 100 * std::sin(0.9 * x));
    }
  }
  return image;
}

}  // namespace beeloop::flow::testing
