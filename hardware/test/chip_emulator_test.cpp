// The chip layer (firmware/firefly_chip) against the register-level chip
// emulator, and the emulator against the virtual sensor model it must agree with.

#include "beeloop/hardware/chip_emulator.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <random>

#include "beeloop/firmware/firefly_chip.hpp"
#include "beeloop/sensors/default_lut.hpp"

namespace beeloop::hardware {
namespace {

namespace fw = beeloop::firmware;

Image RandomRgb(int width, int height, std::uint64_t seed) {
  Image img(width, height, 3);
  std::mt19937_64 random(seed);
  for (std::size_t i = 0; i < img.size_bytes(); ++i)
    img.data()[i] = static_cast<std::uint8_t>(random());
  return img;
}

ChipEmulatorConfig Config(int side_px = 128) {
  ChipEmulatorConfig c;
  c.lut = sensors::SharedDefaultLut();
  const fw::ChipMode region = fw::CentredSquareMode(side_px, 1, 1);
  c.optics = {region.first_row, region.first_col, region.rows, region.cols};
  return c;
}

TEST(ChipEmulatorTest, CenteyesBringUpLeavesNoFaultAndTheProbeSeesAChip) {
  OffscreenDisplay display;
  display.Show(RandomRgb(128, 128, 1));
  ChipEmulator chip(Config(), &display);
  fw::FireflyChip driver(chip);
  fw::ProbeResult probe;
  EXPECT_EQ(driver.Probe(&probe), fw::ChipStatus::kNotInitialised);
  driver.Init();
  EXPECT_TRUE(chip.bias_generators_on());
  EXPECT_FALSE(chip.vault_open());
  EXPECT_EQ(chip.Register(fw::reg::kVref), 48);
  EXPECT_EQ(driver.Probe(&probe), fw::ChipStatus::kOk);
  EXPECT_TRUE(probe.chip_answered());
  EXPECT_GE(probe.sum_abs_change_codes, 8 * fw::ProbeResult::kProbePixels);
  EXPECT_EQ(chip.Register(fw::reg::kResB), 63);  // the probe restores the ADC range
  EXPECT_EQ(chip.faults().total(), 0u);
}

TEST(ChipEmulatorTest, TheProbeFailsWhenNoChipIsOnTheBus) {
  ChipEmulatorConfig c = Config();
  c.present = false;
  ChipEmulator bus(c, nullptr);
  fw::FireflyChip driver(bus);
  driver.Init();
  fw::ProbeResult probe;
  EXPECT_EQ(driver.Probe(&probe), fw::ChipStatus::kNoChip);
  EXPECT_TRUE(probe.all_reads_equal);
  EXPECT_EQ(probe.sum_abs_change_codes, 0);
  EXPECT_EQ(probe.before[0], 0xFF);  // pulled-up data lines
}

/// A bus nobody drives and nothing pulls: every read is a fresh random byte.
class FloatingBus final : public fw::ChipBus {
 public:
  void WriteByte(std::uint8_t) override {}
  std::uint8_t ReadPixel() override { return static_cast<std::uint8_t>(noise_() & 0xFF); }
  void DelayUs(std::uint32_t) override {}

 private:
  std::mt19937 noise_{7};
};

// Noise changes with the reference step as much as a chip's codes do (a mean
// of about 85 codes against the 8 required): only the repeated read, which a
// chip answers with the same codes, tells a floating bus from a chip.
TEST(ChipEmulatorTest, TheProbeFailsOnAFloatingBus) {
  FloatingBus bus;
  fw::FireflyChip driver(bus);
  driver.Init();
  fw::ProbeResult probe;
  EXPECT_EQ(driver.Probe(&probe), fw::ChipStatus::kFloatingBus);
  EXPECT_FALSE(probe.repeats());
  EXPECT_GE(probe.sum_abs_change_codes, 8 * fw::ProbeResult::kProbePixels)
      << "without the repeat the step alone would have passed it";
  EXPECT_GT(probe.sum_abs_repeat_codes, 40 * fw::ProbeResult::kProbePixels);
}

// A chip with read noise repeats within the bound: 4 codes of temporal noise
// give a mean repeat difference of about 4.5 codes, under the 8 allowed.
TEST(ChipEmulatorTest, TheProbeAcceptsAChipWithReadNoise) {
  OffscreenDisplay display;
  display.Show(RandomRgb(128, 128, 1));
  ChipEmulatorConfig c = Config();
  c.temporal_noise_sigma_codes = 4;
  ChipEmulator chip(c, &display);
  fw::FireflyChip driver(chip);
  driver.Init();
  fw::ProbeResult probe;
  EXPECT_EQ(driver.Probe(&probe), fw::ChipStatus::kOk);
  EXPECT_TRUE(probe.repeats());
  EXPECT_GT(probe.sum_abs_repeat_codes, 0) << "the noise is there";
}

TEST(ChipEmulatorTest, MisdrivingTheChipIsDetectable) {
  ChipEmulator chip(Config(), nullptr);
  fw::FireflyChip driver(chip);
  auto select_and_amplify = [&] {
    (void)driver.WriteRegister(fw::reg::kRowSel, 64);
    (void)driver.WriteRegister(fw::reg::kAmpOp, fw::kAmpOpResetCaps);
    (void)driver.WriteRegister(fw::reg::kAmpOp, fw::kAmpOpRelease);
    (void)driver.WriteRegister(fw::reg::kAmpOp, fw::kAmpOpAmplify);
    (void)driver.WriteRegister(fw::reg::kColSel, 128);
  };
  // Before bring-up.
  select_and_amplify();
  EXPECT_EQ(chip.ReadPixel(), 0);
  EXPECT_EQ(chip.faults().read_before_bring_up, 1u);
  // A vaulted bias written with the vault closed is ignored.
  EXPECT_EQ(chip.faults().vaulted_write_while_closed, 0u);
  (void)driver.WriteRegister(fw::reg::kNbias, 10);
  EXPECT_EQ(chip.faults().vaulted_write_while_closed, 1u);
  EXPECT_EQ(chip.Register(fw::reg::kNbias), 0);
  driver.Init();
  // Vault left open.
  (void)driver.WriteRegister(fw::reg::kBiasSwitch1, fw::kVaultKeys[0]);
  (void)driver.WriteRegister(fw::reg::kBiasSwitch2, fw::kVaultKeys[1]);
  (void)driver.WriteRegister(fw::reg::kBiasSwitch3, fw::kVaultKeys[2]);
  select_and_amplify();
  EXPECT_EQ(chip.ReadPixel(), 0);
  EXPECT_EQ(chip.faults().read_with_vault_open, 1u);
  (void)driver.WriteRegister(fw::reg::kBiasSwitch1, 0);
  // A read without the amplifier sequence after ROWSEL.
  (void)driver.WriteRegister(fw::reg::kRowSel, 10);
  (void)driver.WriteRegister(fw::reg::kColSel, 10);
  EXPECT_EQ(chip.ReadPixel(), 0);
  EXPECT_EQ(chip.faults().read_without_amplify, 1u);
  // A switch pattern that is not one of the four binning modes.
  (void)driver.WriteRegister(fw::reg::kVsw, 0x01);
  EXPECT_EQ(chip.faults().unsupported_binning, 1u);
  // A data byte with no address byte before it.
  chip.WriteByte(0x11);
  EXPECT_EQ(chip.faults().unpaired_data_bytes, 1u);
}

/// All 16 M x N modes, through bring-up, mode set and read-out by the chip
/// layer, the emulator's register decoding and its lens: bit-identical to the
/// virtual sensor model binning the displayed image itself.
TEST(ChipEmulatorTest, EveryBinningModeMatchesTheVirtualSensorModel) {
  OffscreenDisplay display;
  const Image shown = RandomRgb(128, 128, 7);
  display.Show(shown);
  ChipEmulator chip(Config(128), &display);
  fw::FireflyChip driver(chip);
  driver.Init();
  std::vector<std::uint8_t> frame(128 * 128);
  for (int m : {1, 2, 4, 8}) {
    for (int n : {1, 2, 4, 8}) {
      ASSERT_EQ(driver.SetMode(fw::CentredSquareMode(128, m, n)), fw::ChipStatus::kOk);
      EXPECT_EQ(chip.bin_rows(), m);
      EXPECT_EQ(chip.bin_cols(), n);
      ASSERT_EQ(driver.ReadFrame(frame.data(), frame.size()), fw::ChipStatus::kOk);
      sensors::FireflyConfig vc;
      vc.array_mode = sensors::PixelArrayMode::kSquare;
      vc.square_resolution_px = 128;
      vc.bin_rows = m;
      vc.bin_cols = n;
      sensors::FireflyModel model(sensors::SharedDefaultLut(), vc);
      Image expected;
      model.Process(shown, &expected);
      ASSERT_EQ(expected.width(), 128 / n);
      ASSERT_EQ(expected.height(), 128 / m);
      const std::size_t count = expected.size_bytes();
      EXPECT_EQ(driver.mode().output_pixels(), count);
      EXPECT_TRUE(std::equal(expected.data(), expected.data() + count, frame.begin()))
          << m << " x " << n;
    }
  }
  EXPECT_EQ(chip.faults().total(), 0u);
}

TEST(ChipEmulatorTest, ASmallerDisplayedImageLandsOnItsRegionOnly) {
  OffscreenDisplay display;
  Image white(32, 32, 3);
  std::fill(white.data(), white.data() + white.size_bytes(), 255);
  display.Show(white);
  ChipEmulator chip(Config(32), &display);
  fw::FireflyChip driver(chip);
  driver.Init();
  std::vector<std::uint8_t> frame(64 * 128);
  ASSERT_EQ(driver.SetMode(fw::ChipMode{2, 2, 0, 0, 128, 256}), fw::ChipStatus::kOk);
  ASSERT_EQ(driver.ReadFrame(frame.data(), frame.size()), fw::ChipStatus::kOk);
  const int white_code =
      static_cast<int>(std::lround(sensors::SharedDefaultLut()->ResponseAt(255, 255, 255)));
  const int black_code =
      static_cast<int>(std::lround(sensors::SharedDefaultLut()->ResponseAt(0, 0, 0)));
  ASSERT_GT(white_code, black_code + 20);
  // The centred 32 x 32 region is 16 x 16 superpixels at rows 24..39, cols 56..71.
  for (int y = 0; y < 64; ++y) {
    for (int x = 0; x < 128; ++x) {
      const bool inside = y >= 24 && y < 40 && x >= 56 && x < 72;
      EXPECT_NEAR(frame[y * 128 + x], inside ? white_code : black_code, 1) << x << "," << y;
    }
  }
}

TEST(ChipEmulatorTest, TheFixedPatternBelongsToTheChipAndIsTheSameInEveryFrame) {
  OffscreenDisplay display;
  display.Show(RandomRgb(64, 64, 3));
  auto read = [&](std::uint64_t chip_seed) {
    ChipEmulatorConfig c = Config(64);
    c.fpn_offset_sigma_codes = 4;
    c.chip_seed = chip_seed;
    ChipEmulator chip(c, &display);
    fw::FireflyChip driver(chip);
    driver.Init();
    (void)driver.SetMode(fw::CentredSquareMode(64, 1, 1));
    std::vector<std::uint8_t> a(64 * 64), b(64 * 64);
    (void)driver.ReadFrame(a.data(), a.size());
    (void)driver.ReadFrame(b.data(), b.size());
    EXPECT_EQ(a, b);  // no temporal noise: the pattern is fixed
    return a;
  };
  EXPECT_EQ(read(11), read(11));
  EXPECT_NE(read(11), read(12));
}

}  // namespace
}  // namespace beeloop::hardware
