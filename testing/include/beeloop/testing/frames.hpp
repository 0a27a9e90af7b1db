#pragma once
/// Frames with known motion, for testing flow plugins (and anything that reads
/// a SensorFrame): the band-limited analytic texture of beeloop::flow rendered
/// at exact sub-pixel shifts (no resampling of an image; only the final 8-bit
/// rounding is lossy), and images that carry no usable motion at all.

#include <cmath>
#include <cstdint>
#include <numbers>
#include <utility>
#include <vector>

#include "beeloop/core/image.hpp"
#include "beeloop/core/types.hpp"
#include "beeloop/flow/synthetic.hpp"

namespace beeloop::testing {

/// A displacement in image axes (u right, v down), px.
struct Shift {
  double dx_px = 0;
  double dy_px = 0;
};

/// Shift magnitudes an accuracy test can sweep, px per frame.
inline const std::vector<double>& ShiftMagnitudesPx() {
  static const std::vector<double> magnitudes = {0.0, 0.25, 0.5, 1.0, 1.5, 2.0};
  return magnitudes;
}

/// Direction `direction` of `count`, offset by half a step so that no case is
/// along an image axis only.
inline Shift ShiftAt(double magnitude_px, int direction, int count = 8) {
  const double angle = (direction + 0.5) * 2.0 * std::numbers::pi / count;
  return {magnitude_px * std::cos(angle), magnitude_px * std::sin(angle)};
}

struct FramePair {
  Image previous;
  Image current;
};

/// previous = the texture of `seed`, current = the same texture moved by `shift`.
inline FramePair ShiftedPair(int size_px, Shift shift, std::uint64_t seed) {
  const flow::SyntheticTexture texture(seed);
  return {texture.Render(size_px, size_px),
          texture.Render(size_px, size_px, shift.dx_px, shift.dy_px)};
}

/// Every pixel `level`: no texture, so no flow can be measured.
inline Image ConstantImage(int width, int height, std::uint8_t level) {
  Image image(width, height, 1);
  for (int y = 0; y < height; ++y) {
    for (int x = 0; x < width; ++x) image.at(x, y) = level;
  }
  return image;
}

/// Vertical stripes, 128 + 100 sin(0.9 x): the gradient is along u only (the
/// aperture problem), so motion along v cannot be seen.
inline Image VerticalStripes(int width, int height) {
  Image image(width, height, 1);
  for (int y = 0; y < height; ++y) {
    for (int x = 0; x < width; ++x) {
      image.at(x, y) = static_cast<std::uint8_t>(128 + 100 * std::sin(0.9 * x));
    }
  }
  return image;
}

/// A frame source for IFlow: the texture of `seed` moving at a constant
/// `per_frame` shift, one frame per loop period. Frame k shows the texture
/// moved by k * per_frame, taken at time k * period_s, so the true flow is
/// per_frame / period_s px/s along each axis.
class MovingTexture final {
 public:
  MovingTexture(std::uint64_t seed, int width_px, int height_px, Shift per_frame, double period_s)
      : texture_(seed),
        width_px_(width_px),
        height_px_(height_px),
        per_frame_(per_frame),
        period_s_(period_s) {}

  /// Frame k (k >= 0) as an ISensor would deliver it: 8-bit, fresh, exposure unknown.
  [[nodiscard]] SensorFrame Frame(int k) const {
    SensorFrame frame;
    frame.time_s = k * period_s_;
    frame.image =
        texture_.Render(width_px_, height_px_, k * per_frame_.dx_px, k * per_frame_.dy_px);
    return frame;
  }
  /// Frames 0 .. count - 1.
  [[nodiscard]] std::vector<SensorFrame> Frames(int count) const {
    std::vector<SensorFrame> frames;
    frames.reserve(static_cast<std::size_t>(count));
    for (int k = 0; k < count; ++k) frames.push_back(Frame(k));
    return frames;
  }
  /// The true flow along u and v, px/s.
  [[nodiscard]] double flow_x_px_per_s() const { return per_frame_.dx_px / period_s_; }
  [[nodiscard]] double flow_y_px_per_s() const { return per_frame_.dy_px / period_s_; }

 private:
  flow::SyntheticTexture texture_;
  int width_px_;
  int height_px_;
  Shift per_frame_;
  double period_s_;
};

/// `image` as a SensorFrame taken at `time_s`.
inline SensorFrame FrameOf(Image image, double time_s = 0) {
  SensorFrame frame;
  frame.time_s = time_s;
  frame.image = std::move(image);
  return frame;
}

}  // namespace beeloop::testing
