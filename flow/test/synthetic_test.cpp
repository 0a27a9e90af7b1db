#include "beeloop/flow/synthetic.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

namespace beeloop::flow {
namespace {

using ::testing::HasSubstr;
using ::testing::ThrowsMessage;

TEST(SyntheticTextureTest, SameSeedGivesSameBytesOtherSeedDiffers) {
  const Image a = SyntheticTexture(5).Render(32, 32, 0.3, -0.2);
  const Image b = SyntheticTexture(5).Render(32, 32, 0.3, -0.2);
  const Image c = SyntheticTexture(6).Render(32, 32, 0.3, -0.2);
  ASSERT_EQ(a.size_bytes(), b.size_bytes());
  EXPECT_TRUE(std::equal(a.data(), a.data() + a.size_bytes(), b.data()));
  EXPECT_FALSE(std::equal(a.data(), a.data() + a.size_bytes(), c.data()));
}

TEST(SyntheticTextureTest, IntegerShiftMovesContentRightAndDown) {
  // Content at u in the unmoved frame appears at u + 3 (and v + 2) when moved.
  const SyntheticTexture texture(11);
  const Image still = texture.Render(40, 40);
  const Image moved = texture.Render(40, 40, 3.0, 2.0);
  for (int y = 0; y + 2 < 40; ++y) {
    for (int x = 0; x + 3 < 40; ++x) {
      ASSERT_EQ(moved.at(x + 3, y + 2), still.at(x, y)) << x << "," << y;
    }
  }
}

TEST(SyntheticTextureTest, RotationByHalfTurnMirrorsAboutCentre) {
  const SyntheticTexture texture(12);
  const Image still = texture.Render(17, 17);
  const Image turned = texture.Render(17, 17, 0.0, 0.0, std::numbers::pi);
  for (int y = 0; y < 17; ++y) {
    for (int x = 0; x < 17; ++x) ASSERT_EQ(turned.at(16 - x, 16 - y), still.at(x, y));
  }
}

TEST(SyntheticTextureTest, StaysInsideMeanPlusMinusPeakAndIsBandLimited) {
  SyntheticTextureOptions options;
  options.min_period_px = 8.0;
  const SyntheticTexture texture(3, options);
  double max_step = 0.0;
  for (int i = 0; i < 2000; ++i) {
    const double x = 0.37 * i;
    const double v = texture.Evaluate(x, 1.3 * x);
    EXPECT_GE(v, options.mean_level - options.peak_amplitude_level);
    EXPECT_LE(v, options.mean_level + options.peak_amplitude_level);
    max_step = std::max(max_step, std::abs(texture.Evaluate(x + 0.01, 1.3 * x) - v) / 0.01);
  }
  // |dT/dx| <= sum a_i k_i <= peak * 2 pi / min_period.
  EXPECT_LE(max_step, options.peak_amplitude_level * 2.0 * std::numbers::pi / 8.0);
}

TEST(SyntheticTextureTest, RejectsBadOptions) {
  SyntheticTextureOptions options;
  options.component_count = 0;
  EXPECT_THAT([&] { SyntheticTexture(1, options); },
              ThrowsMessage<std::invalid_argument>(HasSubstr("component_count >= 1, found 0")));
  options = {};
  options.max_period_px = 3.0;
  EXPECT_THAT([&] { SyntheticTexture(1, options); },
              ThrowsMessage<std::invalid_argument>(HasSubstr("min_period_px <= max_period_px")));
  EXPECT_THAT([] { (void)SyntheticTexture(1).Render(-1, 4); },
              ThrowsMessage<std::invalid_argument>(HasSubstr("found -1x4")));
}

}  // namespace
}  // namespace beeloop::flow
