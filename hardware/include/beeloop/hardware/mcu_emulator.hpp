#pragma once
/// The emulated bridge board: the firmware core (hardware/firmware), compiled
/// for the host, driving the chip emulator and talking to the host driver
/// over a real pseudo-terminal pair. The driver opens the pty's slave path
/// exactly as it opens /dev/ttyACM0 on a bench, so its termios, partial-read
/// and timeout code is what runs in CI. Faults can be injected on the board's
/// output: byte drops, bit flips, inserted garbage, stalls and a disconnect;
/// and above the bytes, in well-formed messages: corrupted, mislabelled,
/// short, duplicated, reordered, stalled and uniform frames, a clock step and
/// another protocol version.

#include <atomic>
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "beeloop/hardware/chip_emulator.hpp"

namespace beeloop::hardware {

/// Faults on the board -> host direction, each drawn per byte from a seeded stream.
struct LinkFaults {
  /// The UART rate the board reports at identify (0: none, as a USB CDC
  /// board). Not a fault by itself: one the host did not open the port at is.
  std::uint32_t reported_baud = 0;
  double byte_drop_rate = 0;       ///< probability that a byte is lost
  double bit_flip_rate = 0;        ///< probability that a byte has one bit flipped
  double garbage_rate = 0;         ///< probability that a random byte is inserted before a byte
  double stall_rate = 0;           ///< probability per message that the board stalls first
  double stall_s = 0.05;           ///< length of a stall
  double disconnect_after_s = -1;  ///< the board goes away this long after Start (< 0: never)
  std::uint64_t seed = 1;

  // Faults above the byte layer, on frame messages. "Every Nth" counts frames
  // from power-up by their frame index i: frames with i % N == N - 1.
  double frame_loss_rate = 0;    ///< probability that a frame arrives corrupted (a byte flipped)
  int corrupt_every = 0;         ///< every Nth frame arrives corrupted (0: never)
  int wrong_binning_every = 0;   ///< every Nth frame is labelled with twice its bin_rows
  int wrong_geometry_every = 0;  ///< every Nth frame comes one row short (and says so)
  int duplicate_every = 0;       ///< every Nth frame is sent twice
  int reorder_every = 0;         ///< every Nth frame is held back and sent after the next message
  int stall_every = 0;           ///< the board stalls stall_s before every Nth frame
  /// From frame clock_step_at_frame on (< 0: never), the board's timestamps are
  /// off by clock_step_s (a clock that was set, or wrapped).
  std::int64_t clock_step_at_frame = -1;
  double clock_step_s = 0;
  /// uniform_frames frames from uniform_from_frame on (< 0: never) have every
  /// pixel at uniform_value (a covered lens, a saturated chip, a bus reading 0xFF).
  std::int64_t uniform_from_frame = -1;
  std::int64_t uniform_frames = 0;
  int uniform_value = 255;
  /// The protocol version byte of every message (another than the host's: a
  /// board flashed with another beeloop's firmware).
  int protocol_version = -1;  ///< < 0: the firmware's own

  [[nodiscard]] bool any() const {
    return byte_drop_rate > 0 || bit_flip_rate > 0 || garbage_rate > 0 || stall_rate > 0 ||
           disconnect_after_s >= 0;
  }
  [[nodiscard]] bool any_protocol() const {
    return frame_loss_rate > 0 || corrupt_every > 0 || wrong_binning_every > 0 ||
           wrong_geometry_every > 0 || duplicate_every > 0 || reorder_every > 0 ||
           stall_every > 0 || clock_step_at_frame >= 0 || uniform_from_frame >= 0 ||
           protocol_version >= 0;
  }
};

/// What was injected, counted per message so that tests can check the
/// driver's losses against it.
struct InjectedFaults {
  std::uint64_t messages = 0;            ///< messages the firmware sent
  std::uint64_t frames = 0;              ///< of which frames
  std::uint64_t corrupted_messages = 0;  ///< messages with at least one fault inside
  std::uint64_t corrupted_frames = 0;
  std::uint64_t bytes_dropped = 0;
  std::uint64_t bits_flipped = 0;
  std::uint64_t bytes_inserted = 0;
  std::uint64_t stalls = 0;
  bool disconnected = false;
  // Protocol-level faults, counted per frame.
  std::uint64_t frames_corrupted = 0;  ///< by frame_loss_rate or corrupt_every
  std::uint64_t wrong_binning = 0;
  std::uint64_t wrong_geometry = 0;
  std::uint64_t duplicated = 0;
  std::uint64_t reordered = 0;
  std::uint64_t frames_stalled = 0;
  std::uint64_t uniform = 0;
  std::uint64_t clock_stepped = 0;  ///< frames sent with the stepped clock
};

class McuEmulator {
 public:
  McuEmulator(ChipEmulatorConfig chip, const IrradianceSource* display, LinkFaults faults = {});
  ~McuEmulator();
  McuEmulator(const McuEmulator&) = delete;
  McuEmulator& operator=(const McuEmulator&) = delete;

  /// Powers the board up (chip bring-up and probe) and starts its main loop
  /// on a thread. The driver may open device_path() from then on.
  void Start();
  /// Stops the main loop and closes the board's end of the link.
  void Stop();

  /// The pty slave: what the driver opens, like /dev/ttyACM0.
  [[nodiscard]] const std::string& device_path() const { return slave_path_; }
  [[nodiscard]] InjectedFaults injected() const;
  [[nodiscard]] ChipFaults chip_faults() const;
  /// The pixels of every frame message the firmware sent, by frame index
  /// (kept only when keep_sent_frames(true): a test's oracle).
  void keep_sent_frames(bool keep) { keep_sent_frames_ = keep; }
  [[nodiscard]] std::vector<std::vector<std::uint8_t>> sent_frames() const;

 private:
  class Board;
  void Loop();

  std::unique_ptr<Board> board_;
  std::string slave_path_;
  int master_fd_ = -1;
  int slave_fd_ = -1;  ///< held open so that the master never sees a hang-up between opens
  std::thread thread_;
  std::atomic<bool> running_{false};
  double faults_disconnect_after_s_ = -1;
  bool keep_sent_frames_ = false;
};

}  // namespace beeloop::hardware
