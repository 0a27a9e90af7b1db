#include "beeloop/sensors/firefly_model.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <sstream>
#include <stdexcept>
#include <string>

namespace beeloop::sensors {
namespace {

// Noise streams derived from the one user seed.
constexpr std::uint64_t kFpnOffsetStream = 1;
constexpr std::uint64_t kFpnGainStream = 2;
constexpr std::uint64_t kTemporalStream = 3;

[[noreturn]] void BadConfig(const std::string& field, const std::string& expected, double found) {
  std::ostringstream s;
  s << "FireflyConfig." << field << ": expected " << expected << ", got " << found;
  throw InvalidConfigField(field, s.str());
}

void CheckBinning(const char* field, int value) {
  if (!IsBinningFactor(value)) {
    BadConfig(field, "one of 1, 2, 4, 8 (the chip's binning network)", value);
  }
}

void CheckSigma(const char* field, double value) {
  if (!std::isfinite(value) || value < 0.0 || value > kMaxNoiseSigmaCodes) {
    BadConfig(field,
              "a value in [0, " + std::to_string(static_cast<int>(kMaxNoiseSigmaCodes)) + "]",
              value);
  }
}

inline std::uint8_t Adc(double codes) {
  // Round half up then clip: the 8-bit ADC saturates at both rails.
  return static_cast<std::uint8_t>(std::clamp(std::floor(codes + 0.5), 0.0, 255.0));
}

}  // namespace

FireflyModel::FireflyModel(std::shared_ptr<const IntensityLut> lut, const FireflyConfig& config)
    : lut_(std::move(lut)),
      config_(config),
      temporal_(DeriveSeed(config.noise_seed, kTemporalStream)) {
  if (!lut_) throw std::invalid_argument("FireflyModel: expected an intensity LUT, got null");
  CheckBinning("bin_rows", config_.bin_rows);
  CheckBinning("bin_cols", config_.bin_cols);
  if (config_.array_mode == PixelArrayMode::kChip) {
    input_width_px_ = kChipColumns;
    input_height_px_ = kChipRows;
  } else if (config_.array_mode == PixelArrayMode::kSquare) {
    if (config_.square_resolution_px < kMinSquareResolutionPx ||
        config_.square_resolution_px > kMaxSquareResolutionPx) {
      BadConfig("square_resolution_px",
                "an integer in [" + std::to_string(kMinSquareResolutionPx) + ", " +
                    std::to_string(kMaxSquareResolutionPx) + "] px",
                config_.square_resolution_px);
    }
    input_width_px_ = config_.square_resolution_px;
    input_height_px_ = config_.square_resolution_px;
    if (input_width_px_ % config_.bin_cols != 0 || input_height_px_ % config_.bin_rows != 0) {
      std::ostringstream s;
      s << "FireflyConfig: expected square_resolution_px divisible by bin_rows and bin_cols, got "
        << input_width_px_ << " with binning " << config_.bin_rows << "x" << config_.bin_cols;
      throw InvalidConfigField(input_width_px_ % config_.bin_cols != 0 ? "bin_cols" : "bin_rows",
                               s.str());
    }
  } else {
    BadConfig("array_mode", "kChip or kSquare", static_cast<int>(config_.array_mode));
  }
  // The negated test also refuses NaN.
  if (!(config_.field_of_view_deg >= kMinFovDeg && config_.field_of_view_deg <= kMaxFovDeg)) {
    std::ostringstream range;
    range << "a value in [" << kMinFovDeg << ", " << kMaxFovDeg << "] degrees";
    BadConfig("field_of_view_deg", range.str(), config_.field_of_view_deg);
  }
  CheckSigma("fpn_offset_sigma_codes", config_.fpn_offset_sigma_codes);
  CheckSigma("temporal_noise_sigma_codes", config_.temporal_noise_sigma_codes);
  if (!std::isfinite(config_.fpn_gain_sigma) || config_.fpn_gain_sigma < 0.0 ||
      config_.fpn_gain_sigma > kMaxFpnGainSigma) {
    std::ostringstream range;
    range << "a relative sigma in [0, " << kMaxFpnGainSigma << "]";
    BadConfig("fpn_gain_sigma", range.str(), config_.fpn_gain_sigma);
  }

  const std::size_t pixels =
      static_cast<std::size_t>(input_width_px_) * static_cast<std::size_t>(input_height_px_);
  // Offsets and gains come from separate streams so turning one on does not
  // change the other's pattern.
  if (config_.fpn_offset_sigma_codes > 0.0) {
    GaussianSampler offsets(DeriveSeed(config_.noise_seed, kFpnOffsetStream));
    fpn_offset_codes_.resize(pixels);
    for (float& o : fpn_offset_codes_) {
      o = static_cast<float>(config_.fpn_offset_sigma_codes * offsets.Next());
    }
  }
  if (config_.fpn_gain_sigma > 0.0) {
    GaussianSampler gains(DeriveSeed(config_.noise_seed, kFpnGainStream));
    fpn_gain_.resize(pixels);
    for (float& g : fpn_gain_) g = static_cast<float>(1.0 + config_.fpn_gain_sigma * gains.Next());
  }
}

double FireflyModel::focal_length_px() const {
  const double half_fov_rad = config_.field_of_view_deg * std::numbers::pi / 360.0;
  return 0.5 * input_width_px_ / std::tan(half_fov_rad);
}

double FireflyModel::vertical_field_of_view_deg() const {
  return 2.0 * std::atan(0.5 * input_height_px_ / focal_length_px()) * 180.0 / std::numbers::pi;
}

void FireflyModel::ResetNoise() {
  temporal_.Reseed(DeriveSeed(config_.noise_seed, kTemporalStream));
}

void FireflyModel::Process(const Image& rgb, Image* out, std::vector<float>* response) {
  if (out == nullptr) throw std::invalid_argument("FireflyModel::Process: output image is null");
  if (rgb.channels() != 3 || rgb.width() != input_width_px_ || rgb.height() != input_height_px_) {
    std::ostringstream s;
    s << "FireflyModel::Process: expected an RGB image " << input_width_px_ << "x"
      << input_height_px_ << "x3, got " << rgb.width() << "x" << rgb.height() << "x"
      << rgb.channels();
    throw std::invalid_argument(s.str());
  }
  if (out->width() != output_width_px() || out->height() != output_height_px() ||
      out->channels() != 1) {
    *out = Image(output_width_px(), output_height_px(), 1);
  }
  float* values = nullptr;
  if (response != nullptr) {
    response->resize(static_cast<std::size_t>(output_width_px()) * output_height_px());
    values = response->data();
  }
  if (fpn_offset_codes_.empty() && fpn_gain_.empty() && config_.temporal_noise_sigma_codes == 0.0) {
    ProcessExact(rgb, out, values);
  } else {
    ProcessNoisy(rgb, out, values);
  }
}

void FireflyModel::ProcessExact(const Image& rgb, Image* out, float* response) const {
  const std::uint16_t* table = lut_->table().data();
  const std::uint8_t* in = rgb.data();
  std::uint8_t* dst = out->data();
  const int m = config_.bin_rows;
  const int n = config_.bin_cols;
  const int out_w = output_width_px();
  const int out_h = output_height_px();
  const std::size_t in_stride = static_cast<std::size_t>(input_width_px_) * 3;
  // Integer mean with rounding half up: (sum + count*128) / (count*256).
  const std::uint32_t divisor = static_cast<std::uint32_t>(m * n * IntensityLut::kUnitsPerCode);
  const std::uint32_t half = divisor / 2;
  if (m == 1 && n == 1) {
    // No binning (the sweep's usual case): one lookup and a rounding shift per pixel.
    const std::size_t count = static_cast<std::size_t>(out_w) * static_cast<std::size_t>(out_h);
    for (std::size_t i = 0; i < count; ++i, in += 3) {
      const std::uint32_t raw = table[IntensityLut::Index(in[0], in[1], in[2])];
      dst[i] = static_cast<std::uint8_t>((raw + 128) >> 8);
      // The LUT's 1/256 codes as they are (exact in a float).
      if (response != nullptr) response[i] = static_cast<float>(raw) / IntensityLut::kUnitsPerCode;
    }
    return;
  }
  const float inverse_divisor = 1.0F / static_cast<float>(divisor);
  for (int oy = 0; oy < out_h; ++oy) {
    for (int ox = 0; ox < out_w; ++ox) {
      std::uint32_t sum = 0;
      for (int dy = 0; dy < m; ++dy) {
        const std::uint8_t* p = in + (static_cast<std::size_t>(oy * m + dy) * in_stride) +
                                static_cast<std::size_t>(ox * n) * 3;
        for (int dx = 0; dx < n; ++dx, p += 3) sum += table[IntensityLut::Index(p[0], p[1], p[2])];
      }
      const std::size_t i = static_cast<std::size_t>(oy) * out_w + ox;
      dst[i] = static_cast<std::uint8_t>((sum + half) / divisor);
      if (response != nullptr) response[i] = static_cast<float>(sum) * inverse_divisor;
    }
  }
}

void FireflyModel::ProcessNoisy(const Image& rgb, Image* out, float* response) {
  const std::uint16_t* table = lut_->table().data();
  const std::uint8_t* in = rgb.data();
  std::uint8_t* dst = out->data();
  const int m = config_.bin_rows;
  const int n = config_.bin_cols;
  const int out_w = output_width_px();
  const int out_h = output_height_px();
  const std::size_t in_stride = static_cast<std::size_t>(input_width_px_) * 3;
  const double to_codes = 1.0 / IntensityLut::kUnitsPerCode;
  const double inv_count = 1.0 / (m * n);
  const bool has_offset = !fpn_offset_codes_.empty();
  const bool has_gain = !fpn_gain_.empty();
  const double sigma = config_.temporal_noise_sigma_codes;
  for (int oy = 0; oy < out_h; ++oy) {
    for (int ox = 0; ox < out_w; ++ox) {
      double sum_codes = 0.0;
      for (int dy = 0; dy < m; ++dy) {
        const int y = oy * m + dy;
        const std::uint8_t* p =
            in + (static_cast<std::size_t>(y) * in_stride) + static_cast<std::size_t>(ox * n) * 3;
        std::size_t pixel = static_cast<std::size_t>(y) * input_width_px_ + ox * n;
        for (int dx = 0; dx < n; ++dx, p += 3, ++pixel) {
          // Each pixel circuit's own offset and gain, before binning shorts them together.
          double v = table[IntensityLut::Index(p[0], p[1], p[2])] * to_codes;
          if (has_gain) v *= fpn_gain_[pixel];
          if (has_offset) v += fpn_offset_codes_[pixel];
          sum_codes += v;
        }
      }
      double v = sum_codes * inv_count;
      if (sigma > 0.0) v += sigma * temporal_.Next();
      const std::size_t i = static_cast<std::size_t>(oy) * out_w + ox;
      dst[i] = Adc(v);
      if (response != nullptr) response[i] = static_cast<float>(std::clamp(v, 0.0, 255.0));
    }
  }
}

}  // namespace beeloop::sensors
