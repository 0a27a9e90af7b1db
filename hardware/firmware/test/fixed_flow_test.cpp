// The fixed-point flow's integer pieces against wide-integer and floating
// references, and its refusals. Its accuracy against the host's float flow
// is fixed_flow_accuracy_test.

#include "beeloop/firmware/fixed_flow.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

namespace beeloop::firmware {
namespace {

// GCC's 128-bit integers: the reference arithmetic (the board has none).
__extension__ typedef __int128 Int128;
__extension__ typedef unsigned __int128 Uint128;

// round(num * mult * 2^16 / den), saturated, in 128-bit arithmetic.
std::int64_t ReferenceDivQ16(std::int64_t num, std::uint32_t mult, std::int64_t den) {
  const Int128 scaled = static_cast<Int128>(num) * mult * 65536;
  const Int128 q = (scaled >= 0 ? scaled + den / 2 : scaled - den / 2) / den;
  if (q > INT32_MAX) return INT32_MAX;
  if (q < -INT32_MAX) return -INT32_MAX;
  return static_cast<std::int64_t>(q);
}

TEST(FixedFlowTest, DivQ16AgreesWith128BitArithmeticToOneUnit) {
  std::mt19937_64 rng(7);
  const std::uint32_t mults[] = {1, 2, 4, 6, 8, 1024};
  int exact = 0;
  int cases = 0;
  for (int i = 0; i < 200000; ++i) {
    // Denominators of every length up to 2^62; numerators up to 2^20 times them.
    const int den_bits = 1 + static_cast<int>(rng() % 62);
    const std::int64_t den = static_cast<std::int64_t>((rng() >> (64 - den_bits)) |
                                                       (std::uint64_t{1} << (den_bits - 1)));
    const int num_bits = std::min(62, den_bits + static_cast<int>(rng() % 21) - 10);
    std::int64_t num = num_bits <= 0 ? 0 : static_cast<std::int64_t>(rng() >> (64 - num_bits));
    if (rng() & 1) num = -num;
    const std::uint32_t mult = mults[rng() % 6];
    const std::int64_t want = ReferenceDivQ16(num, mult, den);
    const std::int64_t got = fixed::DivQ16(num, mult, den);
    ASSERT_LE(std::abs(got - want), 1) << num << " * " << mult << " / " << den;
    exact += got == want ? 1 : 0;
    ++cases;
  }
  // Shortening a long denominator moves the last place only rarely.
  EXPECT_GT(exact, cases * 99 / 100);
  EXPECT_EQ(fixed::DivQ16(1, 1, 2), 32768);
  EXPECT_EQ(fixed::DivQ16(-3, 2, 4), -98304);
  EXPECT_EQ(fixed::DivQ16(std::int64_t{1} << 40, 1, 1), INT32_MAX);
  EXPECT_EQ(fixed::DivQ16(-(std::int64_t{1} << 40), 1, 3), -INT32_MAX);
}

TEST(FixedFlowTest, IsqrtIsTheFloorOfTheSquareRoot) {
  const std::uint64_t cases[] = {0,
                                 1,
                                 2,
                                 3,
                                 4,
                                 15,
                                 16,
                                 17,
                                 1u << 31,
                                 0xFFFFFFFFu,
                                 0xFFFFFFFE00000001ull,
                                 0xFFFFFFFFFFFFFFFFull};
  auto check = [](std::uint64_t v) {
    const std::uint64_t r = fixed::Isqrt(v);
    ASSERT_LE(static_cast<Uint128>(r) * r, v) << v;
    ASSERT_GT(static_cast<Uint128>(r + 1) * (r + 1), v) << v;
  };
  for (const std::uint64_t v : cases) check(v);
  std::mt19937_64 rng(3);
  for (int i = 0; i < 100000; ++i) check(rng() >> (rng() % 64));
}

TEST(FixedFlowTest, ConfigurationsOutsideTheirRangesAreRefusedByName) {
  FlowConfig c;
  EXPECT_EQ(ValidateFlowConfig(c), FlowConfigStatus::kUnknownAlgorithm);
  c.algorithm = FlowAlgorithmId::kImageInterpolation;
  EXPECT_EQ(ValidateFlowConfig(c), FlowConfigStatus::kOk);
  c.shift_px = 5;
  EXPECT_EQ(ValidateFlowConfig(c), FlowConfigStatus::kShift);
  c.shift_px = 0;
  EXPECT_EQ(ValidateFlowConfig(c), FlowConfigStatus::kShift);
  c = {};
  c.algorithm = FlowAlgorithmId::kLucasKanade;
  EXPECT_EQ(ValidateFlowConfig(c), FlowConfigStatus::kOk);
  for (const int window : {1, 4, 17}) {
    c.window_px = static_cast<std::uint8_t>(window);
    EXPECT_EQ(ValidateFlowConfig(c), FlowConfigStatus::kWindow) << window;
  }
  c.window_px = 15;
  EXPECT_EQ(ValidateFlowConfig(c), FlowConfigStatus::kOk);
  c.min_eigenvalue_q16 = 0;
  EXPECT_EQ(ValidateFlowConfig(c), FlowConfigStatus::kEigenvalue);
  c.min_eigenvalue_q16 = 1;
  c.focal_ratio_q16 = kQ16One / 16 - 1;
  EXPECT_EQ(ValidateFlowConfig(c), FlowConfigStatus::kFocalRatio);
  c.focal_ratio_q16 = 16 * kQ16One + 1;
  EXPECT_EQ(ValidateFlowConfig(c), FlowConfigStatus::kFocalRatio);
  EXPECT_STREQ(ToString(FlowConfigStatus::kWindow), "window_px even or outside 3..15");
}

TEST(FixedFlowTest, FramesItCannotTakeAreRefusedAndAUniformPairGivesZero) {
  std::vector<std::uint8_t> a(64 * 64, 100), b(64 * 64, 100);
  std::vector<std::int32_t> scratch(FlowScratchWords(FlowAlgorithmId::kLucasKanade, 64));
  FlowConfig ii;
  ii.algorithm = FlowAlgorithmId::kImageInterpolation;
  FlowConfig lk;
  lk.algorithm = FlowAlgorithmId::kLucasKanade;
  FixedFlowResult r;
  const GrayView big{a.data(), 64, 64, 64};
  const GrayView other{b.data(), 64, 32, 64};
  EXPECT_EQ(ComputeFixedFlow(ii, big, other, nullptr, 0, &r), FlowConfigStatus::kFrameSize);
  const GrayView tiny{a.data(), 3, 3, 64};
  EXPECT_EQ(ComputeFixedFlow(ii, tiny, tiny, nullptr, 0, &r), FlowConfigStatus::kOk);
  ii.border_px = 1;
  EXPECT_EQ(ComputeFixedFlow(ii, tiny, tiny, nullptr, 0, &r), FlowConfigStatus::kFrameTooSmall);
  EXPECT_EQ(ComputeFixedFlow(lk, big, big, scratch.data(), scratch.size() - 1, &r),
            FlowConfigStatus::kScratch);
  const GrayView flat{b.data(), 64, 64, 64};
  for (const FlowConfig& c : {ii, lk}) {
    ASSERT_EQ(ComputeFixedFlow(c, big, flat, scratch.data(), scratch.size(), &r),
              FlowConfigStatus::kOk);
    EXPECT_EQ(r.dx_q16, 0);
    EXPECT_EQ(r.dy_q16, 0);
    EXPECT_EQ(r.confidence_q16, 0);
    EXPECT_EQ(r.valid_pixels, 0u);
    EXPECT_FALSE(r.rotation_known);
  }
}

}  // namespace
}  // namespace beeloop::firmware
