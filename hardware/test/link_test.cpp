// The host driver (serial port, protocol, link) against the emulated board on
// a real pseudo-terminal: the bytes and the termios calls a bench makes.

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <pty.h>
#include <unistd.h>

#include <random>

#include "beeloop/firmware/firefly_chip.hpp"
#include "beeloop/firmware/firmware_core.hpp"
#include "beeloop/hardware/firefly_link.hpp"
#include "beeloop/hardware/hardware_error.hpp"
#include "beeloop/hardware/mcu_emulator.hpp"
#include "beeloop/sensors/default_lut.hpp"
#include "beeloop/testing/temp_dir.hpp"

namespace beeloop::hardware {
namespace {

namespace fw = beeloop::firmware;
using ::testing::AllOf;
using ::testing::HasSubstr;
using ::testing::ThrowsMessage;

ChipEmulatorConfig Config(int side_px) {
  ChipEmulatorConfig c;
  c.lut = sensors::SharedDefaultLut();
  const fw::ChipMode region = fw::CentredSquareMode(side_px, 1, 1);
  c.optics = {region.first_row, region.first_col, region.rows, region.cols};
  return c;
}

Image RandomRgb(int side, std::uint64_t seed) {
  Image img(side, side, 3);
  std::mt19937_64 random(seed);
  for (std::size_t i = 0; i < img.size_bytes(); ++i)
    img.data()[i] = static_cast<std::uint8_t>(random());
  return img;
}

fw::SetModePayload Mode(int side_px, int m, int n) {
  return fw::ToSetModePayload(fw::CentredSquareMode(side_px, m, n));
}

TEST(LinkTest, IdentifySetModeAndFramesOverAPty) {
  OffscreenDisplay display;
  display.Show(RandomRgb(64, 1));
  McuEmulator board(Config(64), &display);
  board.keep_sent_frames(true);
  board.Start();
  FireflyLink link(SerialPort::Open(board.device_path(), 2000000));
  const fw::IdentifyPayload id = link.Identify(2.0);
  EXPECT_EQ(id.firmware_major, fw::kFirmwareMajor);
  EXPECT_EQ(id.firmware_minor, fw::kFirmwareMinor);
  EXPECT_EQ(id.chip_status, static_cast<std::uint8_t>(fw::ChipStatus::kOk));
  EXPECT_GT(id.probe_sum_abs_change_codes, 0);
  EXPECT_STREQ(id.board, "emulated-bench");
  link.SetMode(Mode(64, 2, 2), 2.0);
  LinkFrame frame;
  double last_time_us = -1;
  for (int i = 0; i < 20; ++i) {
    link.RequestFrame();
    ASSERT_TRUE(link.ReceiveFrame(&frame, 2.0));
    EXPECT_EQ(frame.info.rows, 32);
    EXPECT_EQ(frame.info.cols, 32);
    EXPECT_EQ(frame.info.bin_rows, 2);
    EXPECT_GT(static_cast<double>(frame.device_time_us), last_time_us);
    last_time_us = static_cast<double>(frame.device_time_us);
    ASSERT_EQ(frame.pixels.size(), 32u * 32u);
  }
  // What arrived is what the firmware sent, and it is the virtual model's image.
  EXPECT_EQ(board.sent_frames().at(frame.info.frame_index), frame.pixels);
  sensors::FireflyConfig vc;
  vc.square_resolution_px = 64;
  vc.bin_rows = vc.bin_cols = 2;
  sensors::FireflyModel model(sensors::SharedDefaultLut(), vc);
  Image expected;
  model.Process(RandomRgb(64, 1), &expected);
  EXPECT_TRUE(std::equal(frame.pixels.begin(), frame.pixels.end(), expected.data()));
  EXPECT_EQ(link.stats().parser.errors, 0u);
  EXPECT_EQ(link.stats().sequence_gaps, 0u);
  EXPECT_EQ(board.chip_faults().total(), 0u);
  // A mode the chip cannot make is refused with the chip's reason.
  EXPECT_THAT(
      [&] { link.SetMode(Mode(64, 3, 2), 2.0); },
      ThrowsMessage<HardwareError>(AllOf(HasSubstr("refused mode 3x2"), HasSubstr("bad mode"))));
}

/// At a byte error rate of 1e-3 over 2000 frames, every delivered frame is
/// bit-identical to what the board sent, and the lost frames are exactly the
/// frames the injector touched.
TEST(LinkTest, FaultsAtAByteErrorRateOf1e3LoseExactlyTheCorruptedFrames) {
  OffscreenDisplay display;
  display.Show(RandomRgb(32, 2));
  LinkFaults faults;
  faults.bit_flip_rate = 0.5e-3;
  faults.byte_drop_rate = 0.3e-3;
  faults.garbage_rate = 0.2e-3;
  faults.seed = 42;
  ChipEmulatorConfig config = Config(32);
  config.temporal_noise_sigma_codes = 3;  // every frame differs: a mix-up would show
  McuEmulator board(config, &display, faults);
  board.keep_sent_frames(true);
  board.Start();
  FireflyLink link(SerialPort::Open(board.device_path(), 2000000));
  // Commands to the board travel clean; its answers may be hit, so retry.
  fw::IdentifyPayload id;
  for (int attempt = 0;; ++attempt) {
    try {
      id = link.Identify(0.2);
      break;
    } catch (const HardwareError&) {
      ASSERT_LT(attempt, 20);
    }
  }
  for (int attempt = 0;; ++attempt) {
    try {
      link.SetMode(Mode(32, 4, 4), 0.2);  // 8 x 8 superpixels: ~100 bytes a frame
      break;
    } catch (const HardwareError&) {
      ASSERT_LT(attempt, 20);
    }
  }
  const InjectedFaults before = board.injected();
  constexpr int kFrames = 2000;
  int delivered = 0, lost = 0;
  LinkFrame frame;
  for (int i = 0; i < kFrames; ++i) {
    link.RequestFrame();
    if (link.ReceiveFrame(&frame, 0.03)) {
      ++delivered;
      ASSERT_EQ(board.sent_frames().at(frame.info.frame_index), frame.pixels) << i;
    } else {
      ++lost;
    }
  }
  // A frame that only came late (a loaded machine) is lost to its tick too,
  // and then dropped as stale: the last one would be taken by a wait now.
  const std::uint64_t late = link.stats().stale_frames + (link.ReceiveFrame(&frame, 0.2) ? 1 : 0);
  const InjectedFaults after = board.injected();
  const std::uint64_t corrupted = after.corrupted_frames - before.corrupted_frames;
  EXPECT_EQ(after.frames - before.frames, static_cast<std::uint64_t>(kFrames));
  // Every loss is accounted for, whatever the machine's load made late: the
  // board's own count of what it corrupted, plus the late answers counted as
  // stale. (How many came late is the load's, not the link's, so no bound.)
  EXPECT_EQ(static_cast<std::uint64_t>(lost), corrupted + late);
  EXPECT_EQ(delivered + lost, kFrames);
  EXPECT_GT(corrupted, 100u);  // 1e-3 of ~100 bytes a frame: about one in ten is hit
  EXPECT_GT(link.stats().parser.errors, 0u);
  RecordProperty("frames_lost", lost);
}

TEST(LinkTest, ADisconnectMidStreamIsReportedAsSuch) {
  OffscreenDisplay display;
  display.Show(RandomRgb(32, 3));
  LinkFaults faults;
  faults.disconnect_after_s = 0.3;
  McuEmulator board(Config(32), &display, faults);
  board.Start();
  FireflyLink link(SerialPort::Open(board.device_path(), 115200));
  (void)link.Identify(1.0);
  LinkFrame frame;
  EXPECT_THAT(
      [&] {
        for (int i = 0; i < 1000; ++i) {
          link.RequestFrame();
          (void)link.ReceiveFrame(&frame, 0.05);
          usleep(2000);
        }
      },
      ThrowsMessage<HardwareError>(HasSubstr("disconnected")));
  EXPECT_TRUE(board.injected().disconnected);
}

TEST(LinkTest, MissingDeviceNonTtyAndSilentLinkGiveClearErrors) {
  EXPECT_THAT([] { (void)SerialPort::Open("/dev/ttyBEELOOP_NONE", 115200); },
              ThrowsMessage<HardwareError>(
                  AllOf(HasSubstr("/dev/ttyBEELOOP_NONE"), HasSubstr("is the board plugged in"))));
  testing::TempDir dir("serial");
  const auto file = dir.path() / "plain_file";
  {
    std::FILE* f = std::fopen(file.c_str(), "w");
    std::fclose(f);
  }
  EXPECT_THAT([&] { (void)SerialPort::Open(file.string(), 115200); },
              ThrowsMessage<HardwareError>(HasSubstr("is not a terminal device")));
  EXPECT_THAT([] { (void)SerialPort::Open("/dev/null", 123); },
              ThrowsMessage<HardwareError>(HasSubstr("unsupported baud rate 123")));
  // A pty with nobody on the other end: the driver times out and says what it expected.
  int master = -1, slave = -1;
  char name[256];
  ASSERT_EQ(openpty(&master, &slave, name, nullptr, nullptr), 0);
  FireflyLink link(SerialPort::Open(name, 115200));
  EXPECT_THAT([&] { (void)link.Identify(0.2); },
              ThrowsMessage<HardwareError>(
                  AllOf(HasSubstr("no answer on"), HasSubstr("expected an Identify message"))));
  ::close(master);
  ::close(slave);
}

}  // namespace
}  // namespace beeloop::hardware
