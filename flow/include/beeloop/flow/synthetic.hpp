#pragma once
/// Band-limited analytic test texture for flow tests and benchmarks.
///
/// The texture is a sum of random plane sinusoids defined on the continuous
/// plane, so a translated or rotated frame is rendered by evaluating it at
/// transformed coordinates: the motion is exact, with no resampling of an
/// image. Only the final 8-bit quantisation (round to nearest) is lossy.

#include <cstdint>
#include <vector>

#include "beeloop/core/image.hpp"

namespace beeloop::flow {

/// Parameters of SyntheticTexture.
struct SyntheticTextureOptions {
  /// Number of sinusoids, >= 1.
  int component_count = 24;
  /// Shortest spatial period, px (>= 2; 4 or more keeps the texture well sampled).
  double min_period_px = 4.0;
  /// Longest spatial period, px (>= min_period_px).
  double max_period_px = 32.0;
  /// Mean grey level, 8-bit levels.
  double mean_level = 128.0;
  /// Sum of the absolute amplitudes, levels: the texture stays within mean +- this.
  double peak_amplitude_level = 100.0;
};

/// A reproducible random texture T(x, y) = mean + sum_i a_i cos(k_i . p + phi_i).
/// Same seed and options give the same random parameters on every platform
/// (std::mt19937_64's raw output, not distributions) and the same bytes with
/// the same maths library; a libm that rounds cos/pow differently in the last
/// bit can flip a pixel that sits exactly on a quantisation boundary.
class SyntheticTexture final {
 public:
  /// @throws std::invalid_argument for out-of-range options.
  explicit SyntheticTexture(std::uint64_t seed, const SyntheticTextureOptions& options = {});

  /// Texture value (levels, unquantised) at continuous point (x, y), px.
  [[nodiscard]] double Evaluate(double x_px, double y_px) const;

  /// Renders a width x height frame whose content is the texture moved by
  /// (shift_x_px, shift_y_px) and rotated by rotation_rad about the image
  /// centre ((width - 1) / 2, (height - 1) / 2); positive rotation turns
  /// content from +u towards +v (clockwise on screen, since v points down).
  /// Pixel (x, y) = T(R(-rotation) (p - c - shift) + c), rounded and clamped to 0..255.
  /// The true flow of pixel p relative to the unmoved frame is therefore
  /// shift + (R(rotation) - I)(p - c).
  /// @throws std::invalid_argument if width or height is negative.
  [[nodiscard]] Image Render(int width, int height, double shift_x_px = 0.0,
                             double shift_y_px = 0.0, double rotation_rad = 0.0) const;

 private:
  struct Component {
    double kx_rad_per_px;
    double ky_rad_per_px;
    double phase_rad;
    double amplitude_level;
  };
  double mean_level_;
  std::vector<Component> components_;
};

}  // namespace beeloop::flow
