// libFuzzer target: the calibration CSV parser (ParseCalibrationCsv,
// sensors/src/calibration_csv.cpp), and the write-then-read round trip of
// what it accepts.
//
// The first byte picks require_rows (odd: a capture journal may have no rows);
// the rest is the CSV text. Documented outcome: CalibrationCsvError. Findings:
// any other exception, a crash or sanitizer report, and accepted samples or
// metadata that WriteCalibrationCsv() does not write back as themselves.

#include <cstdint>
#include <sstream>
#include <string>
#include <vector>

#include "beeloop/sensors/calibration_csv.hpp"
#include "fuzz_support.hpp"

namespace sensors = beeloop::sensors;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  const bool require_rows = (data[0] & 1) == 0;
  std::istringstream in(beeloop::fuzz::Text(data + 1, size - 1));
  sensors::CalibrationMetadata metadata;
  std::vector<sensors::CalibrationSample> samples;
  try {
    samples = sensors::ParseCalibrationCsv(in, "fuzz.csv", &metadata, require_rows);
  } catch (const sensors::CalibrationCsvError&) {
    return 0;
  } catch (const std::exception& e) {
    beeloop::fuzz::UndocumentedException(e);
  }
  // What was accepted writes back to a file that reads as the same samples.
  std::ostringstream out;
  sensors::CalibrationMetadata metadata_again;
  std::vector<sensors::CalibrationSample> again;
  try {
    sensors::WriteCalibrationCsv(out, samples, metadata);
    std::istringstream reread(out.str());
    again = sensors::ParseCalibrationCsv(reread, "rewritten.csv", &metadata_again, require_rows);
  } catch (const std::exception& e) {
    beeloop::fuzz::Finding(std::string("an accepted CSV does not round-trip: ") + e.what() +
                           "\n--- rewritten ---\n" + out.str());
  }
  bool same = again.size() == samples.size() && metadata_again.entries == metadata.entries;
  for (std::size_t i = 0; same && i < samples.size(); ++i) {
    same = again[i].r == samples[i].r && again[i].g == samples[i].g && again[i].b == samples[i].b &&
           again[i].response_codes == samples[i].response_codes;
  }
  if (!same) beeloop::fuzz::Finding("rewritten CSV reads differently:\n" + out.str());
  return 0;
}
