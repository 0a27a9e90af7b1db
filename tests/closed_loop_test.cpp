// The whole loop through the real plugins: meadow renderer, virtual Firefly,
// each flow algorithm, the hover controller and the planar body. Short runs
// at low resolution keep the suite fast; the claims are the paper's: the bee
// stays in its flight volume and its velocity converges after the gust.

#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <regex>

#include "beeloop/core/simulation.hpp"
#include "beeloop/testing/files.hpp"
#include "beeloop/testing/temp_dir.hpp"

namespace beeloop {
namespace {

namespace fs = std::filesystem;

fs::path SourceDir() {
  const char* dir = std::getenv("BEELOOP_SOURCE_DIR");
  return dir ? fs::path(dir) : fs::current_path();
}

struct Case {
  std::string flow;
  std::string wind;
  friend void PrintTo(const Case& c, std::ostream* os) { *os << c.flow << " / " << c.wind; }
};

class ClosedLoopTest : public ::testing::TestWithParam<Case> {};

TEST_P(ClosedLoopTest, HoversThroughTheGustAndConverges) {
  const Case c = GetParam();
  const testing::TempDir dir("closed_loop_" + c.flow + "_" + c.wind);
  const fs::path out = dir / "run";
  PluginLoader loader;
  RunConfig config =
      LoadRunConfig(SourceDir() / "configs" / "hover.yaml",
                    {"run.duration_s=12", "run.plot=false", "run.output_dir=" + out.string(),
                     "sensor.resolution_px=32", "sensor.supersample=2", "flow.plugin=" + c.flow,
                     "environment.wind=" + c.wind},
                    loader);
  Simulation simulation(std::move(config), loader);
  const RunResult r = simulation.Run();
  EXPECT_EQ(r.metrics.status, "completed") << r.metrics.status_message;
  EXPECT_DOUBLE_EQ(r.virtual_time_s, 12.0);
  // A 3 m/s gust pushes the bee; the flow-fed controller must bring |X'|
  // back under 0.1 m/s (and keep it there for 0.5 s) before the run ends.
  EXPECT_GT(r.metrics.max_abs_velocity_mps, 0.05);  // the gust did act
  EXPECT_LT(r.metrics.max_abs_velocity_mps, 1.0);
  EXPECT_TRUE(std::isfinite(r.metrics.convergence_time_s));
  EXPECT_LT(r.metrics.convergence_time_s, 11.0);
  // The calibration pan measured a gain with the frames' signs (docs/frames.md).
  const std::string meta = testing::ReadFile(out / "metadata.json");
  std::smatch m;
  ASSERT_TRUE(
      std::regex_search(meta, m, std::regex("\"lateral_px_per_s_per_mps\": (-?[0-9.e+-]+)")));
  EXPECT_LT(std::stod(m[1]), 0);
  ASSERT_TRUE(
      std::regex_search(meta, m, std::regex("\"vertical_px_per_s_per_mps\": (-?[0-9.e+-]+)")));
  EXPECT_GT(std::stod(m[1]), 0);
}

INSTANTIATE_TEST_SUITE_P(
    Flows, ClosedLoopTest,
    ::testing::Values(Case{"lucas_kanade", "impulse"}, Case{"lucas_kanade", "step"},
                      Case{"image_interpolation", "impulse"}, Case{"image_interpolation", "step"}),
    [](const ::testing::TestParamInfo<Case>& p) { return p.param.flow + "_" + p.param.wind; });

}  // namespace
}  // namespace beeloop
