// Fixed-pattern masks captured through the whole emulated link, checked
// against the pattern the emulated chip was given (its sensor model's offsets).

#include "beeloop/hardware/fpn_mask.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "beeloop/hardware/hardware_error.hpp"
#include "beeloop/sensors/default_lut.hpp"
#include "beeloop/testing/temp_dir.hpp"

namespace beeloop::hardware {
namespace {

namespace fw = beeloop::firmware;
using ::testing::AllOf;
using ::testing::HasSubstr;
using ::testing::ThrowsMessage;

TEST(FpnMaskTest, TheMaskCapturedOverTheLinkIsTheChipsPatternAndRemovesIt) {
  OffscreenDisplay display;
  Image grey(64, 64, 3);
  std::fill(grey.data(), grey.data() + grey.size_bytes(), 128);
  display.Show(grey);
  DeviceConfig config;
  config.transport = Transport::kEmulated;
  config.mode = fw::CentredSquareMode(64, 1, 1);
  config.display = &display;
  config.emulated_chip.lut = sensors::SharedDefaultLut();
  config.emulated_chip.fpn_offset_sigma_codes = 4;
  config.emulated_chip.temporal_noise_sigma_codes = 1;
  config.emulated_chip.chip_seed = 9;
  config.emulated_chip.optics = {config.mode.first_row, config.mode.first_col, 64, 64};
  const auto device = FireflyDevice::Open(config);
  const FpnMask mask = CaptureFpnMask(*device, 64, 1.0);
  ASSERT_EQ(mask.offsets.size(), 64u * 64u);
  EXPECT_EQ(*std::min_element(mask.offsets.begin(), mask.offsets.end()), 0);

  // The oracle: the chip's own offsets from its sensor model, minus their least
  // (the whole 128 x 256 pattern, cut to the region, turned by the lens).
  sensors::FireflyConfig chip;
  chip.array_mode = sensors::PixelArrayMode::kChip;
  chip.fpn_offset_sigma_codes = 4;
  chip.temporal_noise_sigma_codes = 1;
  chip.noise_seed = 9;
  const sensors::FireflyModel model(config.emulated_chip.lut, chip);
  std::vector<double> truth(64 * 64);
  for (int y = 0; y < 64; ++y) {
    for (int x = 0; x < 64; ++x) {
      const int row = config.mode.first_row + 63 - y, col = config.mode.first_col + 63 - x;
      truth[y * 64 + x] = model.fpn_offset_codes()[row * fw::kColumns + col];
    }
  }
  const double least = *std::min_element(truth.begin(), truth.end());
  int within_one_code = 0;
  for (std::size_t i = 0; i < truth.size(); ++i) {
    within_one_code += std::abs(mask.offsets[i] - (truth[i] - least)) <= 1.0;
  }
  EXPECT_GE(within_one_code, 0.95 * truth.size());

  // A uniform field, corrected, is flat to the temporal noise.
  CapturedFrame frame;
  ASSERT_TRUE(device->Capture(&frame, 1.0));
  auto spread = [](const std::vector<std::uint8_t>& v) {
    const auto [lo, hi] = std::minmax_element(v.begin(), v.end());
    return *hi - *lo;
  };
  const int before = spread(frame.pixels);
  ApplyFpnMask(mask, frame.pixels.data());
  const int after = spread(frame.pixels);
  EXPECT_GT(before, 20);
  EXPECT_LE(after, 10);
}

TEST(FpnMaskTest, FilesRoundTripAndNameTheirMode) {
  testing::TempDir dir("fpn");
  FpnMask mask;
  mask.mode = fw::CentredSquareMode(32, 2, 4);
  mask.frames = 128;
  mask.offsets.resize(mask.mode.output_pixels());
  for (std::size_t i = 0; i < mask.offsets.size(); ++i)
    mask.offsets[i] = static_cast<std::uint8_t>(i * 7);
  const auto path = SaveFpnMask(mask, dir.path());
  EXPECT_EQ(path.filename(), "fpn_b2x4_r48+32_c112+32_g1.pgm");
  const FpnMask back = LoadFpnMask(dir.path(), mask.mode);
  EXPECT_EQ(back.offsets, mask.offsets);
  EXPECT_EQ(back.frames, 128);
  EXPECT_THAT(
      [&] { (void)LoadFpnMask(dir.path(), fw::CentredSquareMode(32, 4, 4)); },
      ThrowsMessage<std::runtime_error>(AllOf(HasSubstr("no fixed-pattern mask for mode b4x4"),
                                              HasSubstr("beeloop hardware fpn"))));
  // A file renamed to another mode's name is caught by its header.
  std::filesystem::copy_file(path, dir.path() / FpnMaskFileName(fw::CentredSquareMode(32, 4, 4)));
  EXPECT_THAT([&] { (void)LoadFpnMask(dir.path(), fw::CentredSquareMode(32, 4, 4)); },
              ThrowsMessage<std::runtime_error>(HasSubstr("expected a mask for mode b4x4")));
}

}  // namespace
}  // namespace beeloop::hardware
