// How our Lucas-Kanade reads a small turn of the rendered meadow, against the
// analytic rotational field over its own valid pixels (FlowResult's rotational
// response, flow_algorithm.hpp), and against the same LK's reading of the
// first frame turned in image space by OpenCV (Lanczos-4), a turn with no
// rendering in it (docs/flow-algorithms.md, "Small motions on rendered frames").
//
// The body turns at 0.2 rad/s around hover, frames at 120 Hz: 0.0017 rad a
// frame, which moves a 128 px image's edge by 0.1 px, below LK's turn-prior
// threshold, the regime of the yaw limit cycle in Table I (docs/sweep.md).

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <memory>
#include <numbers>
#include <opencv2/imgproc.hpp>
#include <span>
#include <vector>

#include "beeloop/core/image.hpp"
#include "beeloop/core/types.hpp"
#include "beeloop/environment/renderer.hpp"
#include "beeloop/environment/scene.hpp"
#include "beeloop/flow/lucas_kanade.hpp"
#include "beeloop/flow/rigid_motion.hpp"
#include "beeloop/sensors/default_lut.hpp"
#include "beeloop/sensors/firefly_model.hpp"

namespace beeloop {
namespace {

namespace env = beeloop::environment;

constexpr double kFovDeg = 110.0;
constexpr double kRateHz = 120.0;
constexpr double kTurnRateRadps = 0.2;
constexpr int kPairs = 24;

/// Mean over the frame pairs of the flow along u per radian of turn, and of
/// LK's predicted response (the field's mean over its valid pixels), px/rad.
struct Reading {
  double measured_px_per_rad = 0.0;
  double predicted_px_per_rad = 0.0;
  [[nodiscard]] double error() const { return measured_px_per_rad - predicted_px_per_rad; }
};

/// `image` turned by `turn_rad` about its centre, as the camera's turn moves
/// content (RotationalField: du = v' turn, dv = -u' turn), resampled by OpenCV.
Image TurnedInImageSpace(const Image& image, double turn_rad) {
  const cv::Mat source(image.height(), image.width(), CV_8UC1,
                       const_cast<std::uint8_t*>(image.data()));
  const double cx = 0.5 * (image.width() - 1), cy = 0.5 * (image.height() - 1);
  const double c = std::cos(turn_rad), s = std::sin(turn_rad);
  // Inverse map: output pixel p shows the source at c + M (p - c), M the
  // rotation [cos, -sin; sin, cos]: content moves by (v' turn, -u' turn).
  const cv::Mat map =
      (cv::Mat_<double>(2, 3) << c, -s, cx - c * cx + s * cy, s, c, cy - s * cx - c * cy);
  cv::Mat turned;
  cv::warpAffine(source, turned, map, source.size(), cv::INTER_LANCZOS4 | cv::WARP_INVERSE_MAP,
                 cv::BORDER_REPLICATE);
  Image out(image.width(), image.height(), 1);
  std::memcpy(out.data(), turned.data, turned.total());
  return out;
}

class RenderedTurnTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    renderer_ = env::Renderer::Create();
    renderer_->LoadScene(env::LoadSceneFile(env::DefaultScenePath(BEELOOP_TEST_DATA_ROOT)));
  }
  static void TearDownTestSuite() { renderer_.reset(); }

  /// LK (defaults but the prefilter; the turn as its prior, as the plugin
  /// gives it) over kPairs pairs of sensor frames of the turning body. With
  /// `image_space`, each pair's second frame is its first turned by OpenCV.
  static Reading Read(int resolution_px, double presmooth_sigma_px, bool image_space) {
    env::CameraSpec spec;
    spec.resolution_px = resolution_px;
    spec.fov_deg = kFovDeg;
    spec.supersample = SupersampleForSize(resolution_px, resolution_px);
    sensors::FireflyConfig config;
    config.square_resolution_px = resolution_px;
    config.field_of_view_deg = kFovDeg;
    sensors::FireflyModel model(sensors::SharedDefaultLut(), config);
    flow::LucasKanadeOptions options;
    options.presmooth_sigma_px = presmooth_sigma_px;
    flow::LucasKanade lk(options);
    const double turn = kTurnRateRadps / kRateHz;
    const auto frame_at = [&](int k) {
      Image rgb;
      renderer_->RenderInto(
          spec, env::CameraPose::Planar({0.0, 0.0, 0.5}, turn * (k - 0.5 * kPairs)), rgb);
      Image grey;
      model.Process(rgb, &grey);
      return grey;
    };
    Reading sum;
    Image previous = frame_at(0);
    for (int k = 1; k <= kPairs; ++k) {
      Image current = image_space ? TurnedInImageSpace(previous, turn) : frame_at(k);
      lk.SetTurnPrior(turn);
      const flow::FlowResult r = lk.Compute(previous.view(), current.view());
      EXPECT_GT(r.confidence, 0.5);
      sum.measured_px_per_rad += r.dx_px / turn;
      sum.predicted_px_per_rad += r.rotation_dx_px_per_rad;
      previous = image_space ? frame_at(k) : std::move(current);
    }
    sum.measured_px_per_rad /= kPairs;
    sum.predicted_px_per_rad /= kPairs;
    std::printf("%3d px, prefilter %.1f px, %-16s: u reads %7.2f px/rad, field predicts %7.2f\n",
                resolution_px, presmooth_sigma_px, image_space ? "image-space turn" : "rendered",
                sum.measured_px_per_rad, sum.predicted_px_per_rad);
    return sum;
  }

  static std::unique_ptr<env::Renderer> renderer_;
};

std::unique_ptr<env::Renderer> RenderedTurnTest::renderer_;

// Unfiltered, the rendered turn reads several times off its own field: the
// meadow's finest detail is aliased at the sensor's pixels, and under a
// sub-pixel turn it moves at speeds of its own. An image-space turn of the
// same frames reads close to the field, so LK itself is not the cause.
// The 0.7 px prefilter cuts the rendered error to well under half (measured
// by the experiment of docs/flow-algorithms.md: 8.1 -> 2.4 px/rad at 128 px,
// 19.1 -> 3.1 at 256 px). The figures are llvmpipe's; a GPU driver filters
// textures its own way, so on the EGL device platform they will differ.
TEST_F(RenderedTurnTest, APrefilterMakesASmallRenderedTurnReadAsItsField) {
  for (const int size : {128, 256}) {
    SCOPED_TRACE(size);
    // What a 1 % misreading of the turn's edge displacement would be.
    const double edge_px_per_rad = 0.5 * size;
    const Reading raw = Read(size, 0.0, false);
    const Reading image_space = Read(size, 0.0, true);
    const Reading filtered = Read(size, 0.7, false);
    EXPECT_GT(std::abs(raw.error()), 0.06 * edge_px_per_rad) << "the defect must show";
    EXPECT_LT(std::abs(image_space.error()), 0.025 * edge_px_per_rad);
    EXPECT_LT(std::abs(filtered.error()), std::abs(raw.error()) / 2.5);
    EXPECT_LT(std::abs(filtered.error()), 0.045 * edge_px_per_rad);
  }
}

// The body rate fitted to LK's per-pixel field (the rate about the optical
// axis alone, as `rate_fit: optical_axis` fits it, in the plugin's two passes
// through the warp; no attitude source, as with `imu: none`, so each pair
// starts from the last pair's rate) recovers prescribed turns of the rendered
// meadow within 5 % from 0.2 rad/s up, at the main job's 100 Hz and 90 deg,
// with LK's 1 px prefilter. Unfiltered it does not: the meadow's aliased
// detail moves at speeds of its own under small turns (the defect the first
// test shows), and at 0.2 rad/s the fit reads 15 % low.
TEST_F(RenderedTurnTest, TheRateFittedToTheFieldRecoversPrescribedTurns) {
  constexpr double kFrameRateHz = 100.0;
  constexpr int kFitPairs = 20;
  constexpr int kPasses = 2;  // the plugin's rate_fit_passes default
  for (const int size : {64, 128}) {
    env::CameraSpec spec;
    spec.resolution_px = size;
    spec.fov_deg = 90.0;
    spec.supersample = SupersampleForSize(size, size);
    sensors::FireflyConfig config;
    config.square_resolution_px = size;
    config.field_of_view_deg = 90.0;
    sensors::FireflyModel model(sensors::SharedDefaultLut(), config);
    flow::LucasKanadeOptions filtered_options;
    filtered_options.presmooth_sigma_px = 1.0;
    flow::LucasKanade filtered(filtered_options);
    flow::LucasKanade raw;
    flow::RigidFlowView geometry;
    geometry.focal_x_px = geometry.focal_y_px = 0.5 * size / std::tan(0.25 * std::numbers::pi);
    geometry.plane_normal_camera = {0, 1, 0};  // the ground under a level sensor
    flow::RigidMotionOptions options;
    options.solve_rate = {false, false, true};
    options.correlation_px = raw.options().window_px;
    for (const double rate : {0.2, 0.5, 1.0, 2.0, -0.7}) {
      const auto frame_at = [&](int k) {
        Image rgb;
        renderer_->RenderInto(
            spec, env::CameraPose::Planar({0.0, 0.0, 0.5}, rate * k / kFrameRateHz), rgb);
        Image grey;
        model.Process(rgb, &grey);
        return grey;
      };
      // Mean fitted rate over the pairs, each pair starting from the last one's rate.
      const auto mean_rate = [&](flow::LucasKanade& lk, double* sigma) {
        flow::DenseField field;
        std::vector<float> u, v;
        double sum = 0, turn = 0;
        *sigma = 0;
        Image previous = frame_at(0);
        for (int k = 1; k <= kFitPairs; ++k) {
          Image current = frame_at(k);
          const flow::WarpedRateFit fit =
              flow::FitRatesThroughWarp(lk, previous.view(), current.view(), kFrameRateHz, turn,
                                        geometry, options, kPasses, &field, &u, &v);
          EXPECT_TRUE(fit.fit.ok);
          // The warp's threshold is the algorithm's own again after the passes.
          EXPECT_EQ(lk.options().turn_warp_min_px, flow::LucasKanadeOptions{}.turn_warp_min_px);
          sum += fit.fit.rate_radps[2];
          *sigma += fit.fit.rate_sigma_radps[2] / kFitPairs;
          turn = fit.fit.rate_radps[2] / kFrameRateHz;
          previous = std::move(current);
        }
        return sum / kFitPairs;
      };
      double sigma = 0, raw_sigma = 0;
      const double fitted = mean_rate(filtered, &sigma);
      const double unfiltered = mean_rate(raw, &raw_sigma);
      std::printf(
          "%3d px, %5.2f rad/s: fitted %7.4f rad/s (%+.1f %%, sigma %.4f); "
          "unfiltered %+.1f %%\n",
          size, rate, fitted, 100 * (fitted / rate - 1), sigma, 100 * (unfiltered / rate - 1));
      EXPECT_NEAR(fitted, rate, 0.05 * std::abs(rate)) << size << " px";
      if (rate == 0.2) {
        EXPECT_LT(unfiltered, 0.9 * rate) << "the defect must show";
      }
    }
  }
}

}  // namespace
}  // namespace beeloop
