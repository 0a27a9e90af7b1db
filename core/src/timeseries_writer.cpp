#include "timeseries_writer.hpp"

#include <fcntl.h>
#include <fmt/format.h>
#include <time.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstring>

#include "beeloop/core/errors.hpp"
#include "monotonic_clock.hpp"

namespace beeloop::detail {

namespace {

constexpr std::size_t kFlushBytes = 64 * 1024;

}  // namespace

std::string FormatNumber(double v) {
  if (std::isnan(v)) return "nan";
  return fmt::format("{}", v);
}

TimeSeriesWriter::TimeSeriesWriter(const std::filesystem::path& dir,
                                   const std::vector<std::string>& columns, double flush_every_s)
    : dir_(dir), column_count_(columns.size()), flush_every_s_(flush_every_s) {
  const std::string path = (dir_ / kPartialName).string();
  fd_ = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd_ < 0) throw Error(fmt::format("cannot create {}: {}", path, std::strerror(errno)));
  buffer_ = fmt::format("{}\n", fmt::join(columns, ","));
  buffer_.reserve(kFlushBytes + 4096);
  last_flush_s_ = MonotonicNow();
  Flush();
}

TimeSeriesWriter::~TimeSeriesWriter() {
  if (fd_ < 0) return;
  // Not finished (an exception is on its way): keep what we have on disk.
  try {
    Flush();
  } catch (...) {
  }
  ::close(fd_);
}

void TimeSeriesWriter::Append(const double* values) {
  for (std::size_t c = 0; c < column_count_; ++c) {
    if (c) buffer_ += ',';
    buffer_ += FormatNumber(values[c]);
  }
  buffer_ += '\n';
  ++rows_;
  if (buffer_.size() >= kFlushBytes) {
    Flush();
  } else if (flush_every_s_ > 0 && (rows_ & 15) == 0) {
    const double now = MonotonicNow();
    if (now - last_flush_s_ >= flush_every_s_) Flush();
  }
}

void TimeSeriesWriter::Flush() {
  const char* p = buffer_.data();
  std::size_t left = buffer_.size();
  while (left > 0) {
    const ssize_t n = ::write(fd_, p, left);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      throw Error(
          fmt::format("cannot write {}: {}", (dir_ / kPartialName).string(), std::strerror(errno)));
    }
    p += n;
    left -= static_cast<std::size_t>(n);
  }
  buffer_.clear();
  last_flush_s_ = MonotonicNow();
}

void TimeSeriesWriter::Finish() {
  Flush();
  const int sync_error = ::fsync(fd_) != 0 ? errno : 0;
  const int close_error = ::close(fd_) != 0 ? errno : 0;
  fd_ = -1;
  const std::filesystem::path partial = dir_ / kPartialName;
  if (sync_error != 0 || close_error != 0) {
    throw Error(fmt::format("cannot flush {}: {}", partial.string(),
                            std::strerror(sync_error != 0 ? sync_error : close_error)));
  }
  const std::filesystem::path final_path = dir_ / kFinalName;
  if (::rename(partial.c_str(), final_path.c_str()) != 0) {
    throw Error(fmt::format("cannot rename {} to {}: {}", partial.string(), final_path.string(),
                            std::strerror(errno)));
  }
}

}  // namespace beeloop::detail
