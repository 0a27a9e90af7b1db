#pragma once
/// The record of a colour capture in progress, `OUTPUT.partial`: the
/// capture's settings as `# key: value` lines, then one `r,g,b,response` row
/// per colour measured, appended and flushed as it is measured. A capture
/// that is killed continues from it; one that finishes writes OUTPUT
/// atomically and removes it. docs/hardware.md, "Calibration on the bench".

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "beeloop/sensors/calibration_csv.hpp"
#include "beeloop/sensors/colour_grid.hpp"

namespace beeloop::centeye_firefly {

class CaptureJournal {
 public:
  /// Continues the journal at `path` if there is one, else starts it.
  /// `settings` are the lines that must match on resume (binning, frames,
  /// the rule...); `captured_utc` is written when a journal starts and kept
  /// from the journal's first run when a later run resumes it. A row cut short by a kill is
  /// dropped. Throws beeloop::ConfigError naming the file and line when the
  /// journal was made with other settings or is damaged.
  CaptureJournal(std::filesystem::path path, const sensors::CalibrationMetadata& settings,
                 const std::string& captured_utc);
  ~CaptureJournal();
  CaptureJournal(const CaptureJournal&) = delete;
  CaptureJournal& operator=(const CaptureJournal&) = delete;

  /// Rows that earlier runs of the capture measured.
  [[nodiscard]] const std::vector<sensors::CalibrationSample>& resumed() const { return resumed_; }
  /// The capture's start, from the journal's first run.
  [[nodiscard]] const std::string& captured_utc() const { return captured_utc_; }

  /// Appends one row with a single write(2) (a kill leaves whole rows, or
  /// one partial row that the next Open drops); fsyncs at most every 2 s.
  /// Throws beeloop::Error naming the file on a failed write.
  void Append(const sensors::Colour& colour, double response_codes);
  /// Closes and removes the journal (after the output has been written).
  void Remove();

 private:
  std::filesystem::path path_;
  int fd_ = -1;
  double last_sync_s_ = 0;
  std::string captured_utc_;
  std::vector<sensors::CalibrationSample> resumed_;
};

}  // namespace beeloop::centeye_firefly
