#pragma once
/// The intensity lookup table of paper Section II-B: every 8-bit RGB colour a
/// display can show maps to the response the FireflySmall chip reads when it
/// looks at that colour. File format: docs/sensor.md, "LUT file format".

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <span>
#include <string>
#include <vector>

namespace beeloop::sensors {

/// One calibration measurement: the display showed colour (r, g, b) and the
/// sensor's response averaged over its array (and over repeated frames) was
/// `response_codes`.
struct CalibrationSample {
  std::uint8_t r = 0;
  std::uint8_t g = 0;
  std::uint8_t b = 0;
  /// Mean response in ADC codes, [0, 255]; fractional because it is an average.
  double response_codes = 0.0;
};

/// How a LUT's samples were measured: stored in the file header (format 2),
/// so that a table found on disk says which bench capture and chip mode it
/// came from.
struct LutCapture {
  /// When the bench capture started, seconds since 1970-01-01 00:00 UTC;
  /// 0: not a bench capture (the synthetic default, or samples of unknown origin).
  std::int64_t captured_unix_s = 0;
  /// The chip mode the samples were read in, e.g. "bin 8x8, rows 32+64, cols
  /// 96+64"; empty for no bench capture. At most kMaxSensorModeBytes.
  std::string sensor_mode;
};

/// A response for each of the 2^24 colours, stored as uint16 in units of
/// 1/256 ADC code (so 0..65280), because binning averages pixel responses
/// before the ADC quantises and a whole-code table would lose that precision.
/// Index of colour (r, g, b) is (r << 16) | (g << 8) | b.
class IntensityLut final {
 public:
  static constexpr int kLevels = 256;
  static constexpr std::size_t kEntryCount = std::size_t{1} << 24;
  /// Stored values are ADC codes times this.
  static constexpr int kUnitsPerCode = 256;
  /// Largest stored value: ADC code 255.
  static constexpr std::uint16_t kMaxRaw = 255 * kUnitsPerCode;
  /// Written by Serialize(); Deserialize() also reads version 2 (the same
  /// layout with an FNV-1a 64 checksum) and version 1 (no capture fields).
  /// Version 3's checksum is XXH3-64: FNV-1a, one byte at a time, took 0.1 s
  /// of every run's start-up for the 32 MiB table.
  static constexpr std::uint32_t kFormatVersion = 3;
  /// Element type tag in the file header: 1 = little-endian uint16, 1/256 ADC code.
  static constexpr std::uint32_t kElementTypeU16Code256 = 1;
  /// Longest provenance string a file may carry, in bytes.
  static constexpr std::size_t kMaxProvenanceBytes = 65535;
  /// Longest sensor-mode text, in bytes.
  static constexpr std::size_t kMaxSensorModeBytes = 255;

  /// Takes a table of exactly kEntryCount values, each <= kMaxRaw.
  /// `sample_count` is the number of calibration samples it was built from.
  /// Throws std::invalid_argument otherwise, or for an over-long provenance,
  /// a negative capture time or an over-long sensor mode.
  IntensityLut(std::vector<std::uint16_t> table, std::uint32_t sample_count, std::string provenance,
               LutCapture capture = {});

  [[nodiscard]] static constexpr std::size_t Index(std::uint8_t r, std::uint8_t g, std::uint8_t b) {
    return (std::size_t{r} << 16) | (std::size_t{g} << 8) | std::size_t{b};
  }
  /// Response in 1/256 ADC code.
  [[nodiscard]] std::uint16_t RawAt(std::uint8_t r, std::uint8_t g, std::uint8_t b) const {
    return table_[Index(r, g, b)];
  }
  /// Response in ADC codes.
  [[nodiscard]] double ResponseAt(std::uint8_t r, std::uint8_t g, std::uint8_t b) const {
    return RawAt(r, g, b) / static_cast<double>(kUnitsPerCode);
  }
  /// The whole table, indexed by Index().
  [[nodiscard]] std::span<const std::uint16_t> table() const { return table_; }
  [[nodiscard]] std::uint32_t sample_count() const { return sample_count_; }
  [[nodiscard]] const std::string& provenance() const { return provenance_; }
  [[nodiscard]] const LutCapture& capture() const { return capture_; }

  /// The file image: header, table, XXH3-64 checksum (docs/sensor.md).
  [[nodiscard]] std::vector<std::uint8_t> Serialize() const;
  /// Parses a file image; `source_name` names it in error messages.
  /// Throws std::runtime_error on bad magic, version, element type,
  /// dimensions, size or checksum, saying what was expected and found.
  [[nodiscard]] static IntensityLut Deserialize(std::span<const std::uint8_t> bytes,
                                                const std::string& source_name);

  /// Writes atomically: `path`.tmp, fsync, rename over `path`.
  /// Throws std::runtime_error naming the file on any I/O failure.
  void Save(const std::filesystem::path& path) const;
  /// Reads (memory-mapped) and verifies a file written by Save().
  [[nodiscard]] static IntensityLut Load(const std::filesystem::path& path);

 private:
  /// A table and what owns its memory: a vector, or a mapped file.
  struct Stored {
    std::shared_ptr<const void> owner;
    std::span<const std::uint16_t> table;
  };
  /// Validated as the public constructor.
  IntensityLut(Stored stored, std::uint32_t sample_count, std::string provenance,
               LutCapture capture);
  /// Deserialize's parser; with `mapping` (owning `bytes`) the table is used in
  /// place when it is aligned and in the host's byte order, else copied.
  [[nodiscard]] static IntensityLut FromImage(std::span<const std::uint8_t> bytes,
                                              const std::string& source_name,
                                              std::shared_ptr<const void> mapping);

  std::shared_ptr<const void> storage_;  // owns the memory table_ views
  std::span<const std::uint16_t> table_;
  std::uint32_t sample_count_ = 0;
  std::string provenance_;
  LutCapture capture_;
};

/// `response_codes` in table units: round(response_codes * 256), halves up.
/// Throws std::invalid_argument unless response_codes is finite and in [0, 255].
[[nodiscard]] std::uint16_t QuantizeResponse(double response_codes);

/// For every colour of the cube, the index into `samples` of its nearest
/// sample (squared Euclidean distance in 8-bit RGB). Ties go to the sample
/// that comes first in `samples` (lowest index). Exact: computed with a
/// separable Felzenszwalb-Huttenlocher distance transform in which each
/// parabola's height carries the sample index as a tie-breaking fraction
/// (docs/sensor.md). O(2^24) per axis, independent of the number of samples.
/// Throws std::invalid_argument if `samples` is empty or two samples share a colour.
[[nodiscard]] std::vector<std::uint32_t> NearestSampleLabels(
    std::span<const CalibrationSample> samples);

/// Builds the LUT: each colour gets the (quantised) response of its nearest
/// sample as NearestSampleLabels() defines it, so every sample colour reads
/// back its own response. Throws std::invalid_argument on empty input,
/// duplicate colours or responses outside [0, 255] (naming the sample).
[[nodiscard]] IntensityLut BuildLutFromSamples(std::span<const CalibrationSample> samples,
                                               std::string provenance = {},
                                               LutCapture capture = {});

/// `unix_s` as ISO 8601 UTC, "2026-12-15T14:00:00Z".
[[nodiscard]] std::string FormatUtc(std::int64_t unix_s);
/// Parses exactly "YYYY-MM-DDTHH:MM:SSZ" (years 1970..9999); throws
/// std::invalid_argument saying what was expected and found.
[[nodiscard]] std::int64_t ParseUtc(const std::string& text);

}  // namespace beeloop::sensors
