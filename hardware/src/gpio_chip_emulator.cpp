#include "beeloop/hardware/gpio_chip_emulator.hpp"

#include <fcntl.h>
#include <linux/gpio.h>
#include <time.h>

#include <cerrno>
#include <cstdio>

namespace beeloop::hardware {
namespace {

constexpr std::uint64_t kBiasFlags = GPIO_V2_LINE_FLAG_BIAS_PULL_UP |
                                     GPIO_V2_LINE_FLAG_BIAS_PULL_DOWN |
                                     GPIO_V2_LINE_FLAG_BIAS_DISABLED;

std::int64_t MonotonicNs() {
  timespec now{};
  ::clock_gettime(CLOCK_MONOTONIC, &now);
  return static_cast<std::int64_t>(now.tv_sec) * 1'000'000'000 + now.tv_nsec;
}

std::string Hex(unsigned byte) {
  char text[8];
  std::snprintf(text, sizeof text, "0x%02X", byte);
  return text;
}

int Fail(int err) {
  errno = err;
  return -1;
}

}  // namespace

GpioChipEmulator::GpioChipEmulator(firmware::ChipBus* chip, const GpioBusPins& wiring,
                                   unsigned chip_lines, GpioFaults faults)
    : now_ns(MonotonicNs),
      chip_(chip),
      wiring_(wiring),
      chip_lines_(chip_lines),
      faults_(faults),
      noise_(faults.seed) {}

int GpioChipEmulator::Open(const char* path, int flags) {
  ++opens_;
  if (path != wiring_.chip_path) return Fail(ENOENT);
  if (open_errno != 0) return Fail(open_errno);
  if ((flags & O_ACCMODE) != O_RDWR) Violation("chip opened without O_RDWR");
  open_fds_.insert(kChipFd);
  return kChipFd;
}

int GpioChipEmulator::Close(int fd) {
  if (open_fds_.erase(fd) == 0) return Fail(EBADF);
  closed_fds_.push_back(fd);
  if (fd == kLineFd) {
    // As the kernel: closing the request releases its lines to the next holder.
    request_offsets_.clear();
    host_.clear();
    chip_driving_ = false;
  }
  return 0;
}

int GpioChipEmulator::Ioctl(int fd, unsigned long request, void* arg) {
  if (open_fds_.count(fd) == 0) return Fail(EBADF);
  if (fd == kChipFd) {
    if (request == GPIO_V2_GET_LINE_IOCTL) {
      return Request(*static_cast<gpio_v2_line_request*>(arg));
    }
    if (request == GPIO_GET_CHIPINFO_IOCTL) {
      auto& info = *static_cast<gpiochip_info*>(arg);
      std::snprintf(info.name, sizeof info.name, "gpiochip0");
      std::snprintf(info.label, sizeof info.label, "emulated-bench");
      info.lines = chip_lines_;
      return 0;
    }
    return Fail(EINVAL);
  }
  ++line_ioctls_;
  ++line_ioctls_by_request_[request];
  if (line_ioctls_ == fail_line_ioctl_number) return Fail(line_ioctl_errno);
  if (request == GPIO_V2_LINE_SET_VALUES_IOCTL) {
    return SetValues(*static_cast<gpio_v2_line_values*>(arg));
  }
  if (request == GPIO_V2_LINE_GET_VALUES_IOCTL) {
    if (faults_.read_error_every != 0 && ++get_values_ % faults_.read_error_every == 0) {
      ++read_errors_;
      return Fail(EIO);
    }
    return GetValues(*static_cast<gpio_v2_line_values*>(arg));
  }
  if (request == GPIO_V2_LINE_SET_CONFIG_IOCTL) {
    const auto& config = *static_cast<const gpio_v2_line_config*>(arg);
    return HostChange("SET_CONFIG", [&] { return ApplyConfig(config); });
  }
  return Fail(EINVAL);
}

void GpioChipEmulator::Trace(std::string line) {
  if (record_trace) trace_.push_back(std::move(line));
}

int GpioChipEmulator::line_ioctls_of(unsigned long request) const {
  const auto it = line_ioctls_by_request_.find(request);
  return it == line_ioctls_by_request_.end() ? 0 : it->second;
}

std::uint8_t GpioChipEmulator::data_level() const {
  unsigned byte = 0;
  for (unsigned bit = 0; bit < 8; ++bit) byte |= unsigned{Level(wiring_.data[bit])} << bit;
  return static_cast<std::uint8_t>(byte);
}

std::string GpioChipEmulator::data_direction() const {
  int outputs = 0;
  for (unsigned offset : wiring_.data) outputs += host_.count(offset) && host_.at(offset).output;
  return outputs == 8 ? "output" : outputs == 0 ? "input" : "mixed";
}

std::string GpioChipEmulator::data_bias() const {
  std::set<std::uint64_t> biases;
  for (unsigned offset : wiring_.data) {
    biases.insert(host_.count(offset) ? host_.at(offset).bias : 0);
  }
  if (biases.size() != 1) return "mixed";
  const std::uint64_t bias = *biases.begin();
  return bias == GPIO_V2_LINE_FLAG_BIAS_PULL_UP     ? "pull-up"
         : bias == GPIO_V2_LINE_FLAG_BIAS_PULL_DOWN ? "pull-down"
                                                    : "none";
}

int GpioChipEmulator::DataBit(unsigned offset) const {
  for (int bit = 0; bit < 8; ++bit) {
    if (wiring_.data[static_cast<std::size_t>(bit)] == offset) return bit;
  }
  return -1;
}

bool GpioChipEmulator::Level(unsigned offset) const {
  const auto it = host_.find(offset);
  if (it != host_.end() && it->second.output) return it->second.value;
  const int bit = DataBit(offset);
  if (chip_driving_ && bit >= 0) return ((driven_byte_ >> bit) & 1) != 0;
  if (it != host_.end() && faults_.bias_supported) {
    return it->second.bias == GPIO_V2_LINE_FLAG_BIAS_PULL_UP;
  }
  return false;
}

bool GpioChipEmulator::Floating(unsigned offset) const {
  const auto it = host_.find(offset);
  if (it != host_.end() && it->second.output) return false;
  if (chip_driving_ && DataBit(offset) >= 0) return false;
  if (it == host_.end() || !faults_.bias_supported) return true;
  return it->second.bias != GPIO_V2_LINE_FLAG_BIAS_PULL_UP &&
         it->second.bias != GPIO_V2_LINE_FLAG_BIAS_PULL_DOWN;
}

bool GpioChipEmulator::Sample(unsigned offset) {
  if (DataBit(offset) >= 0 && Floating(offset)) return (noise_() & 1) != 0;
  return Level(offset);
}

bool GpioChipEmulator::HostDrivesAllData() const {
  for (unsigned offset : wiring_.data) {
    if (!host_.count(offset) || !host_.at(offset).output) return false;
  }
  return true;
}

bool GpioChipEmulator::HostDrivesAnyData() const {
  for (unsigned offset : wiring_.data) {
    if (host_.count(offset) && host_.at(offset).output) return true;
  }
  return false;
}

int GpioChipEmulator::HostChange(const char* what, const std::function<int()>& change) {
  const std::map<unsigned, HostLine> before = host_;
  const std::string direction_before = data_direction();
  const bool cs_before = Level(wiring_.cs);
  const bool wnr_before = Level(wiring_.wnr);
  if (const int err = change(); err != 0) return Fail(err);
  const bool cs_after = Level(wiring_.cs);
  const bool wnr_after = Level(wiring_.wnr);

  if (cs_before != cs_after) {
    for (const auto& [offset, line] : host_) {
      const auto old = before.find(offset);
      const bool changed = old == before.end() ? true : !(old->second == line);
      if (offset != wiring_.cs && changed) {
        Violation(std::string(what) + ": CS changed in the same call as line " +
                  std::to_string(offset) + " (no defined order: setup/hold race)");
      }
    }
  }
  if (cs_before && cs_after && wnr_before != wnr_after) Violation("WNR changed while CS high");
  if (data_direction() != direction_before) Trace("D0-D7 to " + data_direction());

  if (!cs_before && cs_after) {
    cs_rise_ns_ = now_ns();
    if (wnr_after) {
      if (!HostDrivesAllData()) Violation("write strobe while D0-D7 not all driven by the host");
      Trace("write " + Hex(data_level()));
      if (chip_ != nullptr) chip_->WriteByte(data_level());
    } else {
      if (chip_ != nullptr) {
        driven_byte_ = chip_->ReadPixel();
        chip_driving_ = true;
      }
      sampled_ = false;
      Trace("read strobe");
    }
  } else if (cs_before && !cs_after) {
    if (now_ns() - cs_rise_ns_ < 1000) Violation("CS pulse shorter than 1 us");
    if (chip_driving_ && !sampled_) Violation("read strobe ended before D0-D7 were sampled");
    chip_driving_ = false;
    Trace("CS low");
  }
  if (chip_driving_ && HostDrivesAnyData()) {
    Violation("bus contention: host drives D0-D7 while the chip does");
  }
  return 0;
}

// gpio_v2_line_config as gpiolib-cdev.c applies it: validated whole first;
// per line, the first FLAGS attribute whose mask covers it overrides
// config.flags, and an output takes the first OUTPUT_VALUES attribute
// covering it, else 0.
int GpioChipEmulator::ApplyConfig(const gpio_v2_line_config& config) {
  if (config.num_attrs > GPIO_V2_LINE_NUM_ATTRS_MAX) return EINVAL;
  for (std::uint32_t pad : config.padding) {
    if (pad != 0) return EINVAL;
  }
  std::vector<std::uint64_t> flags(request_offsets_.size(), config.flags);
  std::vector<bool> values(request_offsets_.size(), false);
  for (std::size_t i = 0; i < request_offsets_.size(); ++i) {
    const std::uint64_t bit = std::uint64_t{1} << i;
    bool flags_set = false;
    bool value_set = false;
    for (std::uint32_t a = 0; a < config.num_attrs; ++a) {
      const auto& attr = config.attrs[a];
      if (attr.attr.padding != 0) return EINVAL;
      if ((attr.mask & bit) == 0) continue;
      if (attr.attr.id == GPIO_V2_LINE_ATTR_ID_FLAGS && !flags_set) {
        flags[i] = attr.attr.flags;
        flags_set = true;
      } else if (attr.attr.id == GPIO_V2_LINE_ATTR_ID_OUTPUT_VALUES && !value_set) {
        values[i] = (attr.attr.values & bit) != 0;
        value_set = true;
      } else if (attr.attr.id < GPIO_V2_LINE_ATTR_ID_FLAGS ||
                 attr.attr.id > GPIO_V2_LINE_ATTR_ID_DEBOUNCE) {
        return EINVAL;
      }
    }
    const bool in = (flags[i] & GPIO_V2_LINE_FLAG_INPUT) != 0;
    const bool out = (flags[i] & GPIO_V2_LINE_FLAG_OUTPUT) != 0;
    if (in && out) return EINVAL;
    // The kernel refuses more than one bias; a bias on an output this
    // emulator refuses too (stricter than gpiolib-cdev, which only asks for
    // a direction: the bus never asks for one).
    const std::uint64_t bias = flags[i] & kBiasFlags;
    if ((bias & (bias - 1)) != 0) return EINVAL;
    if (bias != 0 && !in) return EINVAL;
    if (!in && !out) {
      Violation("line " + std::to_string(request_offsets_[i]) +
                " configured without a direction (older kernels leave it 'as is')");
    }
  }
  for (std::size_t i = 0; i < request_offsets_.size(); ++i) {
    HostLine& line = host_[request_offsets_[i]];
    if ((flags[i] & GPIO_V2_LINE_FLAG_OUTPUT) != 0) {
      line = {true, values[i], 0};
    } else if ((flags[i] & GPIO_V2_LINE_FLAG_INPUT) != 0) {
      line.output = false;
      line.bias = flags[i] & kBiasFlags;
    }
  }
  return 0;
}

int GpioChipEmulator::Request(gpio_v2_line_request& request) {
  if (request_errno != 0) return Fail(request_errno);
  if (request.num_lines == 0 || request.num_lines > GPIO_V2_LINES_MAX) return Fail(EINVAL);
  for (std::uint32_t pad : request.padding) {
    if (pad != 0) return Fail(EINVAL);
  }
  if (request.consumer[GPIO_MAX_NAME_SIZE - 1] != '\0') Violation("consumer not terminated");
  std::set<unsigned> seen;
  for (std::uint32_t i = 0; i < request.num_lines; ++i) {
    if (request.offsets[i] >= chip_lines_) return Fail(EINVAL);
    if (!seen.insert(request.offsets[i]).second) return Fail(EBUSY);
  }
  if (!request_offsets_.empty()) return Fail(EBUSY);  // one holder at a time
  request_offsets_.assign(request.offsets, request.offsets + request.num_lines);
  const int err = HostChange("GET_LINE", [&] { return ApplyConfig(request.config); });
  if (err != 0) {
    request_offsets_.clear();
    return err;
  }
  consumer_ = request.consumer;
  Trace("request");
  open_fds_.insert(kLineFd);
  request.fd = kLineFd;
  return 0;
}

int GpioChipEmulator::SetValues(const gpio_v2_line_values& values) {
  return HostChange("SET_VALUES", [&] {
    bool any = false;
    for (std::size_t i = 0; i < request_offsets_.size(); ++i) {
      if ((values.mask >> i & 1) == 0) continue;
      if (!host_[request_offsets_[i]].output) return EPERM;  // as the kernel: no setting inputs
      any = true;
    }
    if (!any) return EINVAL;
    for (std::size_t i = 0; i < request_offsets_.size(); ++i) {
      if ((values.mask >> i & 1) != 0) host_[request_offsets_[i]].value = (values.bits >> i) & 1;
    }
    return 0;
  });
}

int GpioChipEmulator::GetValues(gpio_v2_line_values& values) {
  std::uint64_t bits = 0;
  bool any = false;
  bool sampled_data = false;
  bool floating = false;
  for (std::size_t i = 0; i < request_offsets_.size(); ++i) {
    if ((values.mask >> i & 1) == 0) continue;
    any = true;
    const unsigned offset = request_offsets_[i];
    if (DataBit(offset) >= 0 && !host_[offset].output) {
      sampled_data = true;
      // Sampling an empty connector is what a probe does; only a chip that
      // is there and not driving is a driver's mistake.
      if (chip_ != nullptr && !chip_driving_) {
        Violation("D0-D7 sampled while the chip was not driving them");
      }
      floating = floating || Floating(offset);
    }
    if (Sample(offset)) bits |= std::uint64_t{1} << i;
  }
  if (!any) return Fail(EINVAL);
  if (floating) ++floating_samples_;
  if (sampled_data && chip_driving_) {
    if (now_ns() - cs_rise_ns_ < 1000) Violation("D0-D7 sampled less than 1 us after CS rose");
    sampled_ = true;
    Trace("sample " + Hex(data_level()));
  }
  values.bits = bits;
  return 0;
}

}  // namespace beeloop::hardware
