#include "beeloop/core/frame_log.hpp"

#include <fcntl.h>
#include <fmt/format.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <bit>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <limits>

#include "beeloop/core/errors.hpp"

namespace beeloop {

namespace {

static_assert(std::endian::native == std::endian::little,
              "frames.bfl is little-endian; this writer copies native fields");

constexpr char kMagic[8] = {'B', 'L', 'F', 'R', 'A', 'M', 'E', 'S'};
constexpr char kRecordMagic[4] = {'F', 'R', 'E', 'C'};
/// Version 3 (beeloop 1.0) records the 3-D attitude and torque, and the
/// attitude the flow was given in the sensor's axes; version 2 (the same
/// without that: the sensor's axes were the body's) and version 1 (0.x,
/// planar: psi, psi', one torque) are still read.
constexpr std::uint32_t kVersion = 3;
constexpr std::uint32_t kNoFrameAttitudeVersion = 2;
constexpr std::uint32_t kPlanarVersion = 1;
constexpr std::size_t kHeaderBytes = 64;
constexpr std::size_t kFlushBytes = 1 << 20;
/// The largest image a record may hold (the chip's 128 x 256 is 32 KiB).
constexpr std::uint32_t kMaxSide = 4096;

// Offsets of the header's fields.
constexpr std::size_t kHeaderVersion = 8, kHeaderSize = 12, kHeaderWidth = 16, kHeaderHeight = 20,
                      kHeaderPeriod = 24, kHeaderCount = 32, kHeaderIndex = 40, kHeaderFocalX = 48,
                      kHeaderFocalY = 56;
// Offsets of a record head's fields, the same in both versions.
constexpr std::size_t kRecPhase = 4, kRecFresh = 5, kRecIndex = 8, kRecTime = 16, kRecExposure = 24;
/// Where the rest of a record head's fields are, by version.
struct RecordLayout {
  std::size_t head_bytes;
  std::size_t flow_x, flow_y, confidence, valid, pixels, thrust;
  // Versions 2 and 3: quaternion w, x, y, z, rates x, y, z, the planar psi, torques x, y, z
  // (8 bytes apart).
  std::size_t orientation, rates, planar_psi, torque;
  // Version 1: psi, psi' and the torque about z_b.
  std::size_t psi, psidot, torque_z;
  // Version 3: the frame's attitude, laid out as the controller's (0: none).
  std::size_t frame_attitude;
};
constexpr RecordLayout kLayout{224, 96, 104, 112, 120, 124, 128, 32, 64, 88, 136, 0, 0, 0, 160};
constexpr RecordLayout kNoFrameAttitudeLayout{160, 96, 104, 112, 120, 124, 128, 32,
                                              64,  88, 136, 0,   0,   0,   0};
constexpr RecordLayout kPlanarLayout{96, 48, 56, 64, 72, 76, 80, 0, 0, 0, 0, 32, 40, 88, 0};

const RecordLayout& LayoutOf(std::uint32_t version) {
  return version == kVersion                  ? kLayout
         : version == kNoFrameAttitudeVersion ? kNoFrameAttitudeLayout
                                              : kPlanarLayout;
}
constexpr std::size_t kRecordHeadBytes = kLayout.head_bytes;

template <typename T>
void Put(char* base, std::size_t offset, T value) {
  std::memcpy(base + offset, &value, sizeof value);
}

template <typename T>
T Get(const char* base, std::size_t offset) {
  T value;
  std::memcpy(&value, base + offset, sizeof value);
  return value;
}

std::size_t Padded(std::size_t n) { return (n + 7) & ~std::size_t{7}; }

/// An attitude as eight f64 from `offset`: quaternion w, x, y, z, rates x, y, z, planar psi.
void PutAttitude(char* base, std::size_t offset, const Attitude& a) {
  const Quaternion& q = a.orientation;
  const Vec3& w = a.angular_velocity_radps;
  const double numbers[] = {q.w, q.x, q.y, q.z, w.x, w.y, w.z, a.planar_psi_rad};
  for (std::size_t i = 0; i < 8; ++i) Put<double>(base, offset + 8 * i, numbers[i]);
}
Attitude GetAttitude(const char* base, std::size_t offset) {
  const auto at = [&](std::size_t k) { return Get<double>(base, offset + 8 * k); };
  return {{at(0), at(1), at(2), at(3)}, {at(4), at(5), at(6)}, at(7)};
}

}  // namespace

const char* ToString(FramePhase phase) {
  switch (phase) {
    case FramePhase::kLoop:
      return "loop";
    case FramePhase::kCalibrationLateral:
      return "calibration_h";
    case FramePhase::kCalibrationVertical:
      return "calibration_v";
    case FramePhase::kCalibrationYaw:
      return "calibration_yaw";
  }
  return "unknown";
}

FrameLogWriter::FrameLogWriter(const std::filesystem::path& path, double loop_period_s)
    : path_(path), loop_period_s_(loop_period_s) {
  fd_ = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd_ < 0)
    throw Error(fmt::format("cannot create {}: {}", path.string(), std::strerror(errno)));
  char header[kHeaderBytes] = {};
  std::memcpy(header, kMagic, sizeof kMagic);
  Put<std::uint32_t>(header, kHeaderVersion, kVersion);
  Put<std::uint32_t>(header, kHeaderSize, kHeaderBytes);
  Put<double>(header, kHeaderPeriod, loop_period_s);
  buffer_.reserve(kFlushBytes + 64 * 1024);
  Write(header, sizeof header);
}

FrameLogWriter::~FrameLogWriter() {
  if (fd_ < 0) return;
  // Not finished (an exception is on its way): keep the whole records written
  // so far; the reader walks a file without an index.
  try {
    Flush();
  } catch (...) {
  }
  ::close(fd_);
}

void FrameLogWriter::Write(const void* data, std::size_t size) {
  buffer_.append(static_cast<const char*>(data), size);
  written_ += size;
}

void FrameLogWriter::Flush() {
  if (failed_) return;  // the file's end is unknown: write nothing more
  const char* p = buffer_.data();
  std::size_t left = buffer_.size();
  while (left > 0) {
    const ssize_t n = ::write(fd_, p, left);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      // Whatever part reached the file stays there, once: the log ends at the
      // last whole record and the reader walks it (no index is written).
      const int err = n < 0 ? errno : ENOSPC;
      buffer_.clear();
      failed_ = true;
      throw Error(fmt::format("cannot write {}: {}", path_.string(), std::strerror(err)));
    }
    p += n;
    left -= static_cast<std::size_t>(n);
  }
  buffer_.clear();
}

void FrameLogWriter::Append(FramePhase phase, std::int64_t index, const SensorFrame& frame,
                            const Attitude& attitude, const FlowEstimate& flow,
                            const Command& command) {
  const Image& image = frame.image;
  // A frame whose pixels stayed on the device is recorded as one without pixels.
  const bool fresh = frame.fresh && !frame.image_on_device && !image.empty();
  if (fresh) {
    if (image.channels() != 1) {
      throw Error(fmt::format("{}: expected 1-channel sensor frames, found {} channels",
                              path_.string(), image.channels()));
    }
    if (width_ == 0) {
      if (image.width() > static_cast<int>(kMaxSide) ||
          image.height() > static_cast<int>(kMaxSide)) {
        throw Error(fmt::format("{}: frames of {}x{} px: a frame log holds at most {}x{}",
                                path_.string(), image.width(), image.height(), kMaxSide, kMaxSide));
      }
      width_ = image.width();
      height_ = image.height();
      // 0 for unknown (logs before 0.3 have zeros there too).
      focal_x_px_ = std::isfinite(frame.focal_x_px) ? frame.focal_x_px : 0.0;
      focal_y_px_ = std::isfinite(frame.focal_y_px) ? frame.focal_y_px : 0.0;
      // The size goes into the header now, so that a log the run never
      // finishes can still be read.
      Flush();
      char size[8];
      Put<std::uint32_t>(size, 0, static_cast<std::uint32_t>(width_));
      Put<std::uint32_t>(size, 4, static_cast<std::uint32_t>(height_));
      char focal[16];
      Put<double>(focal, 0, focal_x_px_);
      Put<double>(focal, 8, focal_y_px_);
      if (::pwrite(fd_, size, sizeof size, kHeaderWidth) != static_cast<ssize_t>(sizeof size) ||
          ::pwrite(fd_, focal, sizeof focal, kHeaderFocalX) != static_cast<ssize_t>(sizeof focal)) {
        throw Error(fmt::format("cannot write {}: {}", path_.string(), std::strerror(errno)));
      }
    } else if (image.width() != width_ || image.height() != height_) {
      throw Error(fmt::format("{}: frame {} is {}x{}, the log's frames are {}x{}", path_.string(),
                              offsets_.size(), image.width(), image.height(), width_, height_));
    }
  }
  const std::size_t pixels = fresh ? image.size_bytes() : 0;
  char head[kRecordHeadBytes] = {};
  std::memcpy(head, kRecordMagic, sizeof kRecordMagic);
  Put<std::uint8_t>(head, kRecPhase, static_cast<std::uint8_t>(phase));
  Put<std::uint8_t>(head, kRecFresh, fresh ? 1 : 0);
  Put<std::int64_t>(head, kRecIndex, index);
  Put<double>(head, kRecTime, frame.time_s);
  Put<double>(head, kRecExposure, frame.exposure_time_s);
  static_assert(kLayout.planar_psi == kLayout.orientation + 56);
  PutAttitude(head, kLayout.orientation, attitude);
  PutAttitude(head, kLayout.frame_attitude, frame.attitude);
  const Vec3& torque = command.torque_body_Nm;
  Put<double>(head, kLayout.flow_x, flow.flow_x_px_per_s);
  Put<double>(head, kLayout.flow_y, flow.flow_y_px_per_s);
  Put<double>(head, kLayout.confidence, flow.confidence);
  Put<std::int32_t>(head, kLayout.valid, flow.valid_pixels);
  Put<std::uint32_t>(head, kLayout.pixels, static_cast<std::uint32_t>(pixels));
  Put<double>(head, kLayout.thrust, command.thrust_N);
  Put<double>(head, kLayout.torque, torque.x);
  Put<double>(head, kLayout.torque + 8, torque.y);
  Put<double>(head, kLayout.torque + 16, torque.z);
  offsets_.push_back(written_);
  Write(head, sizeof head);
  if (pixels > 0) {
    Write(image.data(), pixels);
    static constexpr char kZeros[8] = {};
    Write(kZeros, Padded(pixels) - pixels);
  }
  if (buffer_.size() >= kFlushBytes) Flush();
}

void FrameLogWriter::Finish() {
  if (fd_ < 0) return;
  if (failed_) {
    ::close(fd_);
    fd_ = -1;
    throw Error(
        fmt::format("{}: not finished: an earlier write failed (the records before it "
                    "are kept, without an index)",
                    path_.string()));
  }
  const std::uint64_t index_offset = written_;
  Write(offsets_.data(), offsets_.size() * sizeof(std::uint64_t));
  Flush();
  char fields[kHeaderBytes - kHeaderWidth] = {};
  Put<std::uint32_t>(fields, kHeaderWidth - kHeaderWidth, static_cast<std::uint32_t>(width_));
  Put<std::uint32_t>(fields, kHeaderHeight - kHeaderWidth, static_cast<std::uint32_t>(height_));
  Put<double>(fields, kHeaderPeriod - kHeaderWidth, loop_period_s_);
  Put<std::uint64_t>(fields, kHeaderCount - kHeaderWidth, offsets_.size());
  Put<std::uint64_t>(fields, kHeaderIndex - kHeaderWidth, index_offset);
  Put<double>(fields, kHeaderFocalX - kHeaderWidth, focal_x_px_);
  Put<double>(fields, kHeaderFocalY - kHeaderWidth, focal_y_px_);
  // The count and index go in last, after the records are on disk: a crash
  // before this leaves a file the reader walks instead.
  if (::fsync(fd_) != 0 ||
      ::pwrite(fd_, fields, sizeof fields, kHeaderWidth) != static_cast<ssize_t>(sizeof fields) ||
      ::fsync(fd_) != 0) {
    const int err = errno;
    ::close(fd_);
    fd_ = -1;
    throw Error(fmt::format("cannot finish {}: {}", path_.string(), std::strerror(err)));
  }
  ::close(fd_);
  fd_ = -1;
}

FrameLogReader::FrameLogReader(const std::filesystem::path& path) : path_(path) {
  // Mapped, not read: a bench recording from the chip is hundreds of MiB.
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) {
    throw ConfigError(fmt::format("{}: cannot open: {}", path.string(), std::strerror(errno)));
  }
  struct stat st {};
  if (::fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
    ::close(fd);
    throw ConfigError(fmt::format("{}: expected a regular file", path.string()));
  }
  size_ = static_cast<std::size_t>(st.st_size);
  if (size_ > 0) {
    void* map = ::mmap(nullptr, size_, PROT_READ, MAP_PRIVATE, fd, 0);
    if (map == MAP_FAILED) {
      const int err = errno;
      ::close(fd);
      throw ConfigError(fmt::format("{}: cannot map: {}", path.string(), std::strerror(err)));
    }
    data_ = static_cast<const char*>(map);
  }
  ::close(fd);
  try {
    Index();
  } catch (...) {
    if (data_ != nullptr) ::munmap(const_cast<char*>(data_), size_);
    throw;
  }
}

void FrameLogReader::Index() {
  const std::filesystem::path& path = path_;
  const char* b = data_;
  const std::size_t size = size_;
  auto bad = [&](std::size_t offset, const std::string& what) {
    return ConfigError(fmt::format("{}: byte {}: {}", path.string(), offset, what));
  };
  if (size < kHeaderBytes || std::memcmp(b, kMagic, sizeof kMagic) != 0) {
    throw bad(0, fmt::format("expected a beeloop frame log (magic \"BLFRAMES\", {} bytes of "
                             "header), found {}",
                             kHeaderBytes, size < kHeaderBytes ? "a shorter file" : "other bytes"));
  }
  version_ = Get<std::uint32_t>(b, kHeaderVersion);
  if (version_ != kVersion && version_ != kNoFrameAttitudeVersion && version_ != kPlanarVersion) {
    throw bad(kHeaderVersion,
              fmt::format("expected version {} (or {}, without the frame's own attitude, or {}, "
                          "a planar log of beeloop 0.x), found {}",
                          kVersion, kNoFrameAttitudeVersion, kPlanarVersion, version_));
  }
  const RecordLayout& layout = LayoutOf(version_);
  if (const auto h = Get<std::uint32_t>(b, kHeaderSize); h != kHeaderBytes) {
    throw bad(kHeaderSize, fmt::format("expected a header of {} bytes, found {}", kHeaderBytes, h));
  }
  const auto width = Get<std::uint32_t>(b, kHeaderWidth);
  const auto height = Get<std::uint32_t>(b, kHeaderHeight);
  loop_period_s_ = Get<double>(b, kHeaderPeriod);
  const auto count = Get<std::uint64_t>(b, kHeaderCount);
  const auto index = Get<std::uint64_t>(b, kHeaderIndex);
  if (width > kMaxSide || height > kMaxSide) {
    throw bad(kHeaderWidth, fmt::format("expected an image of at most {0}x{0}, found {1}x{2}",
                                        kMaxSide, width, height));
  }
  width_ = static_cast<int>(width);
  height_ = static_cast<int>(height);
  const auto known = [](double f) {
    return std::isfinite(f) && f > 0 ? f : std::numeric_limits<double>::quiet_NaN();
  };
  focal_x_px_ = known(Get<double>(b, kHeaderFocalX));
  focal_y_px_ = known(Get<double>(b, kHeaderFocalY));

  // Where the records end: at the index, or at the end of an unfinished file.
  const std::size_t end = index != 0 && index <= size ? static_cast<std::size_t>(index) : size;
  // One record's bounds; its size including pixels and padding.
  auto check_record = [&](std::uint64_t offset, bool walking) -> std::size_t {
    if (offset < kHeaderBytes || offset > end || end - offset < layout.head_bytes) {
      if (walking) return 0;
      throw bad(offset, "expected a record here, found the end of the file");
    }
    const char* r = b + offset;
    if (std::memcmp(r, kRecordMagic, sizeof kRecordMagic) != 0) {
      if (walking) return 0;
      throw bad(offset, "expected a record (\"FREC\"), found other bytes");
    }
    const auto pixels = Get<std::uint32_t>(r, layout.pixels);
    const auto fresh = Get<std::uint8_t>(r, kRecFresh);
    const auto phase = Get<std::uint8_t>(r, kRecPhase);
    const std::size_t expected = fresh ? static_cast<std::size_t>(width) * height : 0;
    if (phase >= kFramePhaseCount || fresh > 1 || pixels != expected || (fresh && expected == 0)) {
      if (walking) return 0;
      throw bad(offset, fmt::format("expected a record of phase < {}, fresh 0 or 1 and {} pixel "
                                    "bytes, found phase {}, fresh {} and {} bytes",
                                    kFramePhaseCount, expected, phase, fresh, pixels));
    }
    const std::size_t total = layout.head_bytes + Padded(pixels);
    if (end - offset < total) {
      if (walking) return 0;
      throw bad(offset, fmt::format("expected a record of {} bytes, found {} to the end of the "
                                    "records",
                                    total, end - offset));
    }
    return total;
  };

  if (index != 0) {
    if (index < kHeaderBytes || index > size || (size - index) / 8 != count ||
        (size - index) % 8 != 0) {
      throw bad(kHeaderCount, fmt::format("expected an index of {} records at byte {} ending the "
                                          "file, found a file of {} bytes",
                                          count, index, size));
    }
    offsets_.resize(count);
    std::memcpy(offsets_.data(), b + index, count * sizeof(std::uint64_t));
    std::uint64_t next = kHeaderBytes;  // records follow each other, in order
    for (std::size_t i = 0; i < offsets_.size(); ++i) {
      const std::uint64_t offset = offsets_[i];
      if (offset < next) {
        throw bad(index + 8 * i,
                  fmt::format("expected record {} at byte {} or later, found {}", i, next, offset));
      }
      next = offset + check_record(offset, false);
    }
    complete_ = true;
  } else {
    // An unfinished log (the run was killed): walk the records and keep
    // each whole one. The image size went into the header with the first frame.
    for (std::uint64_t offset = kHeaderBytes;;) {
      const std::size_t n = check_record(offset, true);
      if (n == 0) break;
      offsets_.push_back(offset);
      offset += n;
    }
  }
}

FrameLogReader::~FrameLogReader() {
  if (data_ != nullptr) ::munmap(const_cast<char*>(data_), size_);
}

FrameRecord FrameLogReader::Read(std::size_t i) const {
  const char* r = data_ + offsets_.at(i);
  FrameRecord out;
  out.phase = static_cast<FramePhase>(Get<std::uint8_t>(r, kRecPhase));
  out.index = Get<std::int64_t>(r, kRecIndex);
  out.frame.fresh = Get<std::uint8_t>(r, kRecFresh) != 0;
  out.frame.time_s = Get<double>(r, kRecTime);
  out.frame.exposure_time_s = Get<double>(r, kRecExposure);
  const RecordLayout& layout = LayoutOf(version_);
  if (version_ != kPlanarVersion) {
    out.attitude = GetAttitude(r, layout.orientation);
    out.command.torque_body_Nm = {Get<double>(r, layout.torque), Get<double>(r, layout.torque + 8),
                                  Get<double>(r, layout.torque + 16)};
  } else {
    // A planar log: psi about z_b from the hover attitude (docs/frames.md).
    const double psi = Get<double>(r, layout.psi);
    out.attitude = std::isfinite(psi) ? Attitude::Planar(psi, Get<double>(r, layout.psidot))
                                      : Attitude::Unknown();
    out.command.torque_body_Nm = {0, 0, Get<double>(r, layout.torque_z)};
  }
  // What the scheduler handed the flow plugin with this frame: in the
  // sensor's axes (version 3); before, the controller's.
  out.frame.attitude =
      layout.frame_attitude != 0 ? GetAttitude(r, layout.frame_attitude) : out.attitude;
  out.frame.focal_x_px = focal_x_px_;
  out.frame.focal_y_px = focal_y_px_;
  out.flow.time_s = out.frame.time_s;
  out.flow.flow_x_px_per_s = Get<double>(r, layout.flow_x);
  out.flow.flow_y_px_per_s = Get<double>(r, layout.flow_y);
  out.flow.confidence = Get<double>(r, layout.confidence);
  out.flow.valid_pixels = Get<std::int32_t>(r, layout.valid);
  out.command.thrust_N = Get<double>(r, layout.thrust);
  if (out.frame.fresh) {
    out.frame.image = Image(width_, height_, 1);
    std::memcpy(out.frame.image.data(), r + layout.head_bytes, out.frame.image.size_bytes());
  }
  return out;
}

}  // namespace beeloop
