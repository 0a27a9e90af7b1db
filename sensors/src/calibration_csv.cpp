#include "beeloop/sensors/calibration_csv.hpp"

#include <charconv>
#include <cmath>
#include <cstring>
#include <fstream>
#include <istream>
#include <ostream>
#include <string_view>
#include <unordered_map>

#include "beeloop/core/regular_file.hpp"

namespace beeloop::sensors {
namespace {

std::string Quote(std::string_view s) { return "'" + std::string(s) + "'"; }

std::string Hex(unsigned char byte) {
  constexpr char kDigits[] = "0123456789abcdef";
  return {kDigits[byte >> 4], kDigits[byte & 0xF]};
}

std::uint8_t ParseChannel(std::string_view field, const char* name, const std::string& source,
                          std::size_t line) {
  unsigned value = 0;
  const char* end = field.data() + field.size();
  const auto [ptr, ec] = std::from_chars(field.data(), end, value);
  if (field.empty() || ec != std::errc() || ptr != end || value > 255) {
    throw CalibrationCsvError(
        source, line,
        std::string("column '") + name + "': expected an integer 0..255, found " + Quote(field));
  }
  return static_cast<std::uint8_t>(value);
}

double ParseResponse(std::string_view field, const std::string& source, std::size_t line) {
  double value = 0.0;
  const char* end = field.data() + field.size();
  const auto [ptr, ec] = std::from_chars(field.data(), end, value, std::chars_format::general);
  if (field.empty() || ec != std::errc() || ptr != end || !std::isfinite(value) || value < 0.0 ||
      value > 255.0) {
    throw CalibrationCsvError(
        source, line,
        "column 'response': expected a number in [0, 255] ADC codes, found " + Quote(field));
  }
  return value;
}

bool IsKey(std::string_view key) {
  if (key.empty()) return false;
  for (char c : key) {
    if (!((c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '_')) return false;
  }
  return true;
}

/// Index of the first control byte (below 0x20, or DEL) in `value`, or npos.
std::size_t FirstControlByte(std::string_view value) {
  for (std::size_t i = 0; i < value.size(); ++i) {
    const auto c = static_cast<unsigned char>(value[i]);
    if (c < 0x20 || c == 0x7F) return i;
  }
  return std::string_view::npos;
}

bool IsOneLine(std::string_view value) { return FirstControlByte(value) == std::string_view::npos; }

}  // namespace

const std::string* CalibrationMetadata::Find(std::string_view key) const {
  for (const auto& [k, v] : entries) {
    if (k == key) return &v;
  }
  return nullptr;
}

void CalibrationMetadata::Add(std::string key, std::string value) {
  if (!IsKey(key)) {
    throw std::invalid_argument("CalibrationMetadata: expected a key of [a-z0-9_]+, found " +
                                Quote(key));
  }
  if (Find(key) != nullptr) {
    throw std::invalid_argument("CalibrationMetadata: key " + Quote(key) + " given twice");
  }
  if (!IsOneLine(value)) {
    throw std::invalid_argument("CalibrationMetadata: the value of " + Quote(key) +
                                " must be one line of printable text");
  }
  entries.emplace_back(std::move(key), std::move(value));
}

std::vector<CalibrationSample> ParseCalibrationCsv(std::istream& in, const std::string& source_name,
                                                   CalibrationMetadata* metadata,
                                                   bool require_rows) {
  CalibrationMetadata local_metadata;
  std::vector<CalibrationSample> samples;
  std::unordered_map<std::uint32_t, std::size_t> first_line_of_colour;
  std::string text;
  std::size_t line_number = 0;
  bool saw_blank = false;
  bool saw_header = false;
  std::size_t blank_line = 0;
  while (std::getline(in, text)) {
    ++line_number;
    if (!text.empty() && text.back() == '\r') text.pop_back();
    if (text.empty()) {
      // A blank line is only fine as the very end of the file; remember it
      // and complain if anything follows.
      if (!saw_blank) blank_line = line_number;
      saw_blank = true;
      continue;
    }
    if (saw_blank) {
      throw CalibrationCsvError(source_name, blank_line,
                                "expected a row 'r,g,b,response', found an empty line");
    }
    if (!saw_header && text.starts_with('#')) {
      // "# key: value"
      const std::size_t colon = text.find(": ");
      const bool shaped = text.starts_with("# ") && colon != std::string::npos;
      const std::string key = shaped ? text.substr(2, colon - 2) : std::string();
      if (!shaped || !IsKey(key)) {
        throw CalibrationCsvError(source_name, line_number,
                                  "expected a metadata line '# key: value' with a key of "
                                  "[a-z0-9_]+, found " +
                                      Quote(text));
      }
      if (local_metadata.Find(key) != nullptr) {
        throw CalibrationCsvError(source_name, line_number,
                                  "metadata key " + Quote(key) + " given twice");
      }
      std::string value = text.substr(colon + 2);
      // The rule of CalibrationMetadata::Add(): a value is one line of
      // printable text. A stray '\r' or other control byte would not survive
      // WriteCalibrationCsv() and a second parse (the fuzzer found "x\r\r").
      if (const std::size_t bad = FirstControlByte(value); bad != std::string_view::npos) {
        throw CalibrationCsvError(
            source_name, line_number,
            "metadata key " + Quote(key) +
                ": expected a value of printable text, found control byte 0x" +
                Hex(static_cast<unsigned char>(value[bad])) + " at column " +
                std::to_string(colon + 3 + bad));
      }
      local_metadata.entries.emplace_back(key, std::move(value));
      continue;
    }
    if (!saw_header) {
      if (text != "r,g,b,response") {
        throw CalibrationCsvError(source_name, line_number,
                                  "expected the header 'r,g,b,response', found " + Quote(text));
      }
      saw_header = true;
      continue;
    }
    std::string_view fields[4];
    std::size_t count = 0;
    std::string_view rest(text);
    while (true) {
      const std::size_t comma = rest.find(',');
      if (count < 4) fields[count] = rest.substr(0, comma);
      ++count;
      if (comma == std::string_view::npos) break;
      rest.remove_prefix(comma + 1);
    }
    if (count != 4) {
      throw CalibrationCsvError(source_name, line_number,
                                "expected 4 fields 'r,g,b,response', found " +
                                    std::to_string(count) + " in " + Quote(text));
    }
    CalibrationSample s;
    s.r = ParseChannel(fields[0], "r", source_name, line_number);
    s.g = ParseChannel(fields[1], "g", source_name, line_number);
    s.b = ParseChannel(fields[2], "b", source_name, line_number);
    s.response_codes = ParseResponse(fields[3], source_name, line_number);
    const auto key = static_cast<std::uint32_t>(IntensityLut::Index(s.r, s.g, s.b));
    const auto [it, inserted] = first_line_of_colour.emplace(key, line_number);
    if (!inserted) {
      throw CalibrationCsvError(source_name, line_number,
                                "duplicate colour (" + std::to_string(s.r) + ", " +
                                    std::to_string(s.g) + ", " + std::to_string(s.b) +
                                    "), first given on line " + std::to_string(it->second) +
                                    "; average repeated measurements into one row");
    }
    samples.push_back(s);
  }
  if (in.bad()) throw CalibrationCsvError(source_name, line_number + 1, "read error");
  if (!saw_header) {
    throw CalibrationCsvError(source_name, line_number + 1,
                              std::string("expected the header 'r,g,b,response', found ") +
                                  (line_number == 0 ? "an empty file" : "the end of the file"));
  }
  if (samples.empty() && require_rows) {
    throw CalibrationCsvError(source_name, line_number + 1,
                              "expected at least one sample row, found none");
  }
  if (metadata != nullptr) *metadata = std::move(local_metadata);
  return samples;
}

std::vector<CalibrationSample> ReadCalibrationCsv(const std::filesystem::path& path,
                                                  CalibrationMetadata* metadata) {
  if (const auto why = NotARegularFile(path)) {
    throw std::runtime_error("ReadCalibrationCsv: cannot open '" + path.string() + "': " + *why);
  }
  std::ifstream in(path);
  if (!in) {
    throw std::runtime_error("ReadCalibrationCsv: cannot open '" + path.string() +
                             "': " + std::strerror(errno));
  }
  return ParseCalibrationCsv(in, path.string(), metadata);
}

void WriteCalibrationCsv(std::ostream& out, std::span<const CalibrationSample> samples,
                         const CalibrationMetadata& metadata) {
  for (const auto& [key, value] : metadata.entries) out << "# " << key << ": " << value << '\n';
  out << "r,g,b,response\n";
  char buf[64];
  for (const CalibrationSample& s : samples) {
    const auto result = std::to_chars(buf, buf + sizeof buf, s.response_codes);
    out << int{s.r} << ',' << int{s.g} << ',' << int{s.b} << ','
        << std::string_view(buf, static_cast<std::size_t>(result.ptr - buf)) << '\n';
  }
}

void WriteCalibrationCsv(const std::filesystem::path& path,
                         std::span<const CalibrationSample> samples,
                         const CalibrationMetadata& metadata) {
  std::ofstream out(path);
  if (!out) {
    throw std::runtime_error("WriteCalibrationCsv: cannot create '" + path.string() +
                             "': " + std::strerror(errno));
  }
  WriteCalibrationCsv(out, samples, metadata);
  out.flush();
  if (!out)
    throw std::runtime_error("WriteCalibrationCsv: write failed for '" + path.string() + "'");
}

}  // namespace beeloop::sensors
