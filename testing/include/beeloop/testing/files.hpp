#pragma once
/// Whole-file reads and writes, for tests that compare what a program wrote
/// or hand it an input file.

#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <map>
#include <sstream>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

namespace beeloop::testing {

/// Every byte of `path`, unchanged (binary mode, so CSV and JSON outputs can be
/// compared byte for byte). Throws std::runtime_error naming the path if it
/// cannot be opened, so that a missing output fails the test with that name
/// rather than reading as "" (two missing files would compare equal).
inline std::string ReadFile(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error("cannot open " + path.string() + " for reading");
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

/// Writes `bytes` to `path` exactly (binary mode, replacing what was there) and
/// returns `path`. Throws std::runtime_error naming the path if the file cannot
/// be written, so that a test never goes on to read an input that is not there.
inline std::filesystem::path WriteFile(const std::filesystem::path& path, std::string_view bytes) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  out.close();
  if (!out) throw std::runtime_error("cannot write " + path.string());
  return path;
}

/// A CSV file with a header line (timeseries.csv, replay.csv, summary.csv)
/// as columns of numbers by header name; "nan" reads as NaN. Throws as
/// ReadFile does, and std::invalid_argument on a cell that is not a number.
inline std::map<std::string, std::vector<double>> ReadCsvColumns(
    const std::filesystem::path& path) {
  std::istringstream in(ReadFile(path));
  std::string line;
  std::getline(in, line);
  std::vector<std::string> names;
  for (std::istringstream header(line); std::getline(header, line, ',');) names.push_back(line);
  std::map<std::string, std::vector<double>> columns;
  while (std::getline(in, line)) {
    std::istringstream row(line);
    std::string cell;
    for (std::size_t c = 0; c < names.size() && std::getline(row, cell, ','); ++c) {
      columns[names[c]].push_back(cell == "nan" ? std::numeric_limits<double>::quiet_NaN()
                                                : std::stod(cell));
    }
  }
  return columns;
}

/// The number that follows `"key": ` in a JSON text (metrics.json,
/// metadata.json, replay.json), at its first occurrence; NaN when the key is
/// not there, so that a missing key fails the comparison it is in.
inline double JsonNumber(const std::string& json, const std::string& key) {
  const std::string pattern = "\"" + key + "\": ";
  const auto at = json.find(pattern);
  if (at == std::string::npos) return std::numeric_limits<double>::quiet_NaN();
  return std::stod(json.substr(at + pattern.size()));
}

}  // namespace beeloop::testing
