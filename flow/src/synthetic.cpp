#include "beeloop/flow/synthetic.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <random>
#include <stdexcept>
#include <string>

namespace beeloop::flow {
namespace {

// Uniform in [0, 1) from the top 53 bits: identical on every standard library,
// unlike std::uniform_real_distribution.
double Uniform01(std::mt19937_64& engine) {
  return static_cast<double>(engine() >> 11U) * 0x1.0p-53;
}

}  // namespace

SyntheticTexture::SyntheticTexture(std::uint64_t seed, const SyntheticTextureOptions& options)
    : mean_level_(options.mean_level) {
  if (options.component_count < 1) {
    throw std::invalid_argument("SyntheticTexture: expected component_count >= 1, found " +
                                std::to_string(options.component_count));
  }
  if (!(options.min_period_px >= 2.0) || !(options.max_period_px >= options.min_period_px)) {
    throw std::invalid_argument(
        "SyntheticTexture: expected 2 <= min_period_px <= max_period_px, found " +
        std::to_string(options.min_period_px) + " and " + std::to_string(options.max_period_px));
  }
  if (!(options.peak_amplitude_level >= 0.0)) {
    throw std::invalid_argument("SyntheticTexture: expected peak_amplitude_level >= 0, found " +
                                std::to_string(options.peak_amplitude_level));
  }
  std::mt19937_64 engine(seed);
  components_.reserve(static_cast<std::size_t>(options.component_count));
  double amplitude_sum = 0.0;
  for (int i = 0; i < options.component_count; ++i) {
    // Log-uniform period: equal weight per octave of the band.
    const double period_px =
        options.min_period_px *
        std::pow(options.max_period_px / options.min_period_px, Uniform01(engine));
    const double direction_rad = 2.0 * std::numbers::pi * Uniform01(engine);
    const double phase_rad = 2.0 * std::numbers::pi * Uniform01(engine);
    const double amplitude = 0.5 + Uniform01(engine);
    const double k = 2.0 * std::numbers::pi / period_px;
    components_.push_back(
        {k * std::cos(direction_rad), k * std::sin(direction_rad), phase_rad, amplitude});
    amplitude_sum += amplitude;
  }
  for (Component& c : components_) {
    c.amplitude_level *= options.peak_amplitude_level / amplitude_sum;
  }
}

double SyntheticTexture::Evaluate(double x_px, double y_px) const {
  double value = mean_level_;
  for (const Component& c : components_) {
    value +=
        c.amplitude_level * std::cos(c.kx_rad_per_px * x_px + c.ky_rad_per_px * y_px + c.phase_rad);
  }
  return value;
}

Image SyntheticTexture::Render(int width, int height, double shift_x_px, double shift_y_px,
                               double rotation_rad) const {
  if (width < 0 || height < 0) {
    throw std::invalid_argument("SyntheticTexture::Render: expected width, height >= 0, found " +
                                std::to_string(width) + "x" + std::to_string(height));
  }
  Image image(width, height, 1);
  const double cx = 0.5 * (width - 1);
  const double cy = 0.5 * (height - 1);
  const double cos_r = std::cos(rotation_rad);
  const double sin_r = std::sin(rotation_rad);
  for (int y = 0; y < height; ++y) {
    for (int x = 0; x < width; ++x) {
      // Inverse motion: the pixel shows the texture point that moved onto it.
      const double px = x - cx - shift_x_px;
      const double py = y - cy - shift_y_px;
      const double sx = cos_r * px + sin_r * py + cx;
      const double sy = -sin_r * px + cos_r * py + cy;
      const double level = std::round(Evaluate(sx, sy));
      image.at(x, y) = static_cast<std::uint8_t>(std::clamp(level, 0.0, 255.0));
    }
  }
  return image;
}

}  // namespace beeloop::flow
