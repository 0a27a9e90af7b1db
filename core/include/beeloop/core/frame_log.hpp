#pragma once
/// frames.bfl: every sensor frame of a run with what the loop made of it, in
/// one indexed binary file (`run.record_frames: true`; docs/recording.md,
/// "frames.bfl"). This is how frames from the real chip are kept for
/// developing flow offline: `beeloop replay` runs another flow plugin (and
/// controller) on them, and `replay_benchmark` times a flow plugin on them.
///
/// Layout, little-endian, every field at its natural alignment:
///   header (64 bytes): magic "BLFRAMES", u32 version (2), u32 header size,
///     u32 width, u32 height, f64 loop period (s), u64 record count,
///     u64 index offset, f64 focal length along u and along v (px; 0 when
///     unknown, and in logs before 0.3);
///   records, one per frame, each a fixed 160-byte head then width x height
///     8-bit pixels when the frame is fresh (none when it was lost, or when
///     its pixels stayed on the device: SensorFrame::image_on_device);
///     docs/recording.md has the head's fields. Version 1 (beeloop 0.x, a
///     96-byte head with the planar psi, psi' and one torque) is still read.
///   index: u64 file offset of each record, in order; written last.
/// A run that was killed leaves count and index offset 0: the reader then
/// walks the records from the header on, keeping every whole one.

#include <cstdint>
#include <filesystem>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "beeloop/core/image.hpp"
#include "beeloop/core/types.hpp"

namespace beeloop {

/// When a frame was taken: a loop tick, or one of the calibration pans.
enum class FramePhase : std::uint8_t {
  kLoop = 0,
  kCalibrationLateral = 1,   ///< pan "calibration_h"
  kCalibrationVertical = 2,  ///< pan "calibration_v"
  kCalibrationYaw = 3,       ///< pan "calibration_yaw"
};
inline constexpr int kFramePhaseCount = 4;

/// The pan's name as the scheduler and metadata use it ("loop" for kLoop).
[[nodiscard]] const char* ToString(FramePhase phase);

/// One frame and what the loop made of it.
struct FrameRecord {
  FramePhase phase = FramePhase::kLoop;
  std::int64_t index = 0;  ///< the tick (loop) or the frame number within its pan
  SensorFrame frame;       ///< image empty when not fresh
  Attitude attitude;       ///< the controller's attitude input (loop); the pose's (pans)
  FlowEstimate flow;       ///< the flow the loop used (held when not fresh)
  /// The controller's command at this tick; NaN in pans.
  Command command{std::numeric_limits<double>::quiet_NaN(),
                  std::numeric_limits<double>::quiet_NaN()};
};

/// Streams frames.bfl while a run goes.
/// The frame log of a sensor of `sensors:` after the first (the first's is
/// FrameLogWriter::kFileName): `frames-NAME.bfl`, its frames on its own ticks.
[[nodiscard]] inline std::string ChannelFrameLogName(const std::string& sensor) {
  return "frames-" + sensor + ".bfl";
}

class FrameLogWriter {
 public:
  static constexpr const char* kFileName = "frames.bfl";

  /// Creates `path`. Throws Error when it cannot be created.
  FrameLogWriter(const std::filesystem::path& path, double loop_period_s);
  FrameLogWriter(const FrameLogWriter&) = delete;
  FrameLogWriter& operator=(const FrameLogWriter&) = delete;
  ~FrameLogWriter();

  /// Appends one record (no pixels when `frame` is not fresh or its image
  /// stayed on the device; such a record reads back as not fresh). The first
  /// fresh frame fixes the image size; a later frame of another size, or
  /// with more than one channel, is an Error.
  void Append(FramePhase phase, std::int64_t index, const SensorFrame& frame,
              const Attitude& attitude, const FlowEstimate& flow, const Command& command);
  void Append(const FrameRecord& r) {
    Append(r.phase, r.index, r.frame, r.attitude, r.flow, r.command);
  }
  /// Writes the index and the header's count, fsyncs and closes. Throws Error.
  void Finish();
  [[nodiscard]] std::size_t records() const { return offsets_.size(); }

 private:
  void Write(const void* data, std::size_t size);
  void Flush();

  std::filesystem::path path_;
  int fd_ = -1;
  std::string buffer_;
  std::uint64_t written_ = 0;  ///< bytes in the file plus the buffer
  std::vector<std::uint64_t> offsets_;
  int width_ = 0;
  int height_ = 0;
  double focal_x_px_ = 0;  ///< the frames' focal lengths, 0 (writer) or NaN (reader) if unknown
  double focal_y_px_ = 0;
  double loop_period_s_ = 0;
  bool failed_ = false;  ///< a write failed: nothing more is written
};

/// Reads frames.bfl: the file is mapped and checked, and the records are
/// then decoded on demand.
class FrameLogReader {
 public:
  /// Opens and checks `path`: magic, version, sizes, every record's bounds.
  /// Throws ConfigError (bad input: the file, the byte offset, what was
  /// expected and what was found).
  explicit FrameLogReader(const std::filesystem::path& path);
  FrameLogReader(const FrameLogReader&) = delete;
  FrameLogReader& operator=(const FrameLogReader&) = delete;
  ~FrameLogReader();

  [[nodiscard]] int width() const { return width_; }
  [[nodiscard]] int height() const { return height_; }
  [[nodiscard]] double loop_period_s() const { return loop_period_s_; }
  [[nodiscard]] std::size_t size() const { return offsets_.size(); }
  /// false when the writer did not finish (a killed run): the records are
  /// those found whole by walking the file.
  [[nodiscard]] bool complete() const { return complete_; }
  /// Record i (0 <= i < size()).
  [[nodiscard]] FrameRecord Read(std::size_t i) const;

 private:
  /// Checks the mapped file and fills offsets_. Throws ConfigError.
  void Index();

  std::filesystem::path path_;
  const char* data_ = nullptr;
  std::size_t size_ = 0;
  std::vector<std::uint64_t> offsets_;
  std::uint32_t version_ = 0;
  int width_ = 0;
  int height_ = 0;
  double focal_x_px_ = 0;  ///< the frames' focal lengths, 0 (writer) or NaN (reader) if unknown
  double focal_y_px_ = 0;
  double loop_period_s_ = 0;
  bool complete_ = false;
};

}  // namespace beeloop
