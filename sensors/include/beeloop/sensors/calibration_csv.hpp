#pragma once
/// Calibration sample files: CSV with the header `r,g,b,response`, one
/// sample per row, optionally preceded by `# key: value` lines that say how
/// the samples were captured (docs/sensor.md, "Calibration CSV").

#include <cstddef>
#include <filesystem>
#include <iosfwd>
#include <span>
#include <stdexcept>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "beeloop/sensors/intensity_lut.hpp"

namespace beeloop::sensors {

/// A malformed calibration CSV; what() reads "<source>:<line>: <problem>".
class CalibrationCsvError : public std::runtime_error {
 public:
  CalibrationCsvError(const std::string& source, std::size_t line, const std::string& problem)
      : std::runtime_error(source + ":" + std::to_string(line) + ": " + problem), line_(line) {}
  /// 1-based line number of the offending row (1 is the header).
  [[nodiscard]] std::size_t line() const { return line_; }

 private:
  std::size_t line_;
};

/// The `# key: value` lines before the header, in file order. A bench capture
/// writes `captured_utc` (ISO 8601, `2026-12-15T14:00:00Z`), `sensor_mode`,
/// `device` and how it measured; `build-lut` carries them into the LUT header.
struct CalibrationMetadata {
  std::vector<std::pair<std::string, std::string>> entries;

  /// The value of `key`, or null.
  [[nodiscard]] const std::string* Find(std::string_view key) const;
  /// Appends a line; throws std::invalid_argument unless `key` is [a-z0-9_]+,
  /// not yet present, and `value` is one line of printable text.
  void Add(std::string key, std::string value);
};

/// Parses CSV text. Strict: metadata lines `# key: value` may come only
/// before the header, with keys [a-z0-9_]+, no key twice and values of
/// printable text (no control byte, as Add() requires); the header must
/// be exactly `r,g,b,response`; each row has four fields without spaces; r, g,
/// b are decimal integers 0..255; response is a finite decimal number in
/// [0, 255]; no colour may repeat; blank lines are errors except a single
/// final newline; CRLF is accepted. Throws CalibrationCsvError naming
/// `source_name` and the line. `metadata`, if given, receives the `#` lines.
/// `require_rows` false accepts a header with no rows (a capture's journal
/// before its first colour).
[[nodiscard]] std::vector<CalibrationSample> ParseCalibrationCsv(
    std::istream& in, const std::string& source_name, CalibrationMetadata* metadata = nullptr,
    bool require_rows = true);

/// Reads a CSV file; throws std::runtime_error if it cannot be opened.
[[nodiscard]] std::vector<CalibrationSample> ReadCalibrationCsv(
    const std::filesystem::path& path, CalibrationMetadata* metadata = nullptr);

/// Writes the metadata lines, the header and the samples; responses in
/// shortest round-trip form.
void WriteCalibrationCsv(std::ostream& out, std::span<const CalibrationSample> samples,
                         const CalibrationMetadata& metadata = {});
/// Writes a CSV file; throws std::runtime_error naming the file on failure.
void WriteCalibrationCsv(const std::filesystem::path& path,
                         std::span<const CalibrationSample> samples,
                         const CalibrationMetadata& metadata = {});

}  // namespace beeloop::sensors
