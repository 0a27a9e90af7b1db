// The rotational response of every flow algorithm (FlowResult::rotation_*):
// the flow a turn about the optical axis puts into the frame's mean. Checked
// against frames of an exactly rotated analytic scene, so subtracting
// turn x response must leave the translation the algorithm reads without the
// turn; and, for the dense algorithm, against the mean of the analytic field
// over the pixels it kept.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <memory>
#include <string>

#include "beeloop/flow/flow_algorithm.hpp"
#include "beeloop/flow/image_interpolation.hpp"
#include "beeloop/flow/make_flow_algorithm.hpp"
#include "beeloop/flow/synthetic.hpp"

namespace beeloop::flow {
namespace {

/// A scene whose texture sits in the lower part of the image (a ground below
/// a flat sky), so that the rotational field does not average out: the case
/// where one calibrated gain goes wrong.
class GroundScene {
 public:
  GroundScene(int width, int height) : width_(width), height_(height), texture_(11) {}

  /// The frame after the camera turned by `turn_rad` about its optical axis
  /// (docs/frames.md sense) and the image content moved by (tx, ty) px, with
  /// pixels of shape focal_x / focal_y = `focal_ratio`.
  [[nodiscard]] Image Render(double turn_rad, double tx_px, double ty_px,
                             double focal_ratio) const {
    Image image(width_, height_, 1);
    const double cx = 0.5 * (width_ - 1);
    const double cy = 0.5 * (height_ - 1);
    const double c = std::cos(turn_rad);
    const double s = std::sin(turn_rad);
    for (int y = 0; y < height_; ++y) {
      for (int x = 0; x < width_; ++x) {
        // Back to the unturned scene: pixels -> angle units (divide by the
        // focal lengths, fy = 1, fx = ratio), inverse turn, back to pixels.
        const double wx = (x - cx - tx_px) / focal_ratio;
        const double wy = y - cy - ty_px;
        const double qx = cx + focal_ratio * (c * wx - s * wy);
        const double qy = cy + (s * wx + c * wy);
        image.at(x, y) = static_cast<std::uint8_t>(std::lround(Level(qx, qy)));
      }
    }
    return image;
  }

 private:
  // Texture below 55 % of the height, blended into a flat grey above.
  [[nodiscard]] double Level(double x, double y) const {
    const double ground = 1.0 / (1.0 + std::exp(-(y - 0.55 * height_) / 2.0));
    return std::clamp(128.0 + ground * (texture_.Evaluate(x, y) - 128.0), 0.0, 255.0);
  }

  int width_;
  int height_;
  SyntheticTexture texture_;
};

struct Case {
  std::string algorithm;
  int size_px;
  double focal_ratio;
};

class RotationalResponseTest : public ::testing::TestWithParam<Case> {};

/// The factory's algorithm, or Image Interpolation with three solves.
std::unique_ptr<FlowAlgorithm> Make(const std::string& name) {
  if (name == "image_interpolation_iterated") {
    ImageInterpolationOptions options;
    options.iterations = 3;
    return std::make_unique<ImageInterpolation>(options);
  }
  return MakeFlowAlgorithm(name);
}

/// A turn that moves the content at the image's edge by about a third of a
/// pixel along u (the component the ground's centroid makes), rad.
double Turn(const Case& p) { return 0.33 / (0.5 * p.size_px) / std::min(p.focal_ratio, 1.0); }

TEST_P(RotationalResponseTest, SubtractingTurnTimesResponseLeavesTheTranslation) {
  const Case& p = GetParam();
  auto algorithm = Make(p.algorithm);
  algorithm->SetFocalRatio(p.focal_ratio);
  const GroundScene scene(p.size_px, p.size_px);
  const Image first = scene.Render(0, 0, 0, p.focal_ratio);
  const double turn = Turn(p);
  const double tx = 0.3;
  const double ty = -0.2;

  const FlowResult translated =
      algorithm->Compute(first.view(), scene.Render(0, tx, ty, p.focal_ratio).view());
  const FlowResult turned =
      algorithm->Compute(first.view(), scene.Render(turn, tx, ty, p.focal_ratio).view());
  ASSERT_GT(turned.confidence, 0);
  ASSERT_TRUE(std::isfinite(turned.rotation_dx_px_per_rad));
  ASSERT_TRUE(std::isfinite(turned.rotation_dy_px_per_rad));

  // The ground's centroid is below the centre: a turn reads as flow along u.
  const double rotation_dx = turn * turned.rotation_dx_px_per_rad;
  const double rotation_dy = turn * turned.rotation_dy_px_per_rad;
  EXPECT_GT(rotation_dx, 0.08) << "the scene must make the turn visible in the mean";

  const double tolerance = 0.02 + 0.1 * std::hypot(rotation_dx, rotation_dy);
  EXPECT_NEAR(turned.dx_px - rotation_dx, translated.dx_px, tolerance);
  EXPECT_NEAR(turned.dy_px - rotation_dy, translated.dy_px, tolerance);
  // Without the correction the turn is an error several times the tolerance.
  EXPECT_GT(std::abs(turned.dx_px - translated.dx_px), 3 * tolerance);
}

TEST_P(RotationalResponseTest, APureTurnReadsAsTurnTimesResponse) {
  const Case& p = GetParam();
  auto algorithm = Make(p.algorithm);
  algorithm->SetFocalRatio(p.focal_ratio);
  const GroundScene scene(p.size_px, p.size_px);
  const double turn = Turn(p);
  const FlowResult r = algorithm->Compute(scene.Render(0, 0, 0, p.focal_ratio).view(),
                                          scene.Render(turn, 0, 0, p.focal_ratio).view());
  ASSERT_GT(r.confidence, 0);
  // OpenCV keeps points at the ground's soft edge, whose windows read the turn
  // short; the tolerance of the pure turn allows for it.
  const double relative = p.algorithm == "lucas_kanade_opencv" ? 0.25 : 0.15;
  const double tolerance = 0.02 + relative * std::abs(turn * r.rotation_dx_px_per_rad);
  EXPECT_NEAR(r.dx_px, turn * r.rotation_dx_px_per_rad, tolerance);
  EXPECT_NEAR(r.dy_px, turn * r.rotation_dy_px_per_rad, tolerance);
}

INSTANTIATE_TEST_SUITE_P(
    Algorithms, RotationalResponseTest,
    ::testing::Values(Case{"lucas_kanade", 64, 1.0}, Case{"lucas_kanade", 128, 1.0},
                      Case{"lucas_kanade", 256, 1.0}, Case{"lucas_kanade", 64, 2.0},
                      Case{"lucas_kanade", 64, 0.5}, Case{"image_interpolation", 64, 1.0},
                      Case{"image_interpolation", 128, 1.0}, Case{"image_interpolation", 64, 2.0},
                      Case{"image_interpolation_iterated", 64, 1.0},
                      Case{"image_interpolation_iterated", 128, 2.0},
                      Case{"lucas_kanade_opencv", 64, 1.0}, Case{"lucas_kanade_opencv", 64, 2.0}),
    [](const ::testing::TestParamInfo<Case>& param) {
      return param.param.algorithm + "_" + std::to_string(param.param.size_px) + "px_ratio" +
             std::to_string(static_cast<int>(param.param.focal_ratio * 10));
    });

// A turn that moves the image's edge by 2 px (one frame at 1 rad/s and 60 Hz
// is 0.017 rad: 2 px at 256 px) leaves each pixel of a per-pixel solve around
// a uniform shift with up to 2 px of residual; with the turn as the prior the
// warp takes it out. On this smooth texture our LK's error without the prior
// is a few hundredths of a pixel; on the rendered meadow at 256 px it read the
// calibration turn 41 % high (docs/control.md).
struct TurnCase {
  std::string algorithm;
  int size_px;
};

class TurnPriorTest : public ::testing::TestWithParam<TurnCase> {};

TEST_P(TurnPriorTest, WithTheTurnAsPriorALargeTurnReadsAsTurnTimesResponse) {
  const TurnCase& p = GetParam();
  const GroundScene scene(p.size_px, p.size_px);
  const double turn = 2.0 / (0.5 * p.size_px);
  const Image first = scene.Render(0, 0, 0, 1.0);
  const Image second = scene.Render(turn, 0.4, -0.3, 1.0);
  auto algorithm = Make(p.algorithm);
  const FlowResult shift = algorithm->Compute(first.view(), scene.Render(0, 0.4, -0.3, 1.0).view());
  const FlowResult cold = algorithm->Compute(first.view(), second.view());
  algorithm->SetTurnPrior(turn);
  const FlowResult primed = algorithm->Compute(first.view(), second.view());
  ASSERT_GT(primed.confidence, 0);
  ASSERT_GT(turn * primed.rotation_dx_px_per_rad, 0.5) << "the turn must matter";
  // A turn of theta also pulls each pixel towards the centre by theta^2 / 2 of
  // its offset (the field is the first order of the rotation): for LK's mean,
  // theta^2 / 2 of the kept pixels' centroid (-R_y, R_x) with square pixels.
  const double shrink = 0.5 * turn * turn;
  const double expected_dx =
      shift.dx_px + turn * primed.rotation_dx_px_per_rad + shrink * primed.rotation_dy_px_per_rad;
  const double expected_dy =
      shift.dy_px + turn * primed.rotation_dy_px_per_rad - shrink * primed.rotation_dx_px_per_rad;
  if (p.algorithm == "lucas_kanade") {
    EXPECT_NEAR(primed.dx_px, expected_dx, 0.012);
    EXPECT_NEAR(primed.dy_px, expected_dy, 0.012);
    EXPECT_GT(std::hypot(cold.dx_px - expected_dx, cold.dy_px - expected_dy), 0.02);
  } else if (p.algorithm != "lucas_kanade_opencv") {
    // Image Interpolation's one global solve cannot follow a field that moves
    // the edge by 2 px: without the prior the one-shot solve reads the turn
    // 0.6 px off its own linear response (three solves: 0.03 px); with it, as
    // the translation alone plus turn x response, within 0.04 px (0.003 px).
    const double primed_error = std::hypot(primed.dx_px - expected_dx, primed.dy_px - expected_dy);
    const double cold_error = std::hypot(cold.dx_px - expected_dx, cold.dy_px - expected_dy);
    EXPECT_LT(primed_error, 0.045);
    EXPECT_GT(cold_error, 5 * primed_error);
  } else {
    // OpenCV iterates each point to convergence: the prior changes nothing.
    EXPECT_NEAR(primed.dx_px, cold.dx_px, 0.01);
    EXPECT_NEAR(primed.dy_px, cold.dy_px, 0.01);
  }
}

INSTANTIATE_TEST_SUITE_P(
    Algorithms, TurnPriorTest,
    ::testing::Values(TurnCase{"lucas_kanade", 64}, TurnCase{"lucas_kanade", 128},
                      TurnCase{"lucas_kanade_opencv", 64}, TurnCase{"image_interpolation", 64},
                      TurnCase{"image_interpolation", 256},
                      TurnCase{"image_interpolation_iterated", 128}),
    [](const ::testing::TestParamInfo<TurnCase>& param) {
      return param.param.algorithm + "_" + std::to_string(param.param.size_px) + "px";
    });

TEST(RotationalResponse, ATurnPriorMustBeFinite) {
  auto lk = MakeFlowAlgorithm("lucas_kanade");
  EXPECT_THROW(lk->SetTurnPrior(std::nan("")), std::invalid_argument);
}

TEST(RotationalResponse, DenseLucasKanadeGivesTheMeanFieldOverItsValidPixels) {
  auto lk = MakeFlowAlgorithm("lucas_kanade");
  lk->SetFocalRatio(1.5);
  const GroundScene scene(64, 48);
  DenseField field;
  const FlowResult r = lk->ComputeDense(scene.Render(0, 0, 0, 1.5).view(),
                                        scene.Render(0.01, 0.2, 0.1, 1.5).view(), &field);
  ASSERT_GT(r.valid_pixels, 0);
  const auto rotation = RotationalField::For(64, 48, 1.5);
  double sum_dx = 0;
  double sum_dy = 0;
  int count = 0;
  for (int y = 0; y < field.height; ++y) {
    for (int x = 0; x < field.width; ++x) {
      if (field.valid[static_cast<std::size_t>(y * field.width + x)] == 0) continue;
      sum_dx += rotation.dx_px(x, y);
      sum_dy += rotation.dy_px(x, y);
      ++count;
    }
  }
  ASSERT_EQ(count, r.valid_pixels);
  EXPECT_NEAR(r.rotation_dx_px_per_rad, sum_dx / count, 1e-6);
  EXPECT_NEAR(r.rotation_dy_px_per_rad, sum_dy / count, 1e-6);
}

TEST(RotationalResponse, DenseFieldWithATurnPriorHoldsTheTurnAndAveragesToTheResult) {
  auto lk = MakeFlowAlgorithm("lucas_kanade");
  const GroundScene scene(128, 128);
  const double turn = 1.5 / 64;  // 1.5 px at the edge: the turned warp is used
  lk->SetTurnPrior(turn);
  DenseField field;
  const FlowResult r = lk->ComputeDense(scene.Render(0, 0, 0, 1.0).view(),
                                        scene.Render(turn, 0.3, 0.2, 1.0).view(), &field);
  ASSERT_GT(r.valid_pixels, 0);
  double sum_u = 0;
  double sum_v = 0;
  double rows_below = 0;
  double rows_above = 0;
  double count_below = 0;
  double count_above = 0;
  for (int y = 0; y < field.height; ++y) {
    for (int x = 0; x < field.width; ++x) {
      const auto i = static_cast<std::size_t>(y * field.width + x);
      if (field.valid[i] == 0) continue;
      sum_u += field.u_px[i];
      sum_v += field.v_px[i];
      // The field's u grows with the row: compare two bands of rows.
      (y > 100 ? rows_below : rows_above) += field.u_px[i];
      (y > 100 ? count_below : count_above) += 1;
    }
  }
  EXPECT_NEAR(sum_u / r.valid_pixels, r.dx_px, 1e-3);
  EXPECT_NEAR(sum_v / r.valid_pixels, r.dy_px, 1e-3);
  ASSERT_GT(count_below, 0);
  ASSERT_GT(count_above, 0);
  // Rows about 40 px apart differ by the turn times 40 px along u.
  const auto rotation = RotationalField::For(128, 128, 1.0);
  double mean_y_below = 0;
  double mean_y_above = 0;
  for (int y = 0; y < field.height; ++y) {
    for (int x = 0; x < field.width; ++x) {
      if (field.valid[static_cast<std::size_t>(y * field.width + x)] == 0) continue;
      (y > 100 ? mean_y_below : mean_y_above) += y;
    }
  }
  mean_y_below /= count_below;
  mean_y_above /= count_above;
  EXPECT_NEAR(rows_below / count_below - rows_above / count_above,
              turn * (rotation.dx_px(0, mean_y_below) - rotation.dx_px(0, mean_y_above)), 0.03);
}

TEST(RotationalResponse, FieldIsTheTurnOfTheImagePlane) {
  // 1 rad of turn moves the content below the centre towards +u and the
  // content right of the centre towards -v (docs/frames.md; derivation in
  // docs/control.md), scaled by the pixel shape.
  const auto f = RotationalField::For(5, 3, 2.0);
  EXPECT_DOUBLE_EQ(f.dx_px(2, 2), 2.0);   // one row below the centre (2, 1)
  EXPECT_DOUBLE_EQ(f.dy_px(4, 1), -1.0);  // two columns right: -2 / 2
  EXPECT_DOUBLE_EQ(f.dx_px(2, 1), 0.0);
  EXPECT_DOUBLE_EQ(f.dy_px(2, 1), 0.0);
}

TEST(RotationalResponse, RejectsABadFocalRatio) {
  auto lk = MakeFlowAlgorithm("lucas_kanade");
  EXPECT_THROW(lk->SetFocalRatio(0.0), std::invalid_argument);
  EXPECT_THROW(lk->SetFocalRatio(std::nan("")), std::invalid_argument);
  EXPECT_THROW(lk->SetFocalRatio(-1.0), std::invalid_argument);
}

}  // namespace
}  // namespace beeloop::flow
