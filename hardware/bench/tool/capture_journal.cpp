#include "capture_journal.hpp"

#include <fcntl.h>
#include <fmt/format.h>
#include <unistd.h>

#include <cerrno>
#include <charconv>
#include <cstring>
#include <fstream>
#include <sstream>

#include "beeloop/core/atomic_file.hpp"
#include "beeloop/core/errors.hpp"
#include "beeloop/hardware/serial_port.hpp"

namespace beeloop::centeye_firefly {
namespace {

constexpr const char* kJournalKey = "beeloop_capture_journal";
constexpr double kSyncInterval_s = 2.0;

[[noreturn]] void IoError(const std::filesystem::path& path, const char* what) {
  throw beeloop::Error(fmt::format("{}: {}: {}", path.string(), what, std::strerror(errno)));
}

}  // namespace

CaptureJournal::CaptureJournal(std::filesystem::path path,
                               const sensors::CalibrationMetadata& settings,
                               const std::string& captured_utc)
    : path_(std::move(path)) {
  std::error_code ec;
  const bool resuming = std::filesystem::exists(path_, ec);
  if (resuming) {
    if (!std::filesystem::is_regular_file(path_, ec)) {
      throw beeloop::ConfigError(fmt::format(
          "{}: expected a capture journal (a regular file), found something else", path_.string()));
    }
    std::ifstream in(path_, std::ios::binary);
    std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    if (!in.eof() && in.fail()) IoError(path_, "cannot read the capture journal");
    // A kill between write(2)s leaves whole rows; a kill inside one (or a
    // full disk) leaves a row without its newline: drop it and carry on.
    const std::size_t end = text.rfind('\n');
    const std::size_t keep = end == std::string::npos ? 0 : end + 1;
    if (keep != text.size()) {
      text.resize(keep);
      if (::truncate(path_.c_str(), static_cast<off_t>(keep)) != 0) {
        IoError(path_, "cannot drop the partial last row of the capture journal");
      }
    }
    std::istringstream rows(text);
    sensors::CalibrationMetadata found;
    try {
      resumed_ = sensors::ParseCalibrationCsv(rows, path_.string(), &found, false);
    } catch (const sensors::CalibrationCsvError& e) {
      throw beeloop::ConfigError(fmt::format(
          "{}\n(the capture journal is damaged: remove it to start the capture afresh)", e.what()));
    }
    if (found.Find(kJournalKey) == nullptr || found.Find("captured_utc") == nullptr) {
      throw beeloop::ConfigError(fmt::format(
          "{}:1: expected a capture journal (a '# {}: 1' line and '# captured_utc'), found "
          "another file; remove it or choose another output",
          path_.string(), kJournalKey));
    }
    for (const auto& [key, value] : settings.entries) {
      const std::string* was = found.Find(key);
      if (was == nullptr || *was != value) {
        throw beeloop::ConfigError(fmt::format(
            "{}: this capture was started with {} '{}', and is now asked for '{}': resume it "
            "with the same settings, or remove the file to start afresh",
            path_.string(), key, was == nullptr ? "(none)" : *was, value));
      }
    }
    captured_utc_ = *found.Find("captured_utc");
  } else {
    captured_utc_ = captured_utc;
    sensors::CalibrationMetadata header;
    header.Add(kJournalKey, "1");
    header.Add("captured_utc", captured_utc_);
    for (const auto& [key, value] : settings.entries) header.Add(key, value);
    std::ostringstream text;
    sensors::WriteCalibrationCsv(text, {}, header);
    // Written whole and synced before it exists under its name: a power cut
    // leaves no journal or a whole one, never an empty file.
    beeloop::WriteFileAtomically(path_, text.str());
  }
  fd_ = ::open(path_.c_str(), O_WRONLY | O_APPEND | O_CLOEXEC);
  if (fd_ < 0) IoError(path_, "cannot open the capture journal for appending");
  last_sync_s_ = hardware::MonotonicSeconds();
}

CaptureJournal::~CaptureJournal() {
  if (fd_ >= 0) {
    (void)::fsync(fd_);
    ::close(fd_);
  }
}

void CaptureJournal::Append(const sensors::Colour& colour, double response_codes) {
  char value[32];
  const auto result = std::to_chars(value, value + sizeof value, response_codes);
  const std::string row =
      fmt::format("{},{},{},{}\n", colour.r, colour.g, colour.b,
                  std::string_view(value, static_cast<std::size_t>(result.ptr - value)));
  std::size_t written = 0;
  while (written < row.size()) {
    const ssize_t n = ::write(fd_, row.data() + written, row.size() - written);
    if (n < 0) {
      if (errno == EINTR) continue;
      IoError(path_, "cannot append to the capture journal");
    }
    written += static_cast<std::size_t>(n);
  }
  const double now = hardware::MonotonicSeconds();
  if (now - last_sync_s_ > kSyncInterval_s) {
    if (::fsync(fd_) != 0) IoError(path_, "cannot sync the capture journal");
    last_sync_s_ = now;
  }
}

void CaptureJournal::Remove() {
  if (fd_ >= 0) {
    ::close(fd_);
    fd_ = -1;
  }
  std::error_code ec;
  std::filesystem::remove(path_, ec);
  if (ec) throw beeloop::Error(fmt::format("{}: cannot remove: {}", path_.string(), ec.message()));
}

}  // namespace beeloop::centeye_firefly
