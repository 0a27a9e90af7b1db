#include "beeloop/hardware/gpio_bus.hpp"

#include <fcntl.h>
#include <linux/gpio.h>
#include <sys/ioctl.h>
#include <time.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <stdexcept>
#include <string>
#include <system_error>

namespace beeloop::hardware {
namespace {

// Index of each role in the line request; bit i of a gpio_v2_line_values
// bitmap is line request index i, so D0-D7 are bits 0-7 and read as a byte.
constexpr unsigned kWnrIndex = 8;
constexpr unsigned kCsIndex = 9;
constexpr unsigned kNumLines = 10;
constexpr std::uint64_t kDataMask = 0xFF;
constexpr std::uint64_t kWnrBit = std::uint64_t{1} << kWnrIndex;
constexpr std::uint64_t kCsBit = std::uint64_t{1} << kCsIndex;
constexpr std::int64_t kNsPerUs = 1000;

const char* RoleName(unsigned index) {
  static constexpr const char* kNames[kNumLines] = {"D0", "D1", "D2", "D3",  "D4",
                                                    "D5", "D6", "D7", "WNR", "CS"};
  return kNames[index];
}

std::array<unsigned, kNumLines> OffsetsByIndex(const GpioBusPins& pins) {
  std::array<unsigned, kNumLines> offsets{};
  for (unsigned i = 0; i < 8; ++i) offsets[i] = pins.data[i];
  offsets[kWnrIndex] = pins.wnr;
  offsets[kCsIndex] = pins.cs;
  return offsets;
}

/// "D0=4 D1=5 ... WNR=12 CS=13": the offsets a user must look for in gpioinfo.
std::string DescribeLines(const GpioBusPins& pins) {
  const auto offsets = OffsetsByIndex(pins);
  std::string text;
  for (unsigned i = 0; i < kNumLines; ++i) {
    if (i != 0) text += ' ';
    text += RoleName(i);
    text += '=';
    text += std::to_string(offsets[i]);
  }
  return text;
}

std::string ErrnoText(int err) {
  return std::generic_category().message(err) + " (errno " + std::to_string(err) + ")";
}

/// What to check for the errors a user can fix; empty for the others.
std::string Hint(int err) {
  switch (err) {
    case ENOENT:
      return "no such GPIO chip (is the board's gpio driver loaded? `ls /dev/gpiochip*`)";
    case EACCES:
    case EPERM:
      return "permission denied (add the user to the gpio group or run with access to "
             "/dev/gpiochipN)";
    case EBUSY:
      return "lines busy (another process holds them): `gpioinfo` names the consumer";
    case ENOTTY:
      return "not a GPIO character device";
    default:
      return {};
  }
}

HardwareError::Kind KindOf(int err) {
  switch (err) {
    case ENOENT:
      return HardwareError::Kind::kNoDevice;
    case EACCES:
    case EPERM:
      return HardwareError::Kind::kPermissionDenied;
    case ENODEV:  // the chip went away under an open line request (unplugged, driver unbound)
      return HardwareError::Kind::kDisconnected;
    default:
      return HardwareError::Kind::kIo;
  }
}

std::int64_t MonotonicNowNs() {
  timespec now{};
  ::clock_gettime(CLOCK_MONOTONIC, &now);
  return static_cast<std::int64_t>(now.tv_sec) * 1'000'000'000 + now.tv_nsec;
}

void SpinForNs(std::int64_t duration_ns) {
  const std::int64_t end_ns = MonotonicNowNs() + duration_ns;
  while (MonotonicNowNs() < end_ns) {
  }
}

class LinuxGpioSyscalls final : public GpioSyscalls {
 public:
  int Open(const char* path, int flags) override { return ::open(path, flags); }
  int Ioctl(int fd, unsigned long request, void* arg) override { return ::ioctl(fd, request, arg); }
  int Close(int fd) override { return ::close(fd); }
};

}  // namespace

GpioSyscalls& RealGpioSyscalls() {
  static LinuxGpioSyscalls instance;
  return instance;
}

void ValidateGpioBusPins(const GpioBusPins& pins) {
  const auto offsets = OffsetsByIndex(pins);
  for (unsigned i = 0; i < kNumLines; ++i) {
    for (unsigned j = i + 1; j < kNumLines; ++j) {
      if (offsets[i] == offsets[j]) {
        throw std::invalid_argument("GpioBusPins: line offset " + std::to_string(offsets[i]) +
                                    " is given to both " + RoleName(i) + " and " + RoleName(j) +
                                    "; D0-D7, WNR and CS need ten distinct lines");
      }
    }
  }
  if (pins.consumer.size() >= GPIO_MAX_NAME_SIZE) {
    throw std::invalid_argument("GpioBusPins: consumer label '" + pins.consumer + "' has " +
                                std::to_string(pins.consumer.size()) +
                                " characters; the kernel keeps at most " +
                                std::to_string(GPIO_MAX_NAME_SIZE - 1));
  }
}

GpioChipBus::GpioChipBus(const GpioBusPins& pins, GpioSyscalls& sys) : pins_(pins), sys_(sys) {
  ValidateGpioBusPins(pins_);
  const int chip_fd = sys_.Open(pins_.chip_path.c_str(), O_RDWR | O_CLOEXEC);
  if (chip_fd < 0) {
    const int err = errno;
    std::string message = "cannot open GPIO chip " + pins_.chip_path + ": " + ErrnoText(err);
    if (const std::string hint = Hint(err); !hint.empty()) message += ": " + hint;
    throw HardwareError(KindOf(err), message);
  }
  try {
    RequestLines(chip_fd);
  } catch (...) {
    sys_.Close(chip_fd);
    throw;
  }
  // The line request holds its own reference to the chip, so the chip fd is
  // not needed for bus traffic; a close failure here loses nothing.
  sys_.Close(chip_fd);
}

GpioChipBus::~GpioChipBus() {
  if (line_fd_ >= 0) sys_.Close(line_fd_);
}

void GpioChipBus::RequestLines(int chip_fd) {
  gpio_v2_line_request request{};  // zeroed: the kernel rejects non-zero padding
  const auto offsets = OffsetsByIndex(pins_);
  for (unsigned i = 0; i < kNumLines; ++i) request.offsets[i] = offsets[i];
  std::memcpy(request.consumer, pins_.consumer.c_str(), pins_.consumer.size() + 1);
  request.num_lines = kNumLines;
  // All outputs from the first instant, CS low: the chip sees no strobe while
  // the host takes the lines, and WNR high matches the data direction.
  request.config.flags = GPIO_V2_LINE_FLAG_OUTPUT;
  request.config.num_attrs = 1;
  request.config.attrs[0].attr.id = GPIO_V2_LINE_ATTR_ID_OUTPUT_VALUES;
  request.config.attrs[0].attr.values = kWnrBit;
  request.config.attrs[0].mask = kDataMask | kWnrBit | kCsBit;

  if (sys_.Ioctl(chip_fd, GPIO_V2_GET_LINE_IOCTL, &request) < 0) {
    const int err = errno;
    std::string message = "cannot request lines " + DescribeLines(pins_) + " on GPIO chip " +
                          pins_.chip_path + ": " + ErrnoText(err);
    std::string hint = Hint(err);
    if (err == EINVAL) {
      // The usual cause is an offset beyond the chip; the chip info says so.
      gpiochip_info info{};
      if (sys_.Ioctl(chip_fd, GPIO_GET_CHIPINFO_IOCTL, &info) == 0) {
        for (unsigned i = 0; i < kNumLines && hint.empty(); ++i) {
          if (offsets[i] >= info.lines) {
            hint = std::string(RoleName(i)) + " = line " + std::to_string(offsets[i]) +
                   " is beyond the chip's " + std::to_string(info.lines) + " lines (" + info.name +
                   ", \"" + info.label + "\"; `gpioinfo` lists them)";
          }
        }
      }
      if (hint.empty()) hint = "request rejected (the bus needs GPIO uAPI v2: Linux >= 5.10)";
    }
    if (!hint.empty()) message += ": " + hint;
    throw HardwareError(KindOf(err), message);
  }
  line_fd_ = request.fd;
}

int GpioChipBus::LineIoctl(unsigned long request, void* arg) {
  int rc = 0;
  do {
    ++counters_.ioctls;
    rc = sys_.Ioctl(line_fd_, request, arg);
  } while (rc < 0 && errno == EINTR);
  return rc;
}

void GpioChipBus::FailCycle(const char* step, const char* cycle, int err) {
  // The lines' state is unknown now: the next cycle reconfigures them all.
  direction_ = DataDirection::kUnknown;
  gpio_v2_line_values cs_low{};
  cs_low.mask = kCsBit;
  (void)LineIoctl(GPIO_V2_LINE_SET_VALUES_IOCTL, &cs_low);
  throw HardwareError(KindOf(err), "GPIO bus on " + pins_.chip_path + " (" + DescribeLines(pins_) +
                                       "): " + step + " failed during " + cycle + ": " +
                                       ErrnoText(err));
}

void GpioChipBus::SetValues(std::uint64_t bits, std::uint64_t mask, const char* step,
                            const char* cycle) {
  gpio_v2_line_values values{};
  values.bits = bits;
  values.mask = mask;
  if (LineIoctl(GPIO_V2_LINE_SET_VALUES_IOCTL, &values) < 0) FailCycle(step, cycle, errno);
}

std::uint64_t GpioChipBus::GetValues(std::uint64_t mask, const char* step, const char* cycle) {
  gpio_v2_line_values values{};
  values.mask = mask;
  if (LineIoctl(GPIO_V2_LINE_GET_VALUES_IOCTL, &values) < 0) FailCycle(step, cycle, errno);
  return values.bits & mask;
}

void GpioChipBus::SetConfig(DataDirection data, std::uint8_t data_bits, bool wnr_high,
                            const char* step, const char* cycle) {
  gpio_v2_line_config config{};
  config.flags = GPIO_V2_LINE_FLAG_OUTPUT;
  std::uint32_t n = 0;
  if (data == DataDirection::kInput) {
    config.attrs[n].attr.id = GPIO_V2_LINE_ATTR_ID_FLAGS;
    // Pull-ups: with no chip driving them (an empty connector, a chip
    // unpowered) the lines read 0xFF, one value, rather than float; the
    // probe and the contrast floor take a uniform bus for no chip.
    config.attrs[n].attr.flags = GPIO_V2_LINE_FLAG_INPUT | GPIO_V2_LINE_FLAG_BIAS_PULL_UP;
    config.attrs[n].mask = kDataMask;
    ++n;
  }
  // SET_CONFIG drives every output line it names to its value here, or to 0
  // if none is given, so WNR and CS (and data when output) are always listed.
  config.attrs[n].attr.id = GPIO_V2_LINE_ATTR_ID_OUTPUT_VALUES;
  config.attrs[n].attr.values = data_bits | (wnr_high ? kWnrBit : 0);
  config.attrs[n].mask = (data == DataDirection::kOutput ? kDataMask : 0) | kWnrBit | kCsBit;
  ++n;
  config.num_attrs = n;
  ++counters_.direction_changes;
  if (LineIoctl(GPIO_V2_LINE_SET_CONFIG_IOCTL, &config) < 0) FailCycle(step, cycle, errno);
  direction_ = data;
}

void GpioChipBus::WriteByte(std::uint8_t byte) {
  static constexpr const char* kCycle = "WriteByte";
  if (direction_ == DataDirection::kOutput) {
    SetValues(byte | kWnrBit, kDataMask | kWnrBit, "SET_VALUES (data, WNR high)", kCycle);
  } else {
    SetConfig(DataDirection::kOutput, byte, true, "SET_CONFIG (data to output, WNR high)", kCycle);
  }
  SetValues(kCsBit, kCsBit, "SET_VALUES (CS high)", kCycle);
  // The CS edge is in the past once the ioctl has returned.
  SpinForNs(kStrobeHoldUs * kNsPerUs);
  SetValues(0, kCsBit, "SET_VALUES (CS low)", kCycle);
  ++counters_.bytes_written;
}

std::uint8_t GpioChipBus::ReadPixel() {
  static constexpr const char* kCycle = "ReadPixel";
  if (direction_ != DataDirection::kInput) {
    // Lines 0-7 stop driving and WNR goes low in one call; CS stays low, so
    // the chip does not drive the bus until the next step.
    SetConfig(DataDirection::kInput, 0, false, "SET_CONFIG (data to input, WNR low)", kCycle);
  }
  SetValues(kCsBit, kCsBit, "SET_VALUES (CS high)", kCycle);
  SpinForNs(kStrobeHoldUs * kNsPerUs);
  const auto code = static_cast<std::uint8_t>(GetValues(kDataMask, "GET_VALUES (D0-D7)", kCycle));
  SetValues(0, kCsBit, "SET_VALUES (CS low)", kCycle);
  ++counters_.pixels_read;
  return code;
}

void GpioChipBus::DelayUs(std::uint32_t us) { SpinForNs(static_cast<std::int64_t>(us) * kNsPerUs); }

}  // namespace beeloop::hardware
