#include "beeloop/hardware/mcu_emulator.hpp"

#include <fcntl.h>
#include <poll.h>
#include <pty.h>
#include <termios.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <memory>
#include <random>

#include "beeloop/firmware/firmware_core.hpp"
#include "beeloop/hardware/hardware_error.hpp"
#include "beeloop/hardware/serial_port.hpp"

namespace beeloop::hardware {

namespace fw = beeloop::firmware;

/// The board: the firmware core and the HAL it runs on (chip emulator on the
/// bus, the pty master as its USB serial port, steady_clock as its timer).
class McuEmulator::Board final : public fw::SerialLink,
                                 public fw::MicrosClock,
                                 public fw::BoardStatusSource {
 public:
  Board(ChipEmulatorConfig chip, const IrradianceSource* display, LinkFaults faults)
      : chip_(std::move(chip), display),
        faults_(faults),
        random_(faults.seed),
        buffers_(std::make_unique<fw::FullChipBuffers>()),
        core_(fw::BoardHal{&chip_, this, this, "emulated-bench", faults.reported_baud, this},
              buffers_->View()),
        start_(std::chrono::steady_clock::now()) {}

  // SerialLink
  int ReadByte() override {
    if (rx_pos_ == rx_len_) {
      const ssize_t n = ::read(fd_, rx_, sizeof rx_);
      if (n <= 0) return -1;
      rx_pos_ = 0;
      rx_len_ = static_cast<std::size_t>(n);
    }
    return rx_[rx_pos_++];
  }
  void Write(const std::uint8_t* data, std::size_t n) override {
    for (std::size_t i = 0; i < n; ++i) {
      const std::uint8_t b = data[i];
      if (pending_.empty() || b != 0 || pending_.size() == 1) {
        pending_.push_back(b);
      } else {
        pending_.push_back(0);  // the trailing delimiter: one whole message
        SendMessage();
        pending_.clear();
      }
    }
  }
  // MicrosClock
  std::uint64_t MicrosNow() override {
    return static_cast<std::uint64_t>(std::chrono::duration_cast<std::chrono::microseconds>(
                                          std::chrono::steady_clock::now() - start_)
                                          .count());
  }

  // BoardStatusSource: a pty has no line errors and the chip emulator's ADC
  // never times out (zero, not unknown); the emulated board has no clock
  // tree or stack of its own to report.
  void FillStatus(fw::StatusPayload* status) override {
    status->serial_overruns = 0;
    status->serial_line_errors = 0;
    status->serial_rx_dropped = 0;
    status->serial_tx_dropped = 0;
    status->adc_timeouts = 0;
  }

  void set_fd(int fd) { fd_ = fd; }
  void set_running(const std::atomic<bool>* running) { running_ = running; }
  fw::FirmwareCore& core() { return core_; }
  double elapsed_s() { return static_cast<double>(MicrosNow()) * 1e-6; }

  mutable std::mutex mutex;  ///< guards the counters and sent frames below
  InjectedFaults injected;
  ChipFaults chip_faults;
  bool keep_sent_frames = false;
  std::vector<std::vector<std::uint8_t>> sent_frames;

 private:
  double Uniform() { return std::uniform_real_distribution<double>(0.0, 1.0)(random_); }

  void SendMessage() {
    // pending_ = 0x00, COBS bytes, 0x00. The type is the third encoded byte:
    // the code byte, then version and type (both non-zero, so never stuffed).
    const bool is_frame =
        pending_.size() > 4 && pending_[3] == static_cast<std::uint8_t>(fw::MessageType::kFrame);
    if (keep_sent_frames && is_frame) RecordFrame();
    if (faults_.any_protocol()) {
      ApplyProtocolFaults(is_frame);
      return;
    }
    SendEncoded();
  }

  /// Sends pending_ through the byte-level faults.
  void SendEncoded() {
    const bool is_frame =
        pending_.size() > 4 && pending_[3] == static_cast<std::uint8_t>(fw::MessageType::kFrame);
    out_.clear();
    out_.push_back(0);
    bool touched = false;
    for (std::size_t i = 1; i + 1 < pending_.size(); ++i) {
      std::uint8_t b = pending_[i];
      if (faults_.garbage_rate > 0 && Uniform() < faults_.garbage_rate) {
        out_.push_back(static_cast<std::uint8_t>(random_()));
        ++injected.bytes_inserted;
        touched = true;
      }
      if (faults_.byte_drop_rate > 0 && Uniform() < faults_.byte_drop_rate) {
        ++injected.bytes_dropped;
        touched = true;
        continue;
      }
      if (faults_.bit_flip_rate > 0 && Uniform() < faults_.bit_flip_rate) {
        b = static_cast<std::uint8_t>(b ^ (1u << (random_() % 8)));
        ++injected.bits_flipped;
        touched = true;
      }
      out_.push_back(b);
    }
    out_.push_back(0);
    const bool stall = faults_.stall_rate > 0 && Uniform() < faults_.stall_rate;
    {
      std::lock_guard<std::mutex> lock(mutex);
      ++injected.messages;
      injected.frames += is_frame;
      injected.corrupted_messages += touched;
      injected.corrupted_frames += touched && is_frame;
      injected.stalls += stall;
      chip_faults = chip_.faults();
    }
    if (stall) std::this_thread::sleep_for(std::chrono::duration<double>(faults_.stall_s));
    WriteOut();
  }

  /// Decodes pending_, changes the message as the protocol faults say, and
  /// sends it (well formed, with a CRC that checks, unless it is to be corrupted).
  void ApplyProtocolFaults(bool is_frame) {
    std::vector<std::uint8_t> raw(pending_.begin() + 1, pending_.end() - 1);
    const long n = fw::CobsDecodeInPlace(raw.data(), raw.size());
    if (n < static_cast<long>(fw::kHeaderBytes + fw::kCrcBytes)) return SendEncoded();
    raw.resize(static_cast<std::size_t>(n) - fw::kCrcBytes);  // header | payload
    if (faults_.protocol_version >= 0) raw[0] = static_cast<std::uint8_t>(faults_.protocol_version);
    fw::FrameInfo info;
    const bool frame = is_frame && fw::DecodeFrameInfo(raw.data() + fw::kHeaderBytes,
                                                       raw.size() - fw::kHeaderBytes, &info);
    bool corrupt = false, duplicate = false, hold = false, stall = false;
    if (frame) {
      const std::int64_t i = info.frame_index;
      const auto every = [i](int period) { return period > 0 && i % period == period - 1; };
      std::uint8_t* pixels = raw.data() + fw::kHeaderBytes + fw::FrameInfo::kBytes;
      const std::size_t pixel_count = static_cast<std::size_t>(info.rows) * info.cols;
      std::lock_guard<std::mutex> lock(mutex);
      if (faults_.uniform_from_frame >= 0 && i >= faults_.uniform_from_frame &&
          i < faults_.uniform_from_frame + faults_.uniform_frames) {
        std::fill(pixels, pixels + pixel_count, static_cast<std::uint8_t>(faults_.uniform_value));
        ++injected.uniform;
      }
      if (faults_.clock_step_at_frame >= 0 && i >= faults_.clock_step_at_frame) {
        const auto t = static_cast<double>(fw::GetU64(raw.data() + 8)) + faults_.clock_step_s * 1e6;
        fw::PutU64(raw.data() + 8, static_cast<std::uint64_t>(std::max(0.0, t)));
        ++injected.clock_stepped;
      }
      if (every(faults_.wrong_binning_every)) {
        info.bin_rows = static_cast<std::uint8_t>(info.bin_rows * 2);
        ++injected.wrong_binning;
      }
      if (every(faults_.wrong_geometry_every) && info.rows > 1) {
        info.rows = static_cast<std::uint16_t>(info.rows - 1);  // and the last row goes
        raw.resize(raw.size() - info.cols);
        fw::PutU32(raw.data() + 4, static_cast<std::uint32_t>(raw.size() - fw::kHeaderBytes));
        ++injected.wrong_geometry;
      }
      fw::EncodeFrameInfo(info, raw.data() + fw::kHeaderBytes);
      corrupt = every(faults_.corrupt_every) ||
                (faults_.frame_loss_rate > 0 && Uniform() < faults_.frame_loss_rate);
      injected.frames_corrupted += corrupt;
      duplicate = every(faults_.duplicate_every);
      injected.duplicated += duplicate;
      hold = every(faults_.reorder_every);
      injected.reordered += hold;
      stall = every(faults_.stall_every);
      injected.frames_stalled += stall;
    }
    std::uint8_t crc[fw::kCrcBytes];
    fw::PutU32(crc, fw::Crc32(raw.data(), raw.size()));
    raw.insert(raw.end(), crc, crc + fw::kCrcBytes);
    if (corrupt) raw[raw.size() / 2] ^= 0x10;  // the CRC fails: the frame is lost
    CobsEncode(raw, &pending_);
    if (stall) std::this_thread::sleep_for(std::chrono::duration<double>(faults_.stall_s));
    if (hold) {
      held_ = pending_;  // sent after the next message
      return;
    }
    SendEncoded();
    if (duplicate) SendEncoded();  // the same bytes again: pending_ is left as it was
    if (!held_.empty()) {
      pending_.swap(held_);
      held_.clear();
      SendEncoded();
    }
  }

  /// 0x00, COBS(raw), 0x00 into out.
  static void CobsEncode(const std::vector<std::uint8_t>& raw, std::vector<std::uint8_t>* out) {
    out->assign(1, 0);
    std::size_t code_at = out->size();
    out->push_back(1);
    for (const std::uint8_t b : raw) {
      if (b != 0) {
        out->push_back(b);
        ++(*out)[code_at];
      }
      if (b == 0 || (*out)[code_at] == 0xFF) {
        code_at = out->size();
        out->push_back(1);
      }
    }
    out->push_back(0);
  }

  void RecordFrame() {
    std::vector<std::uint8_t> decoded(pending_.begin() + 1, pending_.end() - 1);
    const long n = fw::CobsDecodeInPlace(decoded.data(), decoded.size());
    if (n < static_cast<long>(fw::kHeaderBytes + fw::FrameInfo::kBytes + fw::kCrcBytes)) return;
    const std::uint8_t* payload = decoded.data() + fw::kHeaderBytes;
    const std::size_t payload_n = static_cast<std::size_t>(n) - fw::kHeaderBytes - fw::kCrcBytes;
    fw::FrameInfo info;
    if (!fw::DecodeFrameInfo(payload, payload_n, &info)) return;
    std::lock_guard<std::mutex> lock(mutex);
    if (sent_frames.size() <= info.frame_index) sent_frames.resize(info.frame_index + 1);
    sent_frames[info.frame_index].assign(payload + fw::FrameInfo::kBytes, payload + payload_n);
  }

  void WriteOut() {
    std::size_t done = 0;
    while (done < out_.size() && running_->load()) {
      const ssize_t w = ::write(fd_, out_.data() + done, out_.size() - done);
      if (w > 0) {
        done += static_cast<std::size_t>(w);
        continue;
      }
      if (w < 0 && errno != EAGAIN && errno != EINTR) return;  // the link is gone
      pollfd p{fd_, POLLOUT, 0};
      (void)::poll(&p, 1, 50);  // the host is slow to read: wait, but notice Stop()
    }
  }

  ChipEmulator chip_;
  LinkFaults faults_;
  std::mt19937_64 random_;
  std::unique_ptr<fw::FullChipBuffers> buffers_;  ///< zeroed, like a board's .bss
  fw::FirmwareCore core_;
  std::chrono::steady_clock::time_point start_;
  int fd_ = -1;
  const std::atomic<bool>* running_ = nullptr;
  std::uint8_t rx_[4096] = {};
  std::size_t rx_pos_ = 0, rx_len_ = 0;
  std::vector<std::uint8_t> pending_;
  std::vector<std::uint8_t> held_;  ///< a frame held back by reorder_every
  std::vector<std::uint8_t> out_;
};

McuEmulator::McuEmulator(ChipEmulatorConfig chip, const IrradianceSource* display,
                         LinkFaults faults)
    : board_(std::make_unique<Board>(std::move(chip), display, faults)) {
  char name[256] = {};
  if (::openpty(&master_fd_, &slave_fd_, name, nullptr, nullptr) != 0) {
    throw HardwareError(HardwareError::Kind::kIo,
                        std::string("openpty for the emulated board: ") + std::strerror(errno));
  }
  slave_path_ = name;
  // Raw from the start: a fresh pty echoes, and the board would read its own frames back.
  termios tio{};
  ::tcgetattr(slave_fd_, &tio);
  ::cfmakeraw(&tio);
  ::tcsetattr(slave_fd_, TCSANOW, &tio);
  ::fcntl(master_fd_, F_SETFL, ::fcntl(master_fd_, F_GETFL) | O_NONBLOCK);
  ::fcntl(master_fd_, F_SETFD, FD_CLOEXEC);
  ::fcntl(slave_fd_, F_SETFD, FD_CLOEXEC);
  board_->set_fd(master_fd_);
  board_->set_running(&running_);
  faults_disconnect_after_s_ = faults.disconnect_after_s;
}

McuEmulator::~McuEmulator() {
  Stop();
  if (master_fd_ >= 0) ::close(master_fd_);
  if (slave_fd_ >= 0) ::close(slave_fd_);
}

void McuEmulator::Start() {
  if (running_.load()) return;
  board_->keep_sent_frames = keep_sent_frames_;
  board_->core().PowerUp();
  running_.store(true);
  thread_ = std::thread([this] { Loop(); });
}

void McuEmulator::Stop() {
  running_.store(false);
  if (thread_.joinable()) thread_.join();
}

void McuEmulator::Loop() {
  while (running_.load()) {
    pollfd p{master_fd_, POLLIN, 0};
    // Wakes for each command, and at least every 1 ms for a streamed frame's deadline.
    // A read-out under way goes on at once, a row a pass, as the board's loop does.
    (void)::poll(&p, 1, board_->core().busy() ? 0 : 1);
    board_->core().Poll(4096);
    if (faults_disconnect_after_s_ >= 0 && board_->elapsed_s() >= faults_disconnect_after_s_) {
      // Unplugged: both ends of the pty go, and the host's reads fail with EIO.
      // Recorded first: the host may see the hang-up, and a test ask whether
      // it was injected, before this thread runs again.
      {
        std::lock_guard<std::mutex> lock(board_->mutex);
        board_->injected.disconnected = true;
      }
      ::close(master_fd_);
      ::close(slave_fd_);
      master_fd_ = slave_fd_ = -1;
      return;
    }
  }
}

InjectedFaults McuEmulator::injected() const {
  std::lock_guard<std::mutex> lock(board_->mutex);
  return board_->injected;
}

ChipFaults McuEmulator::chip_faults() const {
  std::lock_guard<std::mutex> lock(board_->mutex);
  return board_->chip_faults;
}

std::vector<std::vector<std::uint8_t>> McuEmulator::sent_frames() const {
  std::lock_guard<std::mutex> lock(board_->mutex);
  return board_->sent_frames;
}

}  // namespace beeloop::hardware
