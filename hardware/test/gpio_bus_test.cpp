#include "beeloop/hardware/gpio_bus.hpp"

#include <fcntl.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <linux/gpio.h>
#include <time.h>

#include <cerrno>
#include <cstdint>
#include <cstdio>
#include <functional>
#include <map>
#include <ostream>
#include <set>
#include <string>
#include <vector>

#include "beeloop/firmware/chip_bus.hpp"
#include "beeloop/firmware/firefly_chip.hpp"
#include "beeloop/firmware/firefly_registers.hpp"
#include "beeloop/hardware/gpio_chip_emulator.hpp"

namespace beeloop::hardware {
namespace {

using ::testing::AllOf;
using ::testing::Contains;
using ::testing::ElementsAre;
using ::testing::HasSubstr;
using ::testing::IsEmpty;
using ::testing::Property;
using ::testing::Throws;
using ::testing::ThrowsMessage;

using Kind = HardwareError::Kind;

namespace fw = beeloop::firmware;

std::int64_t NowNs() {
  timespec now{};
  ::clock_gettime(CLOCK_MONOTONIC, &now);
  return static_cast<std::int64_t>(now.tv_sec) * 1'000'000'000 + now.tv_nsec;
}

std::string Hex(unsigned byte) {
  char text[8];
  std::snprintf(text, sizeof text, "0x%02X", byte);
  return text;
}

// ---------------------------------------------------------------------------
// The chip's side of the bus: what a Firefly decodes, recorded.

struct BusEvent {
  enum class Kind { kWrite, kRead, kDelay };
  Kind kind;
  std::uint32_t value;  // the byte written or read, or the delay in us
  bool operator==(const BusEvent&) const = default;
};

void PrintTo(const BusEvent& e, std::ostream* os) {
  switch (e.kind) {
    case BusEvent::Kind::kWrite:
      *os << "write " << Hex(e.value);
      break;
    case BusEvent::Kind::kRead:
      *os << "read " << Hex(e.value);
      break;
    case BusEvent::Kind::kDelay:
      *os << "delay " << e.value << " us";
      break;
  }
}

/// Records every bus cycle; pixel reads answer from `pixel_source`.
class RecordingBus final : public fw::ChipBus {
 public:
  void WriteByte(std::uint8_t byte) override { events.push_back({BusEvent::Kind::kWrite, byte}); }
  std::uint8_t ReadPixel() override {
    const std::uint8_t code = pixel_source();
    events.push_back({BusEvent::Kind::kRead, code});
    return code;
  }
  void DelayUs(std::uint32_t us) override { events.push_back({BusEvent::Kind::kDelay, us}); }

  /// Bus cycles only: DelayUs never reaches the pins, so a path through the
  /// GPIO lines cannot record it.
  [[nodiscard]] std::vector<BusEvent> Cycles() const {
    std::vector<BusEvent> cycles;
    for (const BusEvent& e : events) {
      if (e.kind != BusEvent::Kind::kDelay) cycles.push_back(e);
    }
    return cycles;
  }
  [[nodiscard]] std::vector<std::uint8_t> Written() const {
    std::vector<std::uint8_t> bytes;
    for (const BusEvent& e : events) {
      if (e.kind == BusEvent::Kind::kWrite) bytes.push_back(static_cast<std::uint8_t>(e.value));
    }
    return bytes;
  }

  std::function<std::uint8_t()> pixel_source = [] { return std::uint8_t{0}; };
  std::vector<BusEvent> events;
};

/// A pixel source that counts up from `first`, the same on every path.
std::function<std::uint8_t()> CountingPixels(std::uint8_t first) {
  return [next = first]() mutable { return next++; };
}

// ---------------------------------------------------------------------------
// The kernel's side: GpioChipEmulator (hardware/gpio_chip_emulator.hpp), the
// uAPI v2 ioctls at pin level, wired to the recorder as the chip.

using FakeGpioChip = GpioChipEmulator;

/// Scrambled on purpose: D0-D7 neither in order nor contiguous, so a bus that
/// confuses line index, offset and bit number reads and writes wrong bytes.
GpioBusPins ScrambledWiring() {
  GpioBusPins pins;
  pins.chip_path = "/dev/gpiochip0";
  pins.data = {17, 3, 22, 9, 0, 31, 12, 5};
  pins.wnr = 27;
  pins.cs = 4;
  return pins;
}

class GpioChipBusTest : public ::testing::Test {
 protected:
  GpioChipBusTest() { kernel_.record_trace = true; }
  GpioBusPins pins_ = ScrambledWiring();
  RecordingBus decoded_;  // what the chip at the end of the wires saw
  FakeGpioChip kernel_{&decoded_, pins_};
};

// ---------------------------------------------------------------------------
// (1)-(3): the chip layer over the pins equals the chip layer on a recorder.

TEST_F(GpioChipBusTest, InitOverThePinsEqualsInitOnARecordingBus) {
  RecordingBus direct;
  fw::FireflyChip(direct).Init();

  GpioChipBus bus(pins_, kernel_);
  fw::FireflyChip(bus).Init();

  EXPECT_EQ(decoded_.Cycles(), direct.Cycles());
  // Independent of both paths: LINREG1 = 0x24 comes first (address 0x38).
  ASSERT_GE(decoded_.Written().size(), 2u);
  EXPECT_EQ(decoded_.Written()[0], 0x80 | 0x38);
  EXPECT_EQ(decoded_.Written()[1], 0x24);
  EXPECT_THAT(kernel_.violations(), IsEmpty());
  EXPECT_EQ(kernel_.consumer(), "beeloop-firefly");
}

TEST_F(GpioChipBusTest, WideRegisterWritePutsBothBytesOnThePins) {
  GpioChipBus bus(pins_, kernel_);
  ASSERT_EQ(fw::FireflyChip(bus).WriteRegister(fw::reg::kHsw, 0xEE), fw::ChipStatus::kOk);

  // 0xEE >> 6 = 3 goes into the address; the low six bits are the data byte.
  EXPECT_THAT(decoded_.Written(), ElementsAre(0x80 | (0x28 + 3), 0x2E));
  // Between cycles the bus idles with the last byte on D0-D7, WNR high, CS low.
  EXPECT_EQ(kernel_.data_level(), 0x2E);
  EXPECT_TRUE(kernel_.wnr_level());
  EXPECT_FALSE(kernel_.cs_level());
  EXPECT_THAT(kernel_.violations(), IsEmpty());
}

TEST_F(GpioChipBusTest, ReadPixelReturnsEveryCodeTheChipDrives) {
  decoded_.pixel_source = CountingPixels(0);
  GpioChipBus bus(pins_, kernel_);
  for (unsigned code = 0; code < 256; ++code) {
    ASSERT_EQ(bus.ReadPixel(), code) << "bit order of D0-D7";
  }
  // As inputs the data lines carry the kernel's pull-ups (docs/hardware.md).
  EXPECT_EQ(kernel_.data_bias(), "pull-up");
  EXPECT_EQ(kernel_.floating_samples(), 0u);
  EXPECT_THAT(kernel_.violations(), IsEmpty());
}

TEST_F(GpioChipBusTest, DataLinesTurnToInputForAReadAndBackToOutputForTheNextWrite) {
  decoded_.pixel_source = CountingPixels(0xA0);
  GpioChipBus bus(pins_, kernel_);
  bus.WriteByte(0x12);
  EXPECT_EQ(bus.ReadPixel(), 0xA0);
  EXPECT_EQ(kernel_.data_direction(), "input");
  EXPECT_EQ(bus.ReadPixel(), 0xA1);
  bus.WriteByte(0x34);
  EXPECT_EQ(kernel_.data_direction(), "output");

  EXPECT_THAT(kernel_.trace(),
              ElementsAre("D0-D7 to output", "request",  // the request takes the lines as outputs
                          "write 0x12", "CS low", "D0-D7 to input", "read strobe", "sample 0xA0",
                          "CS low", "read strobe", "sample 0xA1", "CS low",  // no reconfiguration
                          "D0-D7 to output", "write 0x34", "CS low"));
  EXPECT_EQ(bus.counters().direction_changes, 2u);
  EXPECT_THAT(kernel_.violations(), IsEmpty());
}

TEST_F(GpioChipBusTest, FrameOverThePinsEqualsFrameOnARecordingBus) {
  // 32 x 32 physical pixels binned 4 x 4: 8 x 8 superpixels.
  const fw::ChipMode mode = fw::CentredSquareMode(32, 4, 4);
  std::vector<std::uint8_t> direct_frame(mode.output_pixels());
  std::vector<std::uint8_t> gpio_frame(mode.output_pixels());

  RecordingBus direct;
  direct.pixel_source = CountingPixels(1);
  fw::FireflyChip direct_chip(direct);
  direct_chip.Init();
  ASSERT_EQ(direct_chip.SetMode(mode), fw::ChipStatus::kOk);
  ASSERT_EQ(direct_chip.ReadFrame(direct_frame.data(), direct_frame.size()), fw::ChipStatus::kOk);

  decoded_.pixel_source = CountingPixels(1);
  GpioChipBus bus(pins_, kernel_);
  fw::FireflyChip chip(bus);
  chip.Init();
  ASSERT_EQ(chip.SetMode(mode), fw::ChipStatus::kOk);
  ASSERT_EQ(chip.ReadFrame(gpio_frame.data(), gpio_frame.size()), fw::ChipStatus::kOk);

  EXPECT_EQ(decoded_.Cycles(), direct.Cycles());
  EXPECT_EQ(gpio_frame, direct_frame);
  // Independent of both: pixels 1..64 in read order, stored from the end.
  EXPECT_EQ(gpio_frame.front(), 64);
  EXPECT_EQ(gpio_frame.back(), 1);
  EXPECT_THAT(kernel_.violations(), IsEmpty());
}

// ---------------------------------------------------------------------------
// (4) errors.

// With no chip on the wires the pulled-up lines read 0xFF; with a GPIO driver
// that ignores bias they float, and every read is noise.
TEST_F(GpioChipBusTest, AnEmptyBusReadsItsPullUpsOrFloats) {
  GpioChipEmulator pulled(nullptr, pins_);
  GpioChipBus bus(pins_, pulled);
  for (int i = 0; i < 4; ++i) EXPECT_EQ(bus.ReadPixel(), 0xFF);
  EXPECT_EQ(pulled.floating_samples(), 0u);
  EXPECT_THAT(pulled.violations(), IsEmpty());

  GpioFaults no_bias;
  no_bias.bias_supported = false;
  GpioChipEmulator floating(nullptr, pins_, 32, no_bias);
  GpioChipBus loose(pins_, floating);
  std::set<int> codes;
  for (int i = 0; i < 16; ++i) codes.insert(loose.ReadPixel());
  EXPECT_GT(codes.size(), 8u);
  EXPECT_EQ(floating.floating_samples(), 16u);
}

TEST_F(GpioChipBusTest, MissingChipSaysWhatToCheck) {
  pins_.chip_path = "/dev/gpiochip7";
  EXPECT_THAT([&] { GpioChipBus bus(pins_, kernel_); },
              ThrowsMessage<HardwareError>(
                  AllOf(HasSubstr("/dev/gpiochip7"), HasSubstr("No such file or directory"),
                        HasSubstr("no such GPIO chip (is the board's gpio driver loaded? "
                                  "`ls /dev/gpiochip*`)"))));
  EXPECT_THAT([&] { GpioChipBus bus(pins_, kernel_); },
              Throws<HardwareError>(Property(&HardwareError::kind, Kind::kNoDevice)));
}

TEST_F(GpioChipBusTest, PermissionDeniedSaysWhatToCheck) {
  kernel_.open_errno = EACCES;
  EXPECT_THAT([&] { GpioChipBus bus(pins_, kernel_); },
              ThrowsMessage<HardwareError>(
                  AllOf(HasSubstr("/dev/gpiochip0"), HasSubstr("Permission denied"),
                        HasSubstr("permission denied (add the user to the gpio group or run with "
                                  "access to /dev/gpiochipN)"))));
  EXPECT_THAT([&] { GpioChipBus bus(pins_, kernel_); },
              Throws<HardwareError>(Property(&HardwareError::kind, Kind::kPermissionDenied)));
}

TEST_F(GpioChipBusTest, RequestNotPermittedSaysWhatToCheck) {
  kernel_.request_errno = EPERM;
  EXPECT_THAT([&] { GpioChipBus bus(pins_, kernel_); },
              ThrowsMessage<HardwareError>(HasSubstr("permission denied (add the user")));
  EXPECT_THAT(kernel_.open_fds(), IsEmpty()) << "chip fd leaked";
}

TEST_F(GpioChipBusTest, BusyLinesNameTheOffsets) {
  kernel_.request_errno = EBUSY;
  EXPECT_THAT([&] { GpioChipBus bus(pins_, kernel_); },
              ThrowsMessage<HardwareError>(AllOf(
                  HasSubstr("/dev/gpiochip0"), HasSubstr("D0=17 D1=3 D2=22"),
                  HasSubstr("WNR=27 CS=4"), HasSubstr("lines busy (another process holds them)"))));
  EXPECT_THAT(kernel_.open_fds(), IsEmpty()) << "chip fd leaked";
}

TEST_F(GpioChipBusTest, SecondBusOnTheSameLinesIsBusy) {
  GpioChipBus first(pins_, kernel_);
  EXPECT_THAT([&] { GpioChipBus second(pins_, kernel_); },
              ThrowsMessage<HardwareError>(HasSubstr("lines busy")));
}

TEST_F(GpioChipBusTest, OffsetBeyondTheChipIsNamed) {
  FakeGpioChip small_chip(&decoded_, pins_, /*chip_lines=*/24);
  EXPECT_THAT([&] { GpioChipBus bus(pins_, small_chip); },
              ThrowsMessage<HardwareError>(
                  HasSubstr("D5 = line 31 is beyond the chip's 24 lines (gpiochip0")));
}

TEST_F(GpioChipBusTest, DuplicateOffsetIsRejectedBeforeTheChipIsOpened) {
  pins_.wnr = pins_.data[2];
  EXPECT_THAT([&] { GpioChipBus bus(pins_, kernel_); },
              ThrowsMessage<std::invalid_argument>(
                  HasSubstr("line offset 22 is given to both D2 and WNR")));
  pins_ = ScrambledWiring();
  pins_.cs = pins_.data[7];
  EXPECT_THAT(
      [&] { ValidateGpioBusPins(pins_); },
      ThrowsMessage<std::invalid_argument>(HasSubstr("offset 5 is given to both D7 and CS")));
  EXPECT_EQ(kernel_.opens(), 0);
}

TEST_F(GpioChipBusTest, OverlongConsumerIsRejected) {
  pins_.consumer = std::string(32, 'x');
  EXPECT_THAT([&] { ValidateGpioBusPins(pins_); },
              ThrowsMessage<std::invalid_argument>(HasSubstr("at most 31")));
  pins_.consumer = std::string(31, 'x');
  EXPECT_NO_THROW(ValidateGpioBusPins(pins_));
}

TEST_F(GpioChipBusTest, FailedWriteStrobeThrowsLeavesCsLowAndTheBusRecovers) {
  GpioChipBus bus(pins_, kernel_);
  kernel_.fail_line_ioctl_number = 2;  // the first WriteByte's CS-high step
  EXPECT_THAT([&] { bus.WriteByte(0x55); },
              ThrowsMessage<HardwareError>(
                  AllOf(HasSubstr("SET_VALUES (CS high) failed during WriteByte"),
                        HasSubstr("Input/output error"), HasSubstr("/dev/gpiochip0"))));
  EXPECT_FALSE(kernel_.cs_level());
  kernel_.fail_line_ioctl_number = kernel_.line_ioctls() + 1;
  EXPECT_THAT([&] { bus.WriteByte(0x55); },
              Throws<HardwareError>(Property(&HardwareError::kind, Kind::kIo)));
  bus.WriteByte(0x42);
  EXPECT_THAT(decoded_.Written(), ElementsAre(0x42));
  EXPECT_THAT(kernel_.violations(), IsEmpty());
}

TEST_F(GpioChipBusTest, FailedSampleThrowsEndsTheStrobeAndTheBusRecovers) {
  decoded_.pixel_source = CountingPixels(7);
  GpioChipBus bus(pins_, kernel_);
  kernel_.fail_line_ioctl_number = 3;  // config, CS high, then GET_VALUES
  EXPECT_THAT(
      [&] { (void)bus.ReadPixel(); },
      ThrowsMessage<HardwareError>(HasSubstr("GET_VALUES (D0-D7) failed during ReadPixel")));
  EXPECT_FALSE(kernel_.cs_level());
  EXPECT_EQ(bus.ReadPixel(), 8);
  // The aborted strobe ended unsampled: the fake notices, as a chip would not.
  EXPECT_THAT(kernel_.violations(), ElementsAre(HasSubstr("ended before D0-D7 were sampled")));
}

TEST_F(GpioChipBusTest, ChipGoneUnderTheRequestIsADisconnect) {
  GpioChipBus bus(pins_, kernel_);
  kernel_.fail_line_ioctl_number = 1;
  kernel_.line_ioctl_errno = ENODEV;
  EXPECT_THAT([&] { bus.WriteByte(0x01); },
              Throws<HardwareError>(Property(&HardwareError::kind, Kind::kDisconnected)));
}

TEST_F(GpioChipBusTest, DestructorClosesTheLineRequestAndTheChipFdIsClosedAtOnce) {
  {
    GpioChipBus bus(pins_, kernel_);
    EXPECT_THAT(kernel_.closed_fds(), ElementsAre(FakeGpioChip::kChipFd));
    EXPECT_THAT(kernel_.open_fds(), ElementsAre(FakeGpioChip::kLineFd));
  }
  EXPECT_THAT(kernel_.open_fds(), IsEmpty());
  EXPECT_THAT(kernel_.closed_fds(), ElementsAre(FakeGpioChip::kChipFd, FakeGpioChip::kLineFd));
}

// ---------------------------------------------------------------------------
// (5) cost: ioctls per cycle, counted by the kernel side.

TEST_F(GpioChipBusTest, WriteByteCostsThreeIoctlsWhateverCameBefore) {
  GpioChipBus bus(pins_, kernel_);
  for (int i = 0; i < 10; ++i) bus.WriteByte(static_cast<std::uint8_t>(i));
  EXPECT_EQ(kernel_.line_ioctls(), 30u);
  EXPECT_EQ(kernel_.line_ioctls_of(GPIO_V2_LINE_SET_VALUES_IOCTL), 30);

  (void)bus.ReadPixel();
  const std::uint64_t before = kernel_.line_ioctls();
  bus.WriteByte(0x01);  // data back to output, folded into the SET_CONFIG
  EXPECT_EQ(kernel_.line_ioctls() - before, 3u);
  EXPECT_EQ(GpioChipBus::kIoctlsPerWriteByte, 3);
  EXPECT_EQ(bus.counters().ioctls, kernel_.line_ioctls());
  EXPECT_EQ(bus.counters().bytes_written, 11u);
}

TEST_F(GpioChipBusTest, ReadPixelCostsFourIoctlsAfterAWriteAndThreeAfterARead) {
  GpioChipBus bus(pins_, kernel_);
  bus.WriteByte(0x00);
  std::uint64_t before = kernel_.line_ioctls();
  (void)bus.ReadPixel();
  EXPECT_EQ(kernel_.line_ioctls() - before, 4u);
  EXPECT_EQ(kernel_.line_ioctls_of(GPIO_V2_LINE_SET_CONFIG_IOCTL), 1);
  EXPECT_EQ(kernel_.line_ioctls_of(GPIO_V2_LINE_GET_VALUES_IOCTL), 1);
  before = kernel_.line_ioctls();
  (void)bus.ReadPixel();
  EXPECT_EQ(kernel_.line_ioctls() - before, 3u);
  EXPECT_EQ(GpioChipBus::kIoctlsPerReadPixelAfterWrite, 4);
  EXPECT_EQ(GpioChipBus::kIoctlsPerReadPixelAfterRead, 3);
  EXPECT_EQ(bus.counters().ioctls, kernel_.line_ioctls());
  EXPECT_EQ(bus.counters().pixels_read, 2u);
}

TEST_F(GpioChipBusTest, FrameCostIsTenIoctlsPerPixelAndTwentyFourPerRow) {
  GpioChipBus bus(pins_, kernel_);
  fw::FireflyChip chip(bus);
  chip.Init();
  const fw::ChipMode mode = fw::CentredSquareMode(64, 8, 8);  // 8 x 8 superpixels
  ASSERT_EQ(chip.SetMode(mode), fw::ChipStatus::kOk);
  std::vector<std::uint8_t> frame(mode.output_pixels());
  const std::uint64_t before = kernel_.line_ioctls();
  ASSERT_EQ(chip.ReadFrame(frame.data(), frame.size()), fw::ChipStatus::kOk);
  // Per row: ROWSEL + three AMPOP writes = 8 bytes x 3. Per pixel: COLSEL
  // (2 bytes x 3) + a read after a write (4).
  EXPECT_EQ(kernel_.line_ioctls() - before, 8u * 24u + 64u * 10u);
  EXPECT_THAT(kernel_.violations(), IsEmpty());
}

TEST_F(GpioChipBusTest, DelayUsWaitsAtLeastThatLongWithoutTouchingTheLines) {
  GpioChipBus bus(pins_, kernel_);
  const std::uint64_t before = kernel_.line_ioctls();
  const std::int64_t start_ns = NowNs();
  bus.DelayUs(50);
  EXPECT_GE(NowNs() - start_ns, 50'000);  // a lower bound, not a speed threshold
  EXPECT_EQ(kernel_.line_ioctls(), before);
}

// ---------------------------------------------------------------------------
// The fake itself must be able to fail: feed it what a wrong bus would do.

class FakeGpioChipTest : public GpioChipBusTest {
 protected:
  void SetUp() override {
    ASSERT_EQ(kernel_.Open("/dev/gpiochip0", O_RDWR), FakeGpioChip::kChipFd);
    gpio_v2_line_request request{};
    request.num_lines = 10;
    for (unsigned i = 0; i < 8; ++i) request.offsets[i] = pins_.data[i];
    request.offsets[8] = pins_.wnr;
    request.offsets[9] = pins_.cs;
    request.config.flags = GPIO_V2_LINE_FLAG_OUTPUT;
    ASSERT_EQ(kernel_.Ioctl(FakeGpioChip::kChipFd, GPIO_V2_GET_LINE_IOCTL, &request), 0);
  }
  int Set(std::uint64_t bits, std::uint64_t mask) {
    gpio_v2_line_values values{bits, mask};
    return kernel_.Ioctl(FakeGpioChip::kLineFd, GPIO_V2_LINE_SET_VALUES_IOCTL, &values);
  }
  static constexpr std::uint64_t kWnr = 1u << 8;
  static constexpr std::uint64_t kCs = 1u << 9;
};

TEST_F(FakeGpioChipTest, CsRaisedTogetherWithDataIsARace) {
  ASSERT_EQ(Set(0x5A | kWnr | kCs, 0xFF | kWnr | kCs), 0);
  EXPECT_THAT(kernel_.violations(), Contains(HasSubstr("setup/hold race")));
  EXPECT_THAT(decoded_.Written(), ElementsAre(0x5A));
}

TEST_F(FakeGpioChipTest, ShortStrobeAndSettingAnInputAreCaught) {
  kernel_.now_ns = [] { return std::int64_t{5'000}; };  // no time passes
  ASSERT_EQ(Set(kWnr, kWnr), 0);
  ASSERT_EQ(Set(kCs, kCs), 0);
  ASSERT_EQ(Set(0, kCs), 0);
  EXPECT_THAT(kernel_.violations(), ElementsAre("CS pulse shorter than 1 us"));

  gpio_v2_line_config config{};
  config.flags = GPIO_V2_LINE_FLAG_INPUT;  // every line, and no output values
  ASSERT_EQ(kernel_.Ioctl(FakeGpioChip::kLineFd, GPIO_V2_LINE_SET_CONFIG_IOCTL, &config), 0);
  EXPECT_EQ(Set(kCs, kCs), -1);
  EXPECT_EQ(errno, EPERM);
}

TEST_F(FakeGpioChipTest, SetConfigWithoutOutputValuesDrivesOutputsLow) {
  ASSERT_EQ(Set(kWnr, kWnr), 0);
  gpio_v2_line_config config{};
  config.flags = GPIO_V2_LINE_FLAG_OUTPUT;
  ASSERT_EQ(kernel_.Ioctl(FakeGpioChip::kLineFd, GPIO_V2_LINE_SET_CONFIG_IOCTL, &config), 0);
  EXPECT_FALSE(kernel_.wnr_level());
}

}  // namespace
}  // namespace beeloop::hardware
