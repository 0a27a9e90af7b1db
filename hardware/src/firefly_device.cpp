#include "beeloop/hardware/firefly_device.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <iterator>
#include <numeric>
#include <type_traits>

#include "beeloop/firmware/firmware_core.hpp"
#include "beeloop/hardware/chip_emulator.hpp"
#include "beeloop/hardware/firefly_link.hpp"
#include "beeloop/hardware/hardware_error.hpp"
#include "beeloop/hardware/shared_board.hpp"

namespace beeloop::hardware {

namespace fw = beeloop::firmware;
using Kind = HardwareError::Kind;

const char* ToString(Transport transport) {
  switch (transport) {
    case Transport::kEmulated:
      return "emulated";
    case Transport::kSerial:
      return "serial";
    case Transport::kGpio:
      return "gpio";
    case Transport::kEmulatedGpio:
      return "emulated_gpio";
  }
  return "unknown";
}

std::string ProbeFailureMessage(const std::string& where, fw::ChipStatus status,
                                int sum_abs_change_codes, int sum_abs_repeat_codes,
                                int first_code) {
  constexpr int n = fw::ProbeResult::kProbePixels;
  if (status == fw::ChipStatus::kFloatingBus) {
    return fmt::format(
        "{}: no FireflySmall answers the probe: expected the ADC codes of {} centre pixels to "
        "repeat (a mean change of at most {} codes between two reads with nothing changed){}: "
        "the data bus floats. Check the chip's power and the ribbon; with nothing on the bus, "
        "D0-D7 need pull-ups (the GPIO transport asks the kernel for them: a driver without "
        "bias support needs 10 kOhm resistors to 3.3 V)",
        where, n, fw::ProbeResult::kMaxMeanRepeatCodes,
        sum_abs_repeat_codes >= 0 ? fmt::format(", found a mean change of {:.1f} codes",
                                                static_cast<double>(sum_abs_repeat_codes) / n)
                                  : std::string());
  }
  return fmt::format(
      "{}: no FireflySmall answers the probe: expected the ADC codes of {} centre pixels to "
      "change by at least {} codes on average when the ADC's bottom reference steps (RESB 63 -> "
      "31), found a mean change of {:.1f} codes{}. Check the chip's power, the ribbon and the "
      "pin assignment",
      where, n, fw::ProbeResult::kMinMeanChangeCodes, static_cast<double>(sum_abs_change_codes) / n,
      first_code >= 0 ? fmt::format(" (first read 0x{:02X})", first_code) : std::string());
}

DeviceStats DeviceStats::Since(const DeviceStats& base) const {
  DeviceStats d;
  d.frames = frames - base.frames;
  d.lost = lost - base.lost;
  for (int k = 0; k < kFrameLossKinds; ++k)
    d.lost_by_kind[k] = lost_by_kind[k] - base.lost_by_kind[k];
  d.link_errors = link_errors - base.link_errors;
  d.sequence_gaps = sequence_gaps - base.sequence_gaps;
  d.duplicates = duplicates - base.duplicates;
  d.reordered = reordered - base.reordered;
  d.stale = stale - base.stale;
  return d;
}

namespace {

/// A bridge board on a serial link; for the emulated transport it also owns the board.
class SerialDevice final : public FireflyDevice {
 public:
  explicit SerialDevice(const DeviceConfig& config) : attempts_(config.answer_attempts) {
    std::string path = config.serial_path;
    if (config.transport == Transport::kEmulated) {
      board_ = std::make_unique<McuEmulator>(config.emulated_chip, config.display,
                                             config.emulated_faults);
      board_->Start();
      path = board_->device_path();
    }
    link_ = std::make_unique<FireflyLink>(SerialPort::Open(path, config.baud));
    const fw::IdentifyPayload id = Retry([&] { return link_->Identify(config.answer_timeout_s); });
    info_.transport = ToString(config.transport);
    info_.path = path;
    info_.board = id.board;
    info_.firmware_version =
        fmt::format("{}.{}.{}", id.firmware_major, id.firmware_minor, id.firmware_patch);
    info_.probe_sum_abs_change_codes = id.probe_sum_abs_change_codes;
    if (id.chip_status != static_cast<std::uint8_t>(fw::ChipStatus::kOk)) {
      throw HardwareError(Kind::kNoChip,
                          ProbeFailureMessage(fmt::format("board '{}' on {}", info_.board, path),
                                              static_cast<fw::ChipStatus>(id.chip_status),
                                              id.probe_sum_abs_change_codes, -1, -1));
    }
    // The link's rate, agreed in one place (firmware/protocol.hpp): a board
    // built for another reports it, and is named rather than read at a rate
    // its UART does not run at (a USB CDC link would carry it either way).
    const std::uint32_t board_baud = std::uint32_t{id.link_baud_hundreds} * 100;
    if (board_baud != 0 && board_baud != static_cast<std::uint32_t>(config.baud)) {
      throw HardwareError(
          Kind::kProtocol,
          fmt::format("board '{}' on {} runs its link at {} baud, but the host opened it at {} "
                      "(sensor.baud): set sensor.baud: {}, or build the firmware for {} "
                      "(BEELOOP_STM32F4_BAUD)",
                      info_.board, path, board_baud, config.baud, board_baud, config.baud));
    }
    info_.link_baud = board_baud;
    timeout_s_ = config.answer_timeout_s;
    SetMode(config.mode);
    // The board plugins that name this board (board_flow, board_hover) use
    // this link and this board's chip (docs/hardware.md, "Flow and control on
    // the board").
    shared_ = SharedBoard::Attach(
        config.transport == Transport::kEmulated ? std::string("emulated") : config.serial_path,
        link_.get(), id);
  }
  ~SerialDevice() override {
    if (shared_) shared_->Detach();
  }
  SerialDevice(const SerialDevice&) = delete;
  SerialDevice& operator=(const SerialDevice&) = delete;

  void SetMode(const fw::ChipMode& mode) override {
    Retry([&] {
      link_->SetMode(fw::ToSetModePayload(mode), timeout_s_);
      return 0;
    });
    mode_ = mode;
  }

  std::optional<fw::StatusPayload> BoardStatus() override {
    return Retry([&] { return link_->Status(timeout_s_); });
  }

  bool Capture(CapturedFrame* frame, double timeout_s) override {
    const double requested = MonotonicSeconds();
    link_->RequestFrame();
    fw::FrameInfo expected;
    expected.rows = static_cast<std::uint16_t>(mode_.output_rows());
    expected.cols = static_cast<std::uint16_t>(mode_.output_cols());
    expected.bin_rows = static_cast<std::uint8_t>(mode_.bin_rows);
    expected.bin_cols = static_cast<std::uint8_t>(mode_.bin_cols);
    last_loss_ = link_->ReceiveFrame(&received_, expected, timeout_s);
    if (last_loss_ != FrameLoss::kNone) {
      ++lost_by_kind_[static_cast<int>(last_loss_)];
      return false;
    }
    frame->rows = received_.info.rows;
    frame->cols = received_.info.cols;
    frame->pixels.swap(received_.pixels);
    frame->pixels_kept = received_.pixels_kept;
    frame->device_time_s = static_cast<double>(received_.device_time_us) * 1e-6;
    frame->latency_s = received_.host_receive_time_s - requested;
    frame->host_request_s = requested;
    frame->frame_index = received_.info.frame_index;
    return true;
  }

  DeviceStats stats() const override { return Totals().Since(base_); }
  void ResetStats() override { base_ = Totals(); }

 private:
  /// Counts since Open.
  DeviceStats Totals() const {
    const LinkStats& s = link_->stats();
    DeviceStats d;
    d.frames = s.frames;
    std::copy(std::begin(lost_by_kind_), std::end(lost_by_kind_), std::begin(d.lost_by_kind));
    d.lost = std::accumulate(std::begin(lost_by_kind_), std::end(lost_by_kind_), std::uint64_t{0});
    d.link_errors = s.parser.errors;
    d.sequence_gaps = s.sequence_gaps;
    d.duplicates = s.duplicates;
    d.reordered = s.reordered;
    d.stale = s.stale_frames;
    return d;
  }

  /// Answers can be lost like frames (a lost answer is a timeout): try again a
  /// few times, then give up with the last error, which names the device and
  /// what was expected. A refusal or a board error is final at once.
  template <typename F>
  std::invoke_result_t<F&> Retry(F&& f) {
    for (int attempt = 1;; ++attempt) {
      try {
        return f();
      } catch (const HardwareError& e) {
        if (attempt >= attempts_ || e.kind() != Kind::kTimeout) throw;
      }
    }
  }

  std::unique_ptr<McuEmulator> board_;  // declared first: outlives the link to it
  std::unique_ptr<FireflyLink> link_;
  std::shared_ptr<SharedBoard> shared_;  ///< this link, shared with the board plugins
  LinkFrame received_;
  int attempts_ = 5;
  double timeout_s_ = 1.0;
  std::uint64_t lost_by_kind_[kFrameLossKinds] = {};  ///< since Open
  DeviceStats base_;                                  ///< Totals() at the last ResetStats
};

/// The chip on this host's GPIO lines: the chip layer runs here, not on a
/// board. For the emulated GPIO transport the lines are a GpioChipEmulator
/// wired to a ChipEmulator; the bus, the chip layer and this class are the
/// same code either way.
class GpioDevice final : public FireflyDevice {
 public:
  explicit GpioDevice(const DeviceConfig& config)
      : emulated_chip_(config.transport == Transport::kEmulatedGpio
                           ? std::make_unique<ChipEmulator>(config.emulated_chip, config.display)
                           : nullptr),
        emulated_lines_(config.transport == Transport::kEmulatedGpio
                            ? std::make_unique<GpioChipEmulator>(
                                  config.emulated_chip.present ? emulated_chip_.get() : nullptr,
                                  config.gpio, 32, config.emulated_gpio_faults)
                            : nullptr),
        bus_(config.gpio, emulated_lines_ ? *emulated_lines_ : RealGpioSyscalls()),
        chip_(bus_) {
    chip_.Init();
    fw::ProbeResult probe;
    info_.transport = ToString(config.transport);
    info_.path = config.gpio.chip_path;
    info_.board = emulated_lines_ ? "emulated GPIO" : "host GPIO";
    info_.firmware_version = "host";
    if (const fw::ChipStatus status = chip_.Probe(&probe); status != fw::ChipStatus::kOk) {
      throw HardwareError(
          Kind::kNoChip, ProbeFailureMessage("GPIO bus on " + config.gpio.chip_path, status,
                                             probe.sum_abs_change_codes, probe.sum_abs_repeat_codes,
                                             probe.before[0]));
    }
    info_.probe_sum_abs_change_codes = probe.sum_abs_change_codes;
    SetMode(config.mode);
  }

  void SetMode(const fw::ChipMode& mode) override {
    const fw::ChipStatus status = chip_.SetMode(mode);
    if (status != fw::ChipStatus::kOk) {
      throw HardwareError(Kind::kProtocol,
                          fmt::format("GPIO bus: mode {}x{} refused: {}", mode.bin_rows,
                                      mode.bin_cols, fw::ToString(status)));
    }
    mode_ = mode;
  }

  bool Capture(CapturedFrame* frame, double) override {
    const double start = MonotonicSeconds();
    frame->pixels.resize(mode_.output_pixels());
    fw::ChipStatus status = fw::ChipStatus::kOk;
    try {
      status = chip_.ReadFrame(frame->pixels.data(), frame->pixels.size());
    } catch (const HardwareError& e) {
      // A chip gone from under the line request ends the run; any other
      // failed ioctl loses this frame only (the bus drove CS low again, and
      // the next read-out selects its rows afresh).
      if (e.kind() == Kind::kDisconnected) throw;
      status = fw::ChipStatus::kNoChip;
      ++stats_.link_errors;
    }
    if (status != fw::ChipStatus::kOk) {
      last_loss_ = FrameLoss::kReadError;  // the bus failed mid-frame: the frame is lost
      ++stats_.lost;
      ++stats_.lost_by_kind[static_cast<int>(last_loss_)];
      return false;
    }
    last_loss_ = FrameLoss::kNone;
    frame->rows = mode_.output_rows();
    frame->cols = mode_.output_cols();
    frame->device_time_s = start;  // the host's clock drives the bus
    frame->latency_s = MonotonicSeconds() - start;
    frame->host_request_s = start;
    frame->frame_index = frames_++;
    frame->pixels_kept = false;  // the host reads every pixel itself
    ++stats_.frames;
    return true;
  }

  DeviceStats stats() const override { return stats_.Since(base_); }
  void ResetStats() override { base_ = stats_; }

 private:
  std::unique_ptr<ChipEmulator> emulated_chip_;       // the emulated transport's chip ...
  std::unique_ptr<GpioChipEmulator> emulated_lines_;  // ... and the lines to it
  GpioChipBus bus_;
  fw::FireflyChip chip_;
  std::uint32_t frames_ = 0;
  DeviceStats stats_;  ///< since Open
  DeviceStats base_;   ///< stats_ at the last ResetStats
};

}  // namespace

std::unique_ptr<FireflyDevice> FireflyDevice::Open(const DeviceConfig& config) {
  if (fw::ValidateMode(config.mode) != fw::ChipStatus::kOk) {
    throw HardwareError(
        Kind::kProtocol,
        fmt::format("read-out mode {}x{} binning over rows {}+{}, cols {}+{} is "
                    "not one the chip can make",
                    config.mode.bin_rows, config.mode.bin_cols, config.mode.first_row,
                    config.mode.rows, config.mode.first_col, config.mode.cols));
  }
  std::unique_ptr<FireflyDevice> device;
  if (config.transport == Transport::kGpio || config.transport == Transport::kEmulatedGpio) {
    device = std::make_unique<GpioDevice>(config);
  } else {
    device = std::make_unique<SerialDevice>(config);
  }
  // The first frame after a mode change is read once and dropped: the
  // superpixels settle, and the first read-out's one-off costs (caches, page
  // faults, an emulated chip building its model) stay out of the run's timing.
  CapturedFrame settle;
  for (int attempt = 0; attempt < config.answer_attempts; ++attempt) {
    if (device->Capture(&settle, config.answer_timeout_s)) break;
  }
  device->ResetStats();
  return device;
}

}  // namespace beeloop::hardware
