#pragma once
/// A GPIO character device at pin level, behind the GpioSyscalls seam: the
/// uAPI v2 ioctls GpioChipBus issues, applied as gpiolib-cdev applies them,
/// and the wires to a FireflySmall's bus (any firmware::ChipBus: the chip
/// emulator on the emulated GPIO bench, a recorder in the unit tests).
///
/// It knows the board's wiring (which chip offset goes to which Firefly pin),
/// not the bus's internal line order, and keeps the host's side of each line
/// (requested, output, output value, bias) as the kernel does. After every
/// ioctl it looks at the pin levels the way the Firefly would: a CS rising
/// edge with WNR high latches D0-D7 as a written byte; a CS rising edge with
/// WNR low makes the chip drive D0-D7 with the next pixel until CS falls.
/// Anything a real bus would get wrong (a race between CS and another line
/// in one call, short strobes, bus contention, sampling undriven lines) is
/// recorded as a violation.
///
/// A data line nobody drives reads its bias: high with a pull-up, low with a
/// pull-down, and a fresh random level at every sample with neither (or when
/// the emulated chip ignores bias flags, as some GPIO drivers do): a
/// floating bus.

#include <cstdint>
#include <functional>
#include <map>
#include <random>
#include <set>
#include <string>
#include <vector>

#include "beeloop/firmware/chip_bus.hpp"
#include "beeloop/hardware/gpio_bus.hpp"

struct gpio_v2_line_config;
struct gpio_v2_line_request;
struct gpio_v2_line_values;

namespace beeloop::hardware {

/// Faults of the emulated GPIO bench.
struct GpioFaults {
  /// false: the chip's driver ignores bias flags, so an undriven line floats.
  bool bias_supported = true;
  /// Every Nth GET_VALUES on the line request fails with EIO (0: never).
  std::uint64_t read_error_every = 0;
  std::uint64_t seed = 1;  ///< floating levels
};

class GpioChipEmulator final : public GpioSyscalls {
 public:
  static constexpr int kChipFd = 11;
  static constexpr int kLineFd = 12;

  /// `chip` may be null: nothing on the wires (an empty connector).
  GpioChipEmulator(firmware::ChipBus* chip, const GpioBusPins& wiring, unsigned chip_lines = 32,
                   GpioFaults faults = {});

  // Fault injection for unit tests.
  int open_errno = 0;
  int request_errno = 0;
  std::uint64_t fail_line_ioctl_number = 0;  ///< 1-based; 0: never
  int line_ioctl_errno = 5;                  ///< EIO
  /// The clock that times strobes. The real one gives only lower bounds to
  /// check (a strobe can always take longer); a test that needs a short one
  /// freezes it.
  std::function<std::int64_t()> now_ns;
  /// Keep trace(), one line per strobe and direction change: for unit tests;
  /// off on the emulated bench, where a run makes millions.
  bool record_trace = false;

  int Open(const char* path, int flags) override;
  int Close(int fd) override;
  int Ioctl(int fd, unsigned long request, void* arg) override;

  // What a test inspects.
  [[nodiscard]] const std::vector<std::string>& violations() const { return violations_; }
  [[nodiscard]] const std::vector<std::string>& trace() const { return trace_; }
  [[nodiscard]] std::uint64_t line_ioctls() const { return line_ioctls_; }
  [[nodiscard]] int line_ioctls_of(unsigned long request) const;
  [[nodiscard]] int opens() const { return opens_; }
  [[nodiscard]] const std::set<int>& open_fds() const { return open_fds_; }
  [[nodiscard]] const std::vector<int>& closed_fds() const { return closed_fds_; }
  [[nodiscard]] std::string consumer() const { return consumer_; }
  [[nodiscard]] bool cs_level() const { return Level(wiring_.cs); }
  [[nodiscard]] bool wnr_level() const { return Level(wiring_.wnr); }
  [[nodiscard]] std::uint8_t data_level() const;
  /// "output", "input" or "mixed": the host's direction of D0-D7.
  [[nodiscard]] std::string data_direction() const;
  /// "pull-up", "pull-down" or "none": the bias the host asked for on D0-D7
  /// ("mixed" when the lines differ).
  [[nodiscard]] std::string data_bias() const;
  /// Samples of D0-D7 that read at least one undriven, unbiased line.
  [[nodiscard]] std::uint64_t floating_samples() const { return floating_samples_; }
  /// GET_VALUES that failed by GpioFaults::read_error_every.
  [[nodiscard]] std::uint64_t read_errors() const { return read_errors_; }

 private:
  struct HostLine {
    bool output = false;
    bool value = false;
    std::uint64_t bias = 0;  ///< GPIO_V2_LINE_FLAG_BIAS_* bits
    bool operator==(const HostLine&) const = default;
  };

  void Violation(const std::string& what) { violations_.push_back(what); }
  void Trace(std::string line);
  [[nodiscard]] int DataBit(unsigned offset) const;
  /// The level on a wire: the host's output, else the chip's (D0-D7 during a
  /// read strobe), else its bias; a floating line reads low here (Sample
  /// draws it).
  [[nodiscard]] bool Level(unsigned offset) const;
  /// Level() at a GET_VALUES: a floating data line takes a random level.
  [[nodiscard]] bool Sample(unsigned offset);
  [[nodiscard]] bool Floating(unsigned offset) const;
  [[nodiscard]] bool HostDrivesAllData() const;
  [[nodiscard]] bool HostDrivesAnyData() const;
  int HostChange(const char* what, const std::function<int()>& change);
  int ApplyConfig(const gpio_v2_line_config& config);
  int Request(gpio_v2_line_request& request);
  int SetValues(const gpio_v2_line_values& values);
  int GetValues(gpio_v2_line_values& values);

  firmware::ChipBus* chip_;
  GpioBusPins wiring_;
  unsigned chip_lines_;
  GpioFaults faults_;
  std::mt19937_64 noise_;
  std::vector<unsigned> request_offsets_;  // request index -> chip offset
  std::map<unsigned, HostLine> host_;      // chip offset -> host side
  std::string consumer_;
  bool chip_driving_ = false;
  bool sampled_ = false;
  std::uint8_t driven_byte_ = 0;
  std::int64_t cs_rise_ns_ = 0;
  std::uint64_t line_ioctls_ = 0;
  std::uint64_t get_values_ = 0;
  std::uint64_t floating_samples_ = 0;
  std::uint64_t read_errors_ = 0;
  std::map<unsigned long, int> line_ioctls_by_request_;
  int opens_ = 0;
  std::set<int> open_fds_;
  std::vector<int> closed_fds_;
  std::vector<std::string> violations_;
  std::vector<std::string> trace_;
};

}  // namespace beeloop::hardware
