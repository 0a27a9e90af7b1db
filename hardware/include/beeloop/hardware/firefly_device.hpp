#pragma once
/// A FireflySmall, however it is reached: through a bridge board on a serial
/// link (a real board, or the emulated board on a pty) or directly on Linux
/// GPIO lines. Opening it identifies the board, probes the chip and sets the
/// read-out mode; Capture() takes one frame. The sensor plugin and
/// `beeloop hardware probe` both work through this class.

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "beeloop/core/types.hpp"
#include "beeloop/firmware/firefly_chip.hpp"
#include "beeloop/firmware/protocol.hpp"
#include "beeloop/hardware/gpio_bus.hpp"
#include "beeloop/hardware/gpio_chip_emulator.hpp"
#include "beeloop/hardware/mcu_emulator.hpp"

namespace beeloop::hardware {

enum class Transport {
  kEmulated,  ///< the emulated board on a pseudo-terminal (CI, laptops)
  kSerial,    ///< a bridge board on a USB serial port
  kGpio,      ///< the chip's bus on this host's GPIO lines (Raspberry-Pi-class bench)
  /// The GPIO driver over an emulated GPIO chip (GpioChipEmulator) wired to
  /// the chip emulator: the gpio transport's code end to end, in CI.
  kEmulatedGpio,
};
[[nodiscard]] const char* ToString(Transport transport);

struct DeviceConfig {
  Transport transport = Transport::kEmulated;
  std::string serial_path = "/dev/ttyACM0";
  int baud = static_cast<int>(firmware::kLinkBaud);
  GpioBusPins gpio;
  firmware::ChipMode mode;
  double answer_timeout_s = 1.0;  ///< for Identify and SetMode
  int answer_attempts = 5;        ///< a board's answers may be lost like its frames
  // The emulated board only.
  ChipEmulatorConfig emulated_chip;
  LinkFaults emulated_faults;
  GpioFaults emulated_gpio_faults;            ///< the emulated GPIO transport only
  const IrradianceSource* display = nullptr;  ///< what the emulated chip looks at
};

struct DeviceInfo {
  std::string transport;
  std::string path;  ///< tty, pty or GPIO chip
  std::string board;
  std::string firmware_version;  ///< "major.minor.patch"; "host" for GPIO
  int probe_sum_abs_change_codes = 0;
  std::uint32_t link_baud = 0;  ///< the rate the board reports; 0: none (GPIO, USB CDC)
};

struct CapturedFrame {
  int rows = 0;
  int cols = 0;
  std::vector<std::uint8_t> pixels;  ///< row-major, upright
  double device_time_s = 0;          ///< read-out start on the device's clock
  double latency_s = 0;              ///< request to last byte, host clock
  double host_request_s = 0;         ///< the host's CLOCK_MONOTONIC when it was requested
  std::uint32_t frame_index = 0;
  /// The board read the frame and kept its pixels (on-board flow with
  /// frame_every above 1: LinkFrame::pixels_kept); `pixels` is empty.
  bool pixels_kept = false;
};

/// Counts since Open, for metadata and per-tick records.
struct DeviceStats {
  std::uint64_t frames = 0;
  std::uint64_t lost = 0;                            ///< Capture calls that returned false
  std::uint64_t lost_by_kind[kFrameLossKinds] = {};  ///< `lost` by why (index: FrameLoss)
  /// Messages that failed framing, COBS, CRC, length or version; on the GPIO
  /// transports, bus ioctls that failed.
  std::uint64_t link_errors = 0;
  std::uint64_t sequence_gaps = 0;  ///< board messages never seen
  std::uint64_t duplicates = 0;     ///< board messages seen twice
  std::uint64_t reordered = 0;      ///< board messages seen after a later one
  std::uint64_t stale = 0;          ///< late answers dropped

  /// The counts since `base` was taken.
  [[nodiscard]] DeviceStats Since(const DeviceStats& base) const;
};

class FireflyDevice {
 public:
  /// Opens, identifies and probes. Throws HardwareError: kNoDevice,
  /// kPermissionDenied, kTimeout (nothing answers), kNoChip (the probe text:
  /// "expected ..., found ..."), kProtocol (the mode is refused).
  static std::unique_ptr<FireflyDevice> Open(const DeviceConfig& config);

  FireflyDevice() = default;
  FireflyDevice(const FireflyDevice&) = delete;
  FireflyDevice& operator=(const FireflyDevice&) = delete;
  virtual ~FireflyDevice() = default;

  [[nodiscard]] const DeviceInfo& info() const { return info_; }
  [[nodiscard]] const firmware::ChipMode& mode() const { return mode_; }

  /// Changes the read-out mode (binning, region).
  virtual void SetMode(const firmware::ChipMode& mode) = 0;
  /// One frame of the current mode within timeout_s. false when it was lost
  /// (last_loss() says why: a timeout, or at once when it failed its checks);
  /// throws HardwareError kDisconnected when the device went away.
  virtual bool Capture(CapturedFrame* frame, double timeout_s) = 0;
  /// Why the last Capture returned false (kNone after a good frame).
  [[nodiscard]] FrameLoss last_loss() const { return last_loss_; }
  [[nodiscard]] virtual DeviceStats stats() const = 0;
  /// Counts from zero again (Open calls it after its settling frame).
  virtual void ResetStats() = 0;
  /// The bridge board's own health (kStatus: its UART's errors, ADC
  /// timeouts, clock source, stack high-water mark); nullopt for a transport
  /// without a board (GPIO). Throws HardwareError as the link's Status does.
  [[nodiscard]] virtual std::optional<firmware::StatusPayload> BoardStatus() {
    return std::nullopt;
  }

 protected:
  DeviceInfo info_;
  firmware::ChipMode mode_;
  FrameLoss last_loss_ = FrameLoss::kNone;
};

/// The probe's failure text: what a chip would have shown, what was seen.
/// `status` is the probe's (kNoChip or kFloatingBus); `sum_abs_repeat_codes`
/// is -1 where the device does not report it (a bridge board's identify).
[[nodiscard]] std::string ProbeFailureMessage(const std::string& where, firmware::ChipStatus status,
                                              int sum_abs_change_codes, int sum_abs_repeat_codes,
                                              int first_code);

}  // namespace beeloop::hardware
