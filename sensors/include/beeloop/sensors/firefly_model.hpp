#pragma once
/// Virtual Centeye FireflySmall (paper Section II-B): turns a rendered,
/// pixel-integrated RGB image into the 8-bit image the chip would read.
/// Array modes, binning and noise: docs/sensor.md.

#include <cstdint>
#include <memory>
#include <vector>

#include "beeloop/core/firefly_array.hpp"
#include "beeloop/core/image.hpp"
#include "beeloop/core/invalid_config_field.hpp"
#include "beeloop/core/types.hpp"
#include "beeloop/sensors/gaussian_sampler.hpp"
#include "beeloop/sensors/intensity_lut.hpp"

namespace beeloop::sensors {

/// Which pixel array the renderer renders.
enum class PixelArrayMode {
  /// The real chip: 128 rows x 256 columns (2.4 mm x 4.7 mm, 18.3 um pitch).
  kChip,
  /// A virtual square array of R x R pixels with the same pixel model; R > 128
  /// is beyond the real chip (a design-space point the paper allows).
  kSquare,
};

/// Chip constants from the paper (Section II-B-1), shared with the firmware
/// (beeloop/core/firefly_array.hpp).
inline constexpr int kChipRows = firefly::kRows;
inline constexpr int kChipColumns = firefly::kColumns;
inline constexpr double kPixelPitch_um = firefly::kPixelPitch_um;

/// Limits of FireflyConfig: the model checks them, and the sensor plugins'
/// parameter tables (ParamSpec min/max) are made of them, so a value the
/// schema accepts is one the model takes. The field of view's are the
/// camera's (beeloop::kMinFovDeg, kMaxFovDeg in core/types.hpp).
/// Side of the virtual square array, px.
inline constexpr int kMinSquareResolutionPx = 4;
inline constexpr int kMaxSquareResolutionPx = 1024;
/// Superpixel binning per axis: the chip's binning network offers 1, 2, 4 or
/// 8 (IsBinningFactor); the schema's range is [kMinBinning, kMaxBinning].
inline constexpr int kMinBinning = firefly::kMinBinning;
inline constexpr int kMaxBinning = firefly::kMaxBinning;
using firefly::IsBinningFactor;
/// Largest Gaussian sigma of the offset and temporal noise, ADC codes (a
/// quarter of the 8-bit range).
inline constexpr double kMaxNoiseSigmaCodes = 64;
/// Largest relative sigma of the fixed-pattern gain mismatch.
inline constexpr double kMaxFpnGainSigma = 0.5;

struct FireflyConfig {
  PixelArrayMode array_mode = PixelArrayMode::kSquare;
  /// Side of the virtual array, px (kSquare only); [kMinSquareResolutionPx,
  /// kMaxSquareResolutionPx], divisible by the binning.
  int square_resolution_px = 64;
  /// Superpixel binning: bin_rows (M) x bin_cols (N) pixels, each one of IsBinningFactor's.
  int bin_rows = 1;
  int bin_cols = 1;
  /// Full field of view across the image width (columns), degrees, [kMinFovDeg, kMaxFovDeg].
  /// The vertical one follows from square pixels (vertical_field_of_view_deg).
  double field_of_view_deg = kDefaultFovDeg;
  /// Fixed-pattern offset per physical pixel: Gaussian sigma, ADC codes, [0, kMaxNoiseSigmaCodes].
  double fpn_offset_sigma_codes = 0.0;
  /// Fixed-pattern gain mismatch per physical pixel: Gaussian sigma of the
  /// relative gain error (0.01 = 1 %), [0, kMaxFpnGainSigma].
  double fpn_gain_sigma = 0.0;
  /// Temporal (read) noise per superpixel per frame: Gaussian sigma, ADC codes,
  /// [0, kMaxNoiseSigmaCodes].
  double temporal_noise_sigma_codes = 0.0;
  /// Seed of the three noise streams (offset, gain, temporal).
  std::uint64_t noise_seed = 0;
};

/// The sensor pipeline: RGB -> LUT (1/256 code) -> fixed-pattern noise ->
/// binning (superpixel mean) -> temporal noise -> ADC (round half up, clip to
/// 0..255) -> 1-channel 8-bit image.
class FireflyModel final {
 public:
  /// Throws std::invalid_argument for a null LUT or a config value out of range
  /// (the message names the field, the range and the value).
  FireflyModel(std::shared_ptr<const IntensityLut> lut, const FireflyConfig& config);

  /// Size of the RGB image Process() expects (the physical or virtual pixel array).
  [[nodiscard]] int input_width_px() const { return input_width_px_; }
  [[nodiscard]] int input_height_px() const { return input_height_px_; }
  /// Size of the image Process() writes: the array divided by the binning.
  [[nodiscard]] int output_width_px() const { return input_width_px_ / config_.bin_cols; }
  [[nodiscard]] int output_height_px() const { return input_height_px_ / config_.bin_rows; }
  /// Pinhole focal length in input pixels, from field_of_view_deg across the width.
  [[nodiscard]] double focal_length_px() const;
  /// Vertical field of view of the input array, degrees. Binning does not
  /// change either field of view: a superpixel covers the angle of its pixels.
  [[nodiscard]] double vertical_field_of_view_deg() const;
  /// Focal lengths of the output image in its own pixels: the physical pixels
  /// are square, so one focal length divided by each axis' binning (a binned
  /// M x N superpixel is N pixels wide and M high; not square when M != N).
  /// What SensorFrame::focal_x_px and focal_y_px carry.
  [[nodiscard]] double output_focal_x_px() const { return focal_length_px() / config_.bin_cols; }
  [[nodiscard]] double output_focal_y_px() const { return focal_length_px() / config_.bin_rows; }
  [[nodiscard]] const FireflyConfig& config() const { return config_; }
  [[nodiscard]] const IntensityLut& lut() const { return *lut_; }

  /// One frame. `rgb`: 3 channels, input_width_px() x input_height_px().
  /// `out` is resized to the output size only if it differs, so a reused
  /// image is never reallocated. Throws std::invalid_argument on a wrong size
  /// or channel count, or a null `out`. With `response`, also the value each
  /// output pixel had before the ADC rounded it (ADC codes, clipped to 0..255
  /// like the ADC, row-major): rounded half up it is `out`'s pixel.
  void Process(const Image& rgb, Image* out, std::vector<float>* response = nullptr);

  /// Rewinds the temporal noise to the start of the seed's sequence (the
  /// fixed pattern depends only on the seed and never changes).
  void ResetNoise();

  /// Per physical pixel fixed-pattern offsets (ADC codes), row-major; empty if off.
  [[nodiscard]] const std::vector<float>& fpn_offset_codes() const { return fpn_offset_codes_; }
  /// Per physical pixel gains (1 + error), row-major; empty if off.
  [[nodiscard]] const std::vector<float>& fpn_gain() const { return fpn_gain_; }

 private:
  void ProcessExact(const Image& rgb, Image* out, float* response) const;
  void ProcessNoisy(const Image& rgb, Image* out, float* response);

  std::shared_ptr<const IntensityLut> lut_;
  FireflyConfig config_;
  int input_width_px_ = 0;
  int input_height_px_ = 0;
  std::vector<float> fpn_offset_codes_;
  std::vector<float> fpn_gain_;
  GaussianSampler temporal_;
};

}  // namespace beeloop::sensors
