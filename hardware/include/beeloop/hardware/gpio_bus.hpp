#pragma once
/// The FireflySmall's parallel register bus driven from a Linux host through
/// the GPIO character device, uAPI v2 (<linux/gpio.h>, Linux >= 5.10).
///
/// All ten lines (D0-D7, WNR, CS) are held in one line request, so a bus
/// step is one ioctl on the request's file descriptor:
///   WriteByte:  [data = byte, WNR = 1] -> [CS = 1] -> hold 1 us -> [CS = 0]
///   ReadPixel:  [data -> input, WNR = 0] -> [CS = 1] -> settle 1 us
///               -> [get D0-D7] -> [CS = 0]
/// D0-D7 are inputs with the kernel's pull-ups (GPIO_V2_LINE_FLAG_BIAS_PULL_UP)
/// while the chip drives them: an empty bus reads 0xFF, not noise. A GPIO
/// driver without bias support ignores the flag, and the probe's repeated
/// read then finds the bus floating.
/// When the data direction must change, the first bracketed step is a
/// SET_CONFIG instead of a SET_VALUES: it switches D0-D7 and sets WNR (CS
/// held low) in one call, so the direction change costs no extra ioctl (see
/// the kIoctlsPer... figures below). Direction is cached: back-to-back reads
/// do not reconfigure, and the lines go back to output with the next write.
/// CS never changes in the same call as any other line: the order in which
/// a GPIO driver applies the lines of one call is not defined, and the chip
/// latches whatever D0-D7 and WNR hold at the CS edge.
///
/// Every syscall goes through GpioSyscalls, so the bus is tested against a
/// fake kernel (hardware/test/gpio_bus_test.cpp) and, where the gpio-sim
/// module exists, against the kernel's simulator (gpio_sim_test.cpp).
///
/// Not thread-safe: one bus, one thread (the chip layer's read-out loop).

#include <array>
#include <cstdint>
#include <string>

#include "beeloop/firmware/chip_bus.hpp"
#include "beeloop/hardware/hardware_error.hpp"

namespace beeloop::hardware {

/// The syscalls the bus needs, with the libc contract: the return value of
/// ::open / ::ioctl / ::close, and -1 with errno set on failure.
class GpioSyscalls {
 public:
  GpioSyscalls() = default;
  GpioSyscalls(const GpioSyscalls&) = delete;
  GpioSyscalls& operator=(const GpioSyscalls&) = delete;
  virtual ~GpioSyscalls() = default;

  virtual int Open(const char* path, int flags) = 0;
  virtual int Ioctl(int fd, unsigned long request, void* arg) = 0;
  virtual int Close(int fd) = 0;
};

/// ::open / ::ioctl / ::close. One process-wide instance, stateless.
GpioSyscalls& RealGpioSyscalls();

/// Which GPIO chip and which of its line offsets carry the Firefly's bus.
struct GpioBusPins {
  std::string chip_path = "/dev/gpiochip0";
  std::array<unsigned, 8> data{};            ///< line offsets of D0 (LSB) .. D7
  unsigned wnr = 0;                          ///< write / not-read strobe level
  unsigned cs = 0;                           ///< chip select: its rising edge starts a cycle
  std::string consumer = "beeloop-firefly";  ///< label shown by gpioinfo, < 32 chars
};

/// Throws std::invalid_argument when two roles share an offset (naming both
/// roles and the offset) or the consumer label does not fit the kernel's 32 bytes.
void ValidateGpioBusPins(const GpioBusPins& pins);

/// What the bus has issued since construction (the docs' cost figures).
struct GpioBusCounters {
  std::uint64_t ioctls = 0;  ///< on the line request; the request itself not included
  std::uint64_t bytes_written = 0;
  std::uint64_t pixels_read = 0;
  std::uint64_t direction_changes = 0;  ///< SET_CONFIG calls (data lines in <-> out)
};

class GpioChipBus final : public beeloop::firmware::ChipBus {
 public:
  /// Ioctls per WriteByte, whatever came before: the data + WNR step is a
  /// SET_VALUES, or the SET_CONFIG back to output after a read.
  static constexpr int kIoctlsPerWriteByte = 3;
  /// Ioctls per ReadPixel after a write (SET_CONFIG to input with WNR low,
  /// CS high, GET_VALUES, CS low) ...
  static constexpr int kIoctlsPerReadPixelAfterWrite = 4;
  /// ... and after another read, when the lines are already inputs and WNR low.
  static constexpr int kIoctlsPerReadPixelAfterRead = 3;
  /// Minimum CS pulse width (write) and CS-to-sample settling (read), us.
  static constexpr std::uint32_t kStrobeHoldUs = 1;

  /// Validates `pins`, opens the chip, requests the ten lines as outputs
  /// (data 0, WNR 1, CS 0: idle, in write direction) and closes the chip fd
  /// again (the line request keeps the chip alive). Throws
  /// std::invalid_argument for bad pins and HardwareError when the chip
  /// cannot be opened or the lines cannot be requested.
  explicit GpioChipBus(const GpioBusPins& pins, GpioSyscalls& sys = RealGpioSyscalls());
  ~GpioChipBus();

  /// Throws HardwareError when an ioctl fails; CS is driven low once more
  /// (best effort) so that a retry starts from an idle bus.
  void WriteByte(std::uint8_t byte) override;
  /// Throws HardwareError when an ioctl fails (CS driven low as above).
  std::uint8_t ReadPixel() override;
  /// Busy-waits on CLOCK_MONOTONIC: a sleep would take tens of microseconds.
  void DelayUs(std::uint32_t us) override;

  [[nodiscard]] const GpioBusCounters& counters() const { return counters_; }
  [[nodiscard]] const GpioBusPins& pins() const { return pins_; }

 private:
  enum class DataDirection { kOutput, kInput, kUnknown };

  void RequestLines(int chip_fd);
  void SetValues(std::uint64_t bits, std::uint64_t mask, const char* step, const char* cycle);
  std::uint64_t GetValues(std::uint64_t mask, const char* step, const char* cycle);
  void SetConfig(DataDirection data, std::uint8_t data_bits, bool wnr_high, const char* step,
                 const char* cycle);
  int LineIoctl(unsigned long request, void* arg);
  [[noreturn]] void FailCycle(const char* step, const char* cycle, int err);

  GpioBusPins pins_;
  GpioSyscalls& sys_;
  int line_fd_ = -1;
  // Invariant between cycles: data outputs <=> WNR high; CS always low.
  DataDirection direction_ = DataDirection::kOutput;
  GpioBusCounters counters_{};
};

}  // namespace beeloop::hardware
