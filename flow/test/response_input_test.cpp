// Flow from float responses (FlowAlgorithm::ComputeResponse): the sensor's
// values before its 8-bit ADC. Checked against the 8-bit path itself (whole
// codes must give the same result, bit for bit) and against the analytic
// shift of an exactly moved texture (sub-code shifts, where the ADC's
// rounding hides the motion).

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <vector>

#include "beeloop/flow/image_interpolation.hpp"
#include "beeloop/flow/lucas_kanade.hpp"
#include "beeloop/flow/lucas_kanade_opencv.hpp"
#include "beeloop/flow/synthetic.hpp"
#include "test_utilities/flow_cases.hpp"

namespace beeloop::flow {
namespace {

using ::testing::HasSubstr;
using testing::ShiftedPair;

// An 8-bit image's values as floats: whole codes.
std::vector<float> AsFloats(const Image& image) {
  return {image.data(), image.data() + image.size_bytes()};
}

ResponseView ViewOf(const std::vector<float>& values, int width, int height) {
  return {values.data(), width, height, width};
}

// The texture moved by (dx, dy), unquantised: pixel (x, y) = T(x - dx, y - dy),
// what SyntheticTexture::Render gives before its rounding.
std::vector<float> Unquantised(const SyntheticTexture& texture, int size, double dx, double dy) {
  std::vector<float> out(static_cast<std::size_t>(size) * size);
  for (int y = 0; y < size; ++y) {
    for (int x = 0; x < size; ++x) {
      out[static_cast<std::size_t>(y) * size + x] =
          static_cast<float>(texture.Evaluate(x - dx, y - dy));
    }
  }
  return out;
}

void ExpectSameResult(const FlowResult& a, const FlowResult& b) {
  EXPECT_EQ(a.dx_px, b.dx_px);
  EXPECT_EQ(a.dy_px, b.dy_px);
  EXPECT_EQ(a.confidence, b.confidence);
  EXPECT_EQ(a.valid_pixels, b.valid_pixels);
  EXPECT_EQ(a.rotation_dx_px_per_rad, b.rotation_dx_px_per_rad);
  EXPECT_EQ(a.rotation_dy_px_per_rad, b.rotation_dy_px_per_rad);
}

// Whole codes as floats are the 8-bit frame: the same sums (exact in both:
// integers in doubles), the same solve. One-shot and iterated II, with and
// without a turn prior, and LK.
TEST(ResponseInputTest, WholeCodesGiveThe8BitResultBitForBit) {
  for (const int size : {32, 64}) {
    const auto pair = ShiftedPair(size, {0.4, -0.3}, 71);
    const std::vector<float> previous = AsFloats(pair.previous);
    const std::vector<float> current = AsFloats(pair.current);
    std::vector<std::unique_ptr<FlowAlgorithm>> algorithms;
    algorithms.push_back(std::make_unique<ImageInterpolation>());
    ImageInterpolationOptions iterated;
    iterated.iterations = 3;
    algorithms.push_back(std::make_unique<ImageInterpolation>(iterated));
    algorithms.push_back(std::make_unique<LucasKanade>());
    for (const double turn : {0.0, 0.01}) {
      for (auto& algorithm : algorithms) {
        SCOPED_TRACE(::testing::Message()
                     << algorithm->Name() << " at " << size << " px, turn " << turn);
        ASSERT_TRUE(algorithm->SupportsResponse());
        algorithm->SetTurnPrior(turn);
        const FlowResult bytes = algorithm->Compute(pair.previous.view(), pair.current.view());
        const FlowResult floats =
            algorithm->ComputeResponse(ViewOf(previous, size, size), ViewOf(current, size, size));
        ASSERT_GT(bytes.valid_pixels, 0);
        ExpectSameResult(bytes, floats);
      }
    }
  }
}

// A shift of a few hundredths of a pixel moves most pixels by less than half
// a code: rounded to 8 bits, the frames' difference is mostly zero and the
// rest whole codes. Read from the unrounded values, both algorithms are
// linear in the shift: one gain at 0.01, 0.02 and 0.04 px (II's is above 1
// on this fine texture, its linearisation's: docs/flow-algorithms.md), in the
// shift's direction. From the rounded values the reading is not.
TEST(ResponseInputTest, SubCodeShiftsAreReadLinearlyFromTheResponseNotFromTheRounding) {
  const int size = 32;
  const SyntheticTexture texture(5);
  ImageInterpolation ii;
  LucasKanade lk;
  for (FlowAlgorithm* algorithm :
       {static_cast<FlowAlgorithm*>(&ii), static_cast<FlowAlgorithm*>(&lk)}) {
    SCOPED_TRACE(algorithm->Name());
    // Per shift: the reading along the shift over its length (the gain), and across it.
    std::vector<double> gain_response, gain_rounded;
    double across_response = 0.0;
    for (const double shift : {0.01, 0.02, 0.04}) {
      const double dx = shift, dy = -0.5 * shift, squared = dx * dx + dy * dy;
      const std::vector<float> previous = Unquantised(texture, size, 0.0, 0.0);
      const std::vector<float> current = Unquantised(texture, size, dx, dy);
      const FlowResult a =
          algorithm->ComputeResponse(ViewOf(previous, size, size), ViewOf(current, size, size));
      const Image previous_8bit = texture.Render(size, size);
      const Image current_8bit = texture.Render(size, size, dx, dy);
      const FlowResult b = algorithm->Compute(previous_8bit.view(), current_8bit.view());
      gain_response.push_back((a.dx_px * dx + a.dy_px * dy) / squared);
      gain_rounded.push_back((b.dx_px * dx + b.dy_px * dy) / squared);
      across_response = std::max(across_response, std::abs(a.dx_px * dy - a.dy_px * dx) / squared);
    }
    auto spread = [](const std::vector<double>& g) {
      const auto [lo, hi] = std::minmax_element(g.begin(), g.end());
      return *hi - *lo;
    };
    EXPECT_GT(gain_response[0], 0.95);
    EXPECT_LT(gain_response[0], 1.25);
    EXPECT_LT(spread(gain_response), 0.01);
    EXPECT_LT(across_response, 0.03);
    EXPECT_GT(spread(gain_rounded), 10 * spread(gain_response));
  }
}

TEST(ResponseInputTest, AnAlgorithmThatReads8BitFramesOnlySaysSo) {
  LucasKanadeOpenCv opencv;
  EXPECT_FALSE(opencv.SupportsResponse());
  const std::vector<float> frame(32 * 32, 100.0F);
  EXPECT_THAT([&] { (void)opencv.ComputeResponse(ViewOf(frame, 32, 32), ViewOf(frame, 32, 32)); },
              ::testing::ThrowsMessage<std::logic_error>(HasSubstr("8-bit frames only")));
}

TEST(ResponseInputTest, MismatchedOrShortResponsesAreRefusedLikeImages) {
  ImageInterpolation ii;
  const std::vector<float> a(32 * 32, 100.0F);
  const std::vector<float> b(16 * 16, 100.0F);
  EXPECT_THAT([&] { (void)ii.ComputeResponse(ViewOf(a, 32, 32), ViewOf(b, 16, 16)); },
              ::testing::ThrowsMessage<std::invalid_argument>(HasSubstr("of the same size")));
  const ResponseView narrow{a.data(), 32, 32, 16};
  EXPECT_THAT([&] { (void)ii.ComputeResponse(narrow, narrow); },
              ::testing::ThrowsMessage<std::invalid_argument>(HasSubstr("stride >= width 32")));
  EXPECT_THAT([&] { (void)ii.ComputeResponse({}, ViewOf(a, 32, 32)); },
              ::testing::ThrowsMessage<std::invalid_argument>(HasSubstr("non-empty")));
}

}  // namespace
}  // namespace beeloop::flow
