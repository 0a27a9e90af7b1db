// Contract every algorithm shares: input checks, degenerate frames, finite output.
#include "beeloop/flow/flow_algorithm.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "beeloop/flow/make_flow_algorithm.hpp"
#include "test_utilities/flow_cases.hpp"

namespace beeloop::flow {
namespace {

using ::testing::AllOf;
using testing::ConstantImage;
using ::testing::HasSubstr;
using testing::ShiftedPair;
using ::testing::ThrowsMessage;

class FlowContractTest : public ::testing::TestWithParam<std::string> {
 protected:
  std::unique_ptr<FlowAlgorithm> algorithm_ = MakeFlowAlgorithm(GetParam());
};

void ExpectZeroResult(const FlowResult& result) {
  EXPECT_EQ(result.dx_px, 0.0);
  EXPECT_EQ(result.dy_px, 0.0);
  EXPECT_EQ(result.confidence, 0.0);
  EXPECT_EQ(result.valid_pixels, 0);
}

TEST_P(FlowContractTest, RejectsSizeMismatchWithBothSizes) {
  const Image a(32, 32, 1);
  const Image b(32, 31, 1);
  EXPECT_THAT(
      [&] { (void)algorithm_->Compute(a.view(), b.view()); },
      ThrowsMessage<std::invalid_argument>(AllOf(HasSubstr(GetParam()), HasSubstr("same size"),
                                                 HasSubstr("32x32"), HasSubstr("32x31"))));
}

TEST_P(FlowContractTest, RejectsEmptyImages) {
  const Image a(32, 32, 1);
  EXPECT_THAT(
      [&] { (void)algorithm_->Compute(ImageView{}, a.view()); },
      ThrowsMessage<std::invalid_argument>(AllOf(HasSubstr("non-empty"), HasSubstr("null data"))));
  const Image zero(0, 0, 1);
  EXPECT_THAT([&] { (void)algorithm_->Compute(zero.view(), zero.view()); },
              ThrowsMessage<std::invalid_argument>(HasSubstr("found previous 0x0")));
}

TEST_P(FlowContractTest, RejectsOnePixelAndTooSmallImages) {
  const Image one(1, 1, 1);
  const int minimum = algorithm_->MinimumSizePx();
  EXPECT_THAT([&] { (void)algorithm_->Compute(one.view(), one.view()); },
              ThrowsMessage<std::invalid_argument>(
                  AllOf(HasSubstr("at least " + std::to_string(minimum)), HasSubstr("found 1x1"))));
  const Image narrow(minimum - 1, 64, 1);
  EXPECT_THROW((void)algorithm_->Compute(narrow.view(), narrow.view()), std::invalid_argument);
  const Image smallest(minimum, minimum, 1);
  EXPECT_NO_THROW((void)algorithm_->Compute(smallest.view(), smallest.view()));
}

TEST_P(FlowContractTest, RejectsStrideBelowWidth) {
  const Image a(32, 32, 1);
  ImageView bad = a.view();
  bad.stride_bytes = 16;
  EXPECT_THAT([&] { (void)algorithm_->Compute(bad, bad); },
              ThrowsMessage<std::invalid_argument>(HasSubstr("stride_bytes >= width")));
}

TEST_P(FlowContractTest, ConstantAndSaturatedFramesGiveZeroConfidence) {
  for (const std::uint8_t level : {std::uint8_t{0}, std::uint8_t{97}, std::uint8_t{255}}) {
    const Image flat = ConstantImage(48, 48, level);
    ExpectZeroResult(algorithm_->Compute(flat.view(), flat.view()));
  }
  // Saturated current frame after a textured one: no crash, finite output.
  const auto pair = ShiftedPair(48, {0.5, 0.0}, 3);
  const Image white = ConstantImage(48, 48, 255);
  const FlowResult r = algorithm_->Compute(pair.previous.view(), white.view());
  EXPECT_TRUE(std::isfinite(r.dx_px) && std::isfinite(r.dy_px));
  EXPECT_GE(r.confidence, 0.0);
  EXPECT_LE(r.confidence, 1.0);
}

TEST_P(FlowContractTest, BinaryTextureAgainstItselfGivesZeroFlowAndWhiteGivesZeroConfidence) {
  // A hard-thresholded (0/255) texture is all saturated pixels and edges.
  const auto pair = ShiftedPair(64, {0.0, 0.0}, 4);
  Image clipped(64, 64, 1);
  for (int y = 0; y < 64; ++y) {
    for (int x = 0; x < 64; ++x) clipped.at(x, y) = pair.previous.at(x, y) > 30 ? 255 : 0;
  }
  const Image white = ConstantImage(64, 64, 255);
  ExpectZeroResult(algorithm_->Compute(white.view(), white.view()));
  const FlowResult r = algorithm_->Compute(clipped.view(), clipped.view());
  EXPECT_NEAR(r.dx_px, 0.0, 1e-6);
  EXPECT_NEAR(r.dy_px, 0.0, 1e-6);
}

TEST_P(FlowContractTest, TexturedImageAgainstItselfGivesZeroFlowWithConfidence) {
  for (const int size : {32, 64}) {
    const auto pair = ShiftedPair(size, {0.0, 0.0}, 21);
    const FlowResult r = algorithm_->Compute(pair.previous.view(), pair.previous.view());
    EXPECT_NEAR(r.dx_px, 0.0, 1e-6);
    EXPECT_NEAR(r.dy_px, 0.0, 1e-6);
    EXPECT_GT(r.confidence, 0.0);
    EXPECT_LE(r.confidence, 1.0);
    EXPECT_GT(r.valid_pixels, 0);
  }
}

TEST_P(FlowContractTest, StridedViewGivesTheSameResultAsContiguous) {
  const auto pair = ShiftedPair(40, {0.6, -0.3}, 8);
  const FlowResult contiguous = algorithm_->Compute(pair.previous.view(), pair.current.view());
  // Embed both frames in 57-byte rows with junk in the padding.
  std::vector<std::uint8_t> a(57 * 40, 200);
  std::vector<std::uint8_t> b(57 * 40, 13);
  for (int y = 0; y < 40; ++y) {
    for (int x = 0; x < 40; ++x) {
      a[static_cast<std::size_t>(y * 57 + x)] = pair.previous.at(x, y);
      b[static_cast<std::size_t>(y * 57 + x)] = pair.current.at(x, y);
    }
  }
  const FlowResult strided =
      algorithm_->Compute(ImageView{a.data(), 40, 40, 57}, ImageView{b.data(), 40, 40, 57});
  EXPECT_EQ(strided.dx_px, contiguous.dx_px);
  EXPECT_EQ(strided.dy_px, contiguous.dy_px);
  EXPECT_EQ(strided.valid_pixels, contiguous.valid_pixels);
}

TEST_P(FlowContractTest, ReuseAcrossSizesMatchesAFreshInstance) {
  const auto big = ShiftedPair(64, {0.4, 0.7}, 30);
  const auto small = ShiftedPair(32, {-0.5, 0.2}, 31);
  const FlowResult first = algorithm_->Compute(big.previous.view(), big.current.view());
  (void)algorithm_->Compute(small.previous.view(), small.current.view());
  const FlowResult again = algorithm_->Compute(big.previous.view(), big.current.view());
  EXPECT_EQ(first.dx_px, again.dx_px);
  EXPECT_EQ(first.dy_px, again.dy_px);
  const FlowResult fresh =
      MakeFlowAlgorithm(GetParam())->Compute(small.previous.view(), small.current.view());
  const FlowResult reused = algorithm_->Compute(small.previous.view(), small.current.view());
  EXPECT_EQ(fresh.dx_px, reused.dx_px);
  EXPECT_EQ(fresh.dy_px, reused.dy_px);
}

TEST_P(FlowContractTest, DenseFieldContract) {
  const auto pair = ShiftedPair(32, {0.5, 0.5}, 2);
  if (!algorithm_->SupportsDense()) {
    DenseField field;
    EXPECT_THROW((void)algorithm_->ComputeDense(pair.previous.view(), pair.current.view(), &field),
                 std::logic_error);
    return;
  }
  EXPECT_THAT(
      [&] { (void)algorithm_->ComputeDense(pair.previous.view(), pair.current.view(), nullptr); },
      ThrowsMessage<std::invalid_argument>(HasSubstr("nullptr")));
  DenseField field;
  const FlowResult mean =
      algorithm_->ComputeDense(pair.previous.view(), pair.current.view(), &field);
  ASSERT_EQ(field.width, 32);
  ASSERT_EQ(field.height, 32);
  double sum_u = 0.0;
  double sum_v = 0.0;
  int valid = 0;
  for (std::size_t i = 0; i < field.u_px.size(); ++i) {
    ASSERT_TRUE(std::isfinite(field.u_px[i]) && std::isfinite(field.v_px[i]));
    if (field.valid[i] != 0) {
      sum_u += field.u_px[i];
      sum_v += field.v_px[i];
      ++valid;
    } else {
      ASSERT_EQ(field.u_px[i], 0.0F);
      ASSERT_EQ(field.v_px[i], 0.0F);
    }
  }
  // The scalar result is the mean of the field's valid pixels.
  ASSERT_EQ(valid, mean.valid_pixels);
  EXPECT_NEAR(sum_u / valid, mean.dx_px, 1e-4);
  EXPECT_NEAR(sum_v / valid, mean.dy_px, 1e-4);
  // Same as Compute().
  const FlowResult plain = algorithm_->Compute(pair.previous.view(), pair.current.view());
  EXPECT_NEAR(plain.dx_px, mean.dx_px, 1e-9);
  EXPECT_NEAR(plain.dy_px, mean.dy_px, 1e-9);
  // Textureless: field all zero.
  const Image flat = ConstantImage(32, 32, 40);
  ExpectZeroResult(algorithm_->ComputeDense(flat.view(), flat.view(), &field));
  for (std::size_t i = 0; i < field.valid.size(); ++i) ASSERT_EQ(field.valid[i], 0);
}

INSTANTIATE_TEST_SUITE_P(AllAlgorithms, FlowContractTest,
                         ::testing::Values("lucas_kanade", "lucas_kanade_opencv",
                                           "image_interpolation"));

}  // namespace
}  // namespace beeloop::flow
