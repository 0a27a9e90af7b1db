#pragma once
/// Calibration sample files: CSV with the header `r,g,b,response`, one
/// sample per row (docs/sensor.md, "Calibration CSV").

#include <cstddef>
#include <filesystem>
#include <iosfwd>
#include <span>
#include <stdexcept>
#include <string>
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

/// Parses CSV text. Strict: the header must be exactly `r,g,b,response`; each
/// row has four fields without spaces; r, g, b are decimal integers 0..255;
/// response is a finite decimal number in [0, 255]; no colour may repeat;
/// blank lines are errors except a single final newline; CRLF is accepted.
/// Throws CalibrationCsvError naming `source_name` and the line.
[[nodiscard]] std::vector<CalibrationSample> ParseCalibrationCsv(std::istream& in,
                                                                 const std::string& source_name);

/// Reads a CSV file; throws std::runtime_error if it cannot be opened.
[[nodiscard]] std::vector<CalibrationSample> ReadCalibrationCsv(const std::filesystem::path& path);

/// Writes samples with the header; responses in shortest round-trip form.
void WriteCalibrationCsv(std::ostream& out, std::span<const CalibrationSample> samples);
/// Writes a CSV file; throws std::runtime_error naming the file on failure.
void WriteCalibrationCsv(const std::filesystem::path& path,
                         std::span<const CalibrationSample> samples);

}  // namespace beeloop::sensors
