// How far each pixel-integration mode's sensor image is from a reference: the
// same view rendered with 8 x 8 exact supersampling (64 shaded samples per
// pixel), both put through the same FireflySmall model (default LUT, 8-bit
// ADC, no noise). Reported per resolution and field of view as the mean and
// the 99th percentile of |mode - reference| in ADC codes over a set of views
// around hover (docs/environment.md, "Pixel integration against a
// reference").

#include <fmt/format.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "beeloop/core/image.hpp"
#include "beeloop/environment/renderer.hpp"
#include "beeloop/environment/scene.hpp"
#include "beeloop/sensors/default_lut.hpp"
#include "beeloop/sensors/firefly_model.hpp"

namespace beeloop {
namespace {

namespace env = beeloop::environment;

struct Mode {
  const char* name;
  env::PixelIntegration integration;
  int supersample;
};

struct Distance {
  double mean_codes = 0.0;
  double p99_codes = 0.0;
};

/// Views around hover: the hover height and higher and lower, a drift along X
/// and turns of the body, the Table I gust's range of poses.
std::vector<env::CameraPose> Views() {
  std::vector<env::CameraPose> views;
  for (const double height_m : {0.3, 0.5, 0.8}) {
    for (const double x_m : {-0.4, 0.0, 0.37}) {
      for (const double psi_rad : {-0.35, 0.0, 0.2}) {
        views.push_back(env::CameraPose::Planar({x_m, 0.0, height_m}, psi_rad));
      }
    }
  }
  return views;
}

class PixelIntegrationFidelityTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    renderer_ = env::Renderer::Create();
    env::SceneDescription scene = env::LoadSceneFile(env::DefaultScenePath(BEELOOP_TEST_DATA_ROOT));
    renderer_->LoadScene(scene);
  }
  static void TearDownTestSuite() { renderer_.reset(); }

  /// The sensor images of every view at one resolution and field of view.
  static std::vector<Image> SensorImages(const Mode& mode, int resolution_px, double fov_deg) {
    env::CameraSpec spec;
    spec.resolution_px = resolution_px;
    spec.fov_deg = fov_deg;
    spec.integration = mode.integration;
    spec.supersample = mode.supersample;
    sensors::FireflyConfig config;
    config.square_resolution_px = resolution_px;
    config.field_of_view_deg = fov_deg;
    sensors::FireflyModel model(sensors::SharedDefaultLut(), config);
    std::vector<Image> out;
    Image rgb;
    for (const env::CameraPose& pose : Views()) {
      renderer_->RenderInto(spec, pose, rgb);
      Image grey;
      model.Process(rgb, &grey);
      out.push_back(std::move(grey));
    }
    return out;
  }

  static Distance Compare(const std::vector<Image>& a, const std::vector<Image>& b) {
    std::vector<int> diff;
    for (std::size_t v = 0; v < a.size(); ++v) {
      const std::size_t n = a[v].size_bytes();
      for (std::size_t i = 0; i < n; ++i) diff.push_back(std::abs(a[v].data()[i] - b[v].data()[i]));
    }
    Distance d;
    double sum = 0.0;
    for (const int x : diff) sum += x;
    d.mean_codes = sum / static_cast<double>(diff.size());
    const std::size_t k = static_cast<std::size_t>(0.99 * static_cast<double>(diff.size() - 1));
    std::nth_element(diff.begin(), diff.begin() + static_cast<std::ptrdiff_t>(k), diff.end());
    d.p99_codes = diff[k];
    return d;
  }

  static inline std::unique_ptr<env::Renderer> renderer_;
};

// Exact supersampling converges on the reference as the factor grows, at
// every size and field of view, and the sensors' default factor
// (SupersampleForSize: 3 x 3 under 128 px, 2 x 2 from 128 px) is within 1 code
// mean of it: the project's fidelity bound. 4 x 4 is within it everywhere too.
TEST_F(PixelIntegrationFidelityTest, SupersamplingConvergesOnAnEightByEightReference) {
  const Mode reference{"supersample 8 (reference)", env::PixelIntegration::kSupersample, 8};
  const Mode exact[] = {
      {"point sampled (supersample 1)", env::PixelIntegration::kSupersample, 1},
      {"supersample 2", env::PixelIntegration::kSupersample, 2},
      {"supersample 3", env::PixelIntegration::kSupersample, 3},
      {"supersample 4", env::PixelIntegration::kSupersample, 4},
  };
  const Mode msaa[] = {
      {"multisample 2", env::PixelIntegration::kMultisample, 2},
      {"multisample 4", env::PixelIntegration::kMultisample, 4},
  };
  std::printf("| mode | px | fov | mean |d| codes | p99 |d| codes |\n|---|---|---|---|---|\n");
  const auto row = [](const Mode& mode, int px, double fov, const Distance& d) {
    const bool is_default = mode.integration == env::PixelIntegration::kSupersample &&
                            mode.supersample == SupersampleForSize(px, px);
    std::printf("| %s%s | %d | %.0f | %.3f | %.0f |\n", mode.name, is_default ? " (default)" : "",
                px, fov, d.mean_codes, d.p99_codes);
  };
  for (const int px : {32, 64, 128, 256}) {
    for (const double fov : {70.0, 90.0, 110.0}) {
      const std::string where = fmt::format("{} px, {} deg", px, fov);
      const std::vector<Image> ref = SensorImages(reference, px, fov);
      double previous = 256.0;
      for (const Mode& mode : exact) {
        const Distance d = Compare(SensorImages(mode, px, fov), ref);
        row(mode, px, fov, d);
        EXPECT_LT(d.mean_codes, previous) << mode.name << " at " << where;
        previous = d.mean_codes;
        if (mode.supersample == 4 || mode.supersample == SupersampleForSize(px, px)) {
          EXPECT_LT(d.mean_codes, 1.0) << mode.name << " at " << where;
        }
      }
      for (const Mode& mode : msaa) row(mode, px, fov, Compare(SensorImages(mode, px, fov), ref));
    }
  }
}

}  // namespace
}  // namespace beeloop
