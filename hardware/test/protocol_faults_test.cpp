// Faults above the byte layer: well-formed messages that say the wrong thing
// (a mislabelled, short, duplicated, reordered, stalled or corrupted frame, a
// board of another protocol version), injected by the emulated board and
// counted by the host driver; and FrameClock, which keeps a device's clock
// steps and a loop's catch-up ticks out of the flow's interval.

#include <fmt/format.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <random>

#include "beeloop/firmware/firefly_chip.hpp"
#include "beeloop/firmware/protocol.hpp"
#include "beeloop/hardware/firefly_device.hpp"
#include "beeloop/hardware/frame_clock.hpp"
#include "beeloop/hardware/hardware_error.hpp"
#include "beeloop/hardware/stimulus_display.hpp"
#include "beeloop/sensors/default_lut.hpp"

namespace beeloop::hardware {
namespace {

namespace fw = beeloop::firmware;
using ::testing::AllOf;
using ::testing::HasSubstr;
using ::testing::ThrowsMessage;

// ---------------------------------------------------------------- FrameClock

constexpr double kPeriod = 0.01;  // 100 Hz

TEST(FrameClockTest, ASteadyClockWithJitterKeepsItsMeasuredIntervals) {
  FrameClock clock;
  std::mt19937_64 random(3);
  std::uniform_real_distribution<double> jitter(-0.5e-3, 0.5e-3);
  const double board_offset = 123.4;  // the board's clock starts elsewhere
  double previous_device = 0;
  for (int k = 0; k < 1000; ++k) {
    const double tick = k * kPeriod;
    const double device = board_offset + tick + jitter(random);
    const FrameTiming t = clock.Add(tick, device, tick + 0.0002);
    if (k > 0) {
      EXPECT_DOUBLE_EQ(t.interval_s, device - previous_device) << k;
      EXPECT_FALSE(t.fallback || t.clock_step) << k;
    } else {
      EXPECT_EQ(t.exposure_s, 0.0);  // the first frame sits at its tick
    }
    previous_device = device;
  }
  EXPECT_EQ(clock.counts().clock_steps, 0u);
  EXPECT_EQ(clock.counts().interval_fallbacks, 0u);
}

TEST(FrameClockTest, TwoCrystalsThatDriftApartAreTrackedNotStepped) {
  FrameClock clock;
  // 200 ppm, a poor crystal: 20 ms over 100 s, four times the step tolerance.
  for (int k = 0; k < 10000; ++k) {
    const double tick = k * kPeriod;
    (void)clock.Add(tick, tick * (1 + 200e-6), tick);
  }
  EXPECT_EQ(clock.counts().clock_steps, 0u);
}

TEST(FrameClockTest, CatchUpTicksAfterAStallTakeTheTicksInterval) {
  FrameClock clock;
  (void)clock.Add(0.00, 10.000, 0.000);
  (void)clock.Add(0.01, 10.010, 0.010);
  // A 100 ms stall: the next tick's frame comes late, then ticks run back to
  // back, 1 ms apart on both clocks, each for a world that moved 10 ms.
  const FrameTiming late = clock.Add(0.02, 10.110, 0.110);
  EXPECT_TRUE(late.fallback);
  EXPECT_FALSE(late.catch_up);
  EXPECT_NEAR(late.interval_s, kPeriod, 1e-12);
  for (int k = 3; k < 12; ++k) {
    const double host = 0.110 + (k - 2) * 0.001;
    const FrameTiming t = clock.Add(k * kPeriod, 10.0 + host, host);
    EXPECT_TRUE(t.fallback && t.catch_up) << k;
    EXPECT_NEAR(t.interval_s, kPeriod, 1e-12) << k;  // never 1 ms: no 10x flow
  }
  EXPECT_EQ(clock.counts().interval_fallbacks, 10u);
  EXPECT_EQ(clock.counts().catch_up_frames, 9u);
  EXPECT_EQ(clock.counts().clock_steps, 0u);
}

TEST(FrameClockTest, AClockStepIsFlaggedAndThatFrameTakesTheHostsInterval) {
  for (const double step : {-0.0099, -0.009, 0.006, 5.0}) {
    FrameClock clock;
    for (int k = 0; k < 50; ++k) (void)clock.Add(k * kPeriod, 7 + k * kPeriod, k * kPeriod);
    // The host's request comes 10.4 ms after the last: that is the interval.
    const FrameTiming t = clock.Add(50 * kPeriod, 7 + 50 * kPeriod + step, 49 * kPeriod + 0.0104);
    EXPECT_TRUE(t.clock_step) << step;
    EXPECT_NEAR(t.interval_s, 0.0104, 1e-12) << step;
    // The clock runs on from its new offset: no more steps, intervals measured again.
    for (int k = 51; k < 60; ++k) {
      const FrameTiming next = clock.Add(k * kPeriod, 7 + k * kPeriod + step, k * kPeriod);
      EXPECT_FALSE(next.clock_step || next.fallback) << step << " " << k;
      EXPECT_NEAR(next.interval_s, kPeriod, 1e-9);
    }
    EXPECT_EQ(clock.counts().clock_steps, 1u) << step;
  }
}

TEST(FrameClockTest, ALostFrameBetweenTwoMakesTheIntervalTwoPeriods) {
  FrameClock clock;
  (void)clock.Add(0.00, 1.000, 0.00);
  const FrameTiming t = clock.Add(0.02, 1.0201, 0.02);  // the tick at 0.01 lost its frame
  EXPECT_FALSE(t.fallback || t.clock_step);
  EXPECT_NEAR(t.interval_s, 0.0201, 1e-12);
}

// ------------------------------------------------- faults on the emulated board

class ProtocolFaultsTest : public ::testing::Test {
 protected:
  ProtocolFaultsTest() {
    Image grey(64, 64, 3);
    std::mt19937_64 random(5);
    for (std::size_t i = 0; i < grey.size_bytes(); ++i) {
      grey.data()[i] = static_cast<std::uint8_t>(random());
    }
    display_.Show(grey);
    config_.transport = Transport::kEmulated;
    config_.mode = fw::CentredSquareMode(64, 1, 1);
    config_.display = &display_;
    config_.emulated_chip.lut = sensors::SharedDefaultLut();
    config_.emulated_chip.optics = {config_.mode.first_row, config_.mode.first_col, 64, 64};
  }

  /// Opens the device (its settling frame is frame 0) and captures n frames
  /// (frames 1..n); returns the counts.
  DeviceStats CaptureFrames(int n, double timeout_s = 0.05) {
    const auto device = FireflyDevice::Open(config_);
    CapturedFrame frame;
    for (int i = 0; i < n; ++i) {
      if (device->Capture(&frame, timeout_s)) {
        EXPECT_EQ(frame.rows, 64);
        EXPECT_EQ(frame.cols, 64);
      }
    }
    return device->stats();
  }

  static std::uint64_t Lost(const DeviceStats& s, FrameLoss kind) {
    return s.lost_by_kind[static_cast<int>(kind)];
  }

  OffscreenDisplay display_;
  DeviceConfig config_;
};

TEST_F(ProtocolFaultsTest, AFrameLabelledWithAnotherBinningIsRefusedAsSuch) {
  config_.emulated_faults.wrong_binning_every = 5;  // frames 4, 9, ..., 49
  const DeviceStats s = CaptureFrames(50);
  EXPECT_EQ(s.lost, 10u);
  EXPECT_EQ(Lost(s, FrameLoss::kBinning), 10u);
  EXPECT_EQ(s.frames, 40u);
  EXPECT_EQ(s.link_errors, 0u);
}

TEST_F(ProtocolFaultsTest, AFrameOfAnotherSizeIsRefusedAsSuch) {
  config_.emulated_faults.wrong_geometry_every = 5;
  const DeviceStats s = CaptureFrames(50);
  EXPECT_EQ(Lost(s, FrameLoss::kGeometry), 10u);
  EXPECT_EQ(s.lost, 10u);
  EXPECT_EQ(s.link_errors, 0u);
}

TEST_F(ProtocolFaultsTest, DuplicatesAreCountedApartFromGapsAndNeverDelivered) {
  config_.emulated_faults.duplicate_every = 5;
  const DeviceStats s = CaptureFrames(52);  // the duplicates of frames 4..49 all read
  EXPECT_EQ(s.duplicates, 10u);
  EXPECT_EQ(s.stale, 10u);
  EXPECT_EQ(s.sequence_gaps, 0u);  // not 10 x 65,535
  EXPECT_EQ(s.lost, 0u);
  EXPECT_EQ(s.frames, 52u);
}

TEST_F(ProtocolFaultsTest, AFrameThatArrivesAfterItsSuccessorIsAReorderNotAGap) {
  // Frame k is held back: its request times out, k + 1 answers the next, and
  // k arrives after it, a late answer.
  config_.emulated_faults.reorder_every = 5;
  const DeviceStats s = CaptureFrames(52);
  EXPECT_EQ(s.reordered, 10u);
  EXPECT_EQ(s.sequence_gaps, 0u);
  EXPECT_EQ(s.stale, 10u);
  EXPECT_EQ(Lost(s, FrameLoss::kTimeout), 10u);
  EXPECT_EQ(s.lost, 10u);
}

TEST_F(ProtocolFaultsTest, AStallLongerThanTheTimeoutLosesFramesAndTheirAnswersAreStale) {
  config_.emulated_faults.stall_every = 10;
  config_.emulated_faults.stall_s = 0.12;
  const DeviceStats s = CaptureFrames(32);  // frames 9, 19, 29 stall
  // Each stall outlasts one timeout or more (how many depends on the host's
  // scheduling); every request given up on is answered late, and that answer
  // is dropped as stale, never delivered.
  EXPECT_GE(Lost(s, FrameLoss::kTimeout), 3u);
  EXPECT_EQ(s.lost, Lost(s, FrameLoss::kTimeout));
  EXPECT_EQ(s.stale, Lost(s, FrameLoss::kTimeout));
  EXPECT_EQ(s.sequence_gaps, 0u);
  EXPECT_EQ(s.frames + s.lost, 32u);
}

TEST_F(ProtocolFaultsTest, PeriodicCorruptionIsAbandonedAtOnceNotWaitedOut) {
  config_.emulated_faults.corrupt_every = 7;  // frames 6, 13, ..., 48
  // A timeout far longer than the run: had a corrupted frame been waited for,
  // it would show as a timeout (and take 10 s each).
  const DeviceStats s = CaptureFrames(50, 10.0);
  EXPECT_EQ(Lost(s, FrameLoss::kCorrupt), 7u);
  EXPECT_EQ(Lost(s, FrameLoss::kTimeout), 0u);
  EXPECT_EQ(s.link_errors, 7u);
  EXPECT_EQ(s.frames, 43u);
  // The board sent each of them under its own number, which the host never
  // saw intact: exactly the messages dropped, as gaps.
  EXPECT_EQ(s.sequence_gaps, 7u);
}

TEST_F(ProtocolFaultsTest, ABoardOfAnotherProtocolVersionIsNamedWithBothVersions) {
  config_.emulated_faults.protocol_version = int{fw::kProtocolVersion} + 1;
  config_.answer_timeout_s = 0.2;
  EXPECT_THAT(
      [&] { (void)FireflyDevice::Open(config_); },
      ThrowsMessage<HardwareError>(
          AllOf(HasSubstr(fmt::format("speaks protocol version {}", int{fw::kProtocolVersion} + 1)),
                HasSubstr(fmt::format("this host version {}", int{fw::kProtocolVersion})))));
}

}  // namespace
}  // namespace beeloop::hardware
