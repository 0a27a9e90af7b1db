// Accuracy of every flow plugin on photographic textures moved by exact
// Fourier subpixel shifts and rotations. Prints the table
// of docs/flow-algorithms.md ("Accuracy on natural textures"):
//   build/release/tests/flow_test --gtest_filter='NaturalTexture*'
// Bounds: our LK's 90th-percentile endpoint error no worse than OpenCV's
// pyramidal LK per frame size (all textures together), and Image
// Interpolation's gain along the shift within 5 % of 1 for shifts up to 1.5 px.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "beeloop/flow/image_interpolation.hpp"
#include "beeloop/flow/lucas_kanade.hpp"
#include "beeloop/flow/lucas_kanade_opencv.hpp"
#include "beeloop/flow/make_flow_algorithm.hpp"
#include "test_utilities/natural_textures.hpp"

namespace beeloop::flow {
namespace {

using testing::FourierPatch;
using testing::ReadPgm;
using testing::TextureDirectory;

constexpr int kSizes[] = {32, 64, 128};
constexpr const char* kTextures[] = {"brick", "grass", "gravel", "camera"};
// The plugins with their defaults (image_interpolation is Srinivasan's one-shot
// solve, the paper's), plus the iterated II (iterations: 3) that meets the bound.
constexpr const char* kPlugins[] = {"lucas_kanade", "lucas_kanade_prefilter", "image_interpolation",
                                    "image_interpolation_iterated", "lucas_kanade_opencv"};
constexpr int kMarginPx = 32;  // around the frame, inside the mirrored patch
constexpr int kShiftCases = 32;
constexpr int kRotationCases = 8;

// The plugins with their defaults, except that OpenCV tracks a grid of 32 x 32
// points (every pixel at 32 px, every 4th at 128 px): the mean of 1024 tracks
// is as good a reference as that of every pixel, at a sixteenth of the time.
std::vector<std::unique_ptr<FlowAlgorithm>> Algorithms(int size) {
  std::vector<std::unique_ptr<FlowAlgorithm>> algorithms;
  for (const char* name : kPlugins) {
    if (std::string(name) == "lucas_kanade_opencv") {
      LucasKanadeOpenCvOptions options;
      options.grid_step_px = size / 32;
      algorithms.push_back(std::make_unique<LucasKanadeOpenCv>(options));
    } else if (std::string(name) == "lucas_kanade_prefilter") {
      LucasKanadeOptions options;
      options.presmooth_sigma_px = 0.7;  // the value docs/flow-algorithms.md recommends
      algorithms.push_back(std::make_unique<LucasKanade>(options));
    } else if (std::string(name) == "image_interpolation_iterated") {
      ImageInterpolationOptions options;
      options.iterations = 3;
      algorithms.push_back(std::make_unique<ImageInterpolation>(options));
    } else {
      algorithms.push_back(MakeFlowAlgorithm(name));
    }
  }
  return algorithms;
}
struct Case {
  int patch = 0;
  double dx_px = 0;
  double dy_px = 0;
  double rotation_rad = 0;
};

// Shifts spread evenly over the disc of radius 2 px (magnitudes uniform in
// (0, 2], golden-angle directions), then small rotations with a shift.
std::vector<Case> Cases(int patches) {
  std::vector<Case> cases;
  constexpr double kGoldenAngle = 2.399963229728653;
  for (int i = 0; i < kShiftCases + kRotationCases; ++i) {
    Case c;
    c.patch = i % patches;
    const bool rotation = i >= kShiftCases;
    const double magnitude =
        rotation ? 0.2 + 0.2 * (i - kShiftCases) : 2.0 * (i + 0.5) / kShiftCases;
    c.dx_px = magnitude * std::cos(kGoldenAngle * i);
    c.dy_px = magnitude * std::sin(kGoldenAngle * i);
    if (rotation) c.rotation_rad = ((i % 2 == 0) ? 1.0 : -1.0) * (i % 4 < 2 ? 0.01 : 0.02);
    cases.push_back(c);
  }
  return cases;
}

double Percentile(std::vector<double> values, double p) {
  std::sort(values.begin(), values.end());
  const double rank = p * static_cast<double>(values.size() - 1);
  const auto lo = static_cast<std::size_t>(std::floor(rank));
  const std::size_t hi = std::min(lo + 1, values.size() - 1);
  return values[lo] + (rank - static_cast<double>(lo)) * (values[hi] - values[lo]);
}

struct Cell {
  std::vector<double> shift_errors_px;
  std::vector<double> rotation_errors_px;
  std::vector<double> gains;  // estimate along the true shift / its magnitude, 0.35..1.5 px
  double along_px2 = 0;       // sum of estimate . true shift over those cases
  double truth_px2 = 0;       // sum of |true shift|^2 over those cases
  // Least-squares gain of the estimate on the true shift: the slope that the
  // closed loop sees, unlike one case's ratio, which at 0.35 px turns a 0.02 px
  // error into 6 %.
  [[nodiscard]] double Slope() const { return along_px2 / truth_px2; }
};

// plugin -> texture -> size -> cell; computed once for all tests below.
using Results = std::map<std::string, std::map<std::string, std::map<int, Cell>>>;

const Results& SuiteResults() {
  static const Results results = [] {
    Results r;
    for (const char* texture_name : kTextures) {
      const Image texture = ReadPgm(TextureDirectory() + "/" + texture_name + ".pgm");
      for (const int size : kSizes) {
        const auto algorithms = Algorithms(size);
        const int side = size + 2 * kMarginPx;
        // Several disjoint patches of the texture at the small sizes.
        std::vector<FourierPatch> patches;
        for (int py = 0; py + side <= texture.height(); py += side) {
          for (int px = 0; px + side <= texture.width(); px += side) {
            patches.emplace_back(texture, px, py, side);
          }
        }
        const std::vector<Image> previous = [&] {
          std::vector<Image> frames;
          for (const FourierPatch& p : patches) frames.push_back(p.Render(size, 0, 0, 0));
          return frames;
        }();
        for (const Case& c : Cases(static_cast<int>(patches.size()))) {
          const Image current = patches[static_cast<std::size_t>(c.patch)].Render(
              size, c.dx_px, c.dy_px, c.rotation_rad);
          for (std::size_t a = 0; a < algorithms.size(); ++a) {
            const FlowResult f = algorithms[a]->Compute(
                previous[static_cast<std::size_t>(c.patch)].view(), current.view());
            Cell& cell = r[kPlugins[a]][texture_name][size];
            const double error = std::hypot(f.dx_px - c.dx_px, f.dy_px - c.dy_px);
            if (c.rotation_rad == 0.0) {
              cell.shift_errors_px.push_back(error);
              const double magnitude = std::hypot(c.dx_px, c.dy_px);
              if (magnitude >= 0.35 && magnitude <= 1.5) {
                const double along = f.dx_px * c.dx_px + f.dy_px * c.dy_px;
                cell.gains.push_back(along / (magnitude * magnitude));
                cell.along_px2 += along;
                cell.truth_px2 += magnitude * magnitude;
              }
            } else {
              cell.rotation_errors_px.push_back(error);
            }
          }
        }
      }
    }
    return r;
  }();
  return results;
}

// Shift cases of all textures at one size (4 x 32).
std::vector<double> PooledShiftErrors(const std::string& plugin, int size) {
  std::vector<double> all;
  for (const auto& [texture, sizes] : SuiteResults().at(plugin)) {
    const Cell& cell = sizes.at(size);
    all.insert(all.end(), cell.shift_errors_px.begin(), cell.shift_errors_px.end());
  }
  return all;
}

// The gain farthest from 1.
double WorstGain(const std::vector<double>& gains) {
  double worst = 1.0;
  for (const double g : gains) {
    if (std::abs(g - 1.0) > std::abs(worst - 1.0)) worst = g;
  }
  return worst;
}

TEST(NaturalTextureAccuracy, PrintsTheTable) {
  std::printf(
      "| plugin | texture | size px | shift median px | shift p90 px | rotation median px | "
      "rotation p90 px | gain 0.35-1.5 px: slope | median | worst "
      "|\n|---|---|---|---|---|---|---|---|---|---|\n");
  for (const char* plugin : kPlugins) {
    for (const char* texture : kTextures) {
      for (const int size : kSizes) {
        const Cell& c = SuiteResults().at(plugin).at(texture).at(size);
        std::printf("| %s | %s | %d | %.3f | %.3f | %.3f | %.3f | %.3f | %.3f | %.3f |\n", plugin,
                    texture, size, Percentile(c.shift_errors_px, 0.5),
                    Percentile(c.shift_errors_px, 0.9), Percentile(c.rotation_errors_px, 0.5),
                    Percentile(c.rotation_errors_px, 0.9), c.Slope(), Percentile(c.gains, 0.5),
                    WorstGain(c.gains));
      }
    }
  }
  std::printf(
      "\n| plugin | size px | shifts, all textures: median px | p90 px | gain slope |\n"
      "|---|---|---|---|---|\n");
  for (const char* plugin : kPlugins) {
    for (const int size : kSizes) {
      const auto all = PooledShiftErrors(plugin, size);
      double along = 0, truth = 0;
      for (const auto& [texture, sizes] : SuiteResults().at(plugin)) {
        along += sizes.at(size).along_px2;
        truth += sizes.at(size).truth_px2;
      }
      std::printf("| %s | %d | %.3f | %.3f | %.3f |\n", plugin, size, Percentile(all, 0.5),
                  Percentile(all, 0.9), along / truth);
    }
  }
  SUCCEED();
}

// Per size over all textures: one texture's 32 cases give a 90th percentile
// that rests on three or four pairs, and a texture where every estimator
// struggles (brick at 32 px: periodic mortar lines) would decide alone.
TEST(NaturalTextureAccuracy, OurLucasKanadeTailIsNoWorseThanOpenCvs) {
  for (const int size : kSizes) {
    const double ours = Percentile(PooledShiftErrors("lucas_kanade", size), 0.9);
    const double opencv = Percentile(PooledShiftErrors("lucas_kanade_opencv", size), 0.9);
    EXPECT_LE(ours, opencv) << "size " << size << " px";
    // And in absolute terms, so that both cannot drift together.
    EXPECT_LE(ours, size <= 32 ? 0.08 : 0.03) << "size " << size << " px";
  }
}

// Each texture and size: the least-squares gain of the estimate along the true
// shift, over the shift cases of 0.35-1.5 px, within 5 % of 1.
TEST(NaturalTextureAccuracy, IteratedImageInterpolationGainIsWithinFivePercentOfOne) {
  for (const char* texture : kTextures) {
    for (const int size : kSizes) {
      const Cell& c = SuiteResults().at("image_interpolation_iterated").at(texture).at(size);
      ASSERT_FALSE(c.gains.empty());
      EXPECT_NEAR(c.Slope(), 1.0, 0.05) << texture << " at " << size << " px";
    }
  }
}

// The suite can tell: Srinivasan's one-shot solve misses the 5 % somewhere.
TEST(NaturalTextureAccuracy, OneShotImageInterpolationMissesTheGainBound) {
  double worst = 1.0;
  for (const char* texture : kTextures) {
    for (const int size : kSizes) {
      const double g = SuiteResults().at("image_interpolation").at(texture).at(size).Slope();
      if (std::abs(g - 1.0) > std::abs(worst - 1.0)) worst = g;
    }
  }
  EXPECT_GT(std::abs(worst - 1.0), 0.05);
}

}  // namespace
}  // namespace beeloop::flow
