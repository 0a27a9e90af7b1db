// The whole loop through the real plugins: meadow renderer, virtual Firefly,
// each flow algorithm, the hover controller and the planar body. Short runs
// at low resolution keep the suite fast; the claims are the paper's: the bee
// stays in its flight volume and its velocity converges after the gust.

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <regex>
#include <string>
#include <utility>
#include <vector>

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

// The attitude the controller and the flow read is the imu slot's: a gyro
// with a 25 % scale factor error and no noise gives an estimated psi' of
// exactly 1.25 times the true one at every tick, psi the integral of it, and
// the flow's frames the same turn between them.
TEST(ClosedLoopImuTest, TheControllerReadsTheAttitudeSourcesReading) {
  const testing::TempDir dir("closed_loop_imu");
  const fs::path out = dir / "run";
  PluginLoader loader;
  RunConfig config = LoadRunConfig(
      SourceDir() / "configs" / "hover.yaml",
      {"run.duration_s=4", "run.plot=false", "run.output_dir=" + out.string(),
       "sensor.resolution_px=32", "sensor.supersample=2", "imu.plugin=mems_gyro",
       "imu.rate_noise_density_dps=0", "imu.bias_instability_dph=0", "imu.rate_random_walk=0",
       "imu.scale_factor_error=0.25", "flow.record_frame_turn=true"},
      loader);
  Simulation simulation(std::move(config), loader);
  const RunResult r = simulation.Run();
  ASSERT_EQ(r.metrics.status, "completed") << r.metrics.status_message;
  const auto series = testing::ReadCsvColumns(out / "timeseries.csv");
  ASSERT_EQ(series.count("flow_frame_turn_rad"), 1u);
  const auto& psidot = series.at("psidot_radps");
  const auto& est = series.at("est_psidot_radps");
  const auto& psi = series.at("psi_rad");
  const auto& est_psi = series.at("est_psi_rad");
  const auto& turn = series.at("flow_frame_turn_rad");
  const std::size_t rows = psi.size();
  double max_psidot = 0, max_true_gap = 0, expected_psi = psi[0];
  for (std::size_t i = 0; i < rows; ++i) {
    EXPECT_NEAR(est[i], 1.25 * psidot[i], 1e-12) << "row " << i;
    // psi integrates the previous reading's rate from the true psi at the first tick.
    if (i > 0) expected_psi += est[i - 1] * 0.01;
    EXPECT_NEAR(est_psi[i], expected_psi, 1e-9) << "row " << i;
    // The flow's frames carry the same attitude: the turn between two frames
    // is the gyro's, not the body's.
    if (i > 0) {
      EXPECT_NEAR(turn[i], est_psi[i] - est_psi[i - 1], 1e-9) << "row " << i;
      max_true_gap = std::max(max_true_gap, std::abs(turn[i] - (psi[i] - psi[i - 1])));
    }
    max_psidot = std::max(max_psidot, std::abs(psidot[i]));
  }
  EXPECT_EQ(rows, 400u);
  EXPECT_GT(max_psidot, 0.05) << "the gust turned the body, so the check had something to see";
  EXPECT_GT(max_true_gap, 1e-5) << "the gyro's turn differs from the body's by its 25 %";
}

// With no attitude source (imu: none) the controller's psi' is the rate LK
// fits to its field, taken at the tick its frame pair ends, and psi its
// integral from the true psi at the first tick. It follows the body's turns
// through the gust (the rate within 0.03 rad/s RMS of the body's mean rate
// over each frame pair, psi within 0.02 rad), and hover is held.
TEST(ClosedLoopImuTest, WithNoAttitudeSourceTheAttitudeIsTheFlowsFittedRateIntegrated) {
  const testing::TempDir dir("closed_loop_imu_none");
  const fs::path out = dir / "run";
  PluginLoader loader;
  RunConfig config = LoadRunConfig(
      SourceDir() / "configs" / "hover_flow_rates.yaml",
      {"run.duration_s=12", "run.plot=false", "run.output_dir=" + out.string()}, loader);
  Simulation simulation(std::move(config), loader);
  const RunResult r = simulation.Run();
  ASSERT_EQ(r.metrics.status, "completed") << r.metrics.status_message;
  EXPECT_LT(r.metrics.max_abs_velocity_mps, 0.5);
  EXPECT_TRUE(std::isfinite(r.metrics.convergence_time_s));
  const auto series = testing::ReadCsvColumns(out / "timeseries.csv");
  ASSERT_EQ(series.count("flow_rate_z_radps"), 1u);
  ASSERT_EQ(series.count("flow_rate_sigma_z_radps"), 1u);
  const auto& fitted = series.at("flow_rate_z_radps");
  const auto& est = series.at("est_psidot_radps");
  const auto& est_psi = series.at("est_psi_rad");
  const auto& psi = series.at("psi_rad");
  const auto& psidot = series.at("psidot_radps");
  double expected_psi = psi[0], square_error = 0, max_psidot = 0, max_psi_error = 0;
  for (std::size_t i = 1; i < psi.size(); ++i) {
    ASSERT_TRUE(std::isfinite(fitted[i])) << "row " << i;
    EXPECT_NEAR(est[i], fitted[i], 1e-12) << "row " << i;
    expected_psi += fitted[i] * 0.01;
    EXPECT_NEAR(est_psi[i], expected_psi, 1e-9) << "row " << i;
    const double pair_mean = 0.5 * (psidot[i] + psidot[i - 1]);
    square_error += (fitted[i] - pair_mean) * (fitted[i] - pair_mean);
    max_psidot = std::max(max_psidot, std::abs(psidot[i]));
    max_psi_error = std::max(max_psi_error, std::abs(est_psi[i] - psi[i]));
  }
  EXPECT_EQ(est_psi[0], psi[0]);
  EXPECT_GT(max_psidot, 0.1) << "the gust turned the body, so the check had something to see";
  EXPECT_LT(std::sqrt(square_error / (psi.size() - 1)), 0.03);
  EXPECT_LT(max_psi_error, 0.02);
}

// imu: none with a flow plugin that fits no rates is refused at its first
// frame pair, naming the way out.
TEST(ClosedLoopImuTest, WithNoAttitudeSourceAFlowThatFitsNoRatesFailsTheRun) {
  const testing::TempDir dir("closed_loop_imu_none_ii");
  PluginLoader loader;
  RunConfig config = LoadRunConfig(
      SourceDir() / "configs" / "hover.yaml",
      {"run.duration_s=1", "run.plot=false", "run.output_dir=" + (dir / "run").string(),
       "sensor.resolution_px=32", "sensor.supersample=2", "imu.plugin=none"},
      loader);
  Simulation simulation(std::move(config), loader);
  try {
    (void)simulation.Run();
    ADD_FAILURE() << "the run should have failed";
  } catch (const std::exception& e) {
    EXPECT_THAT(e.what(), ::testing::HasSubstr("at tick 10"));
    EXPECT_THAT(e.what(), ::testing::HasSubstr("imu: none"));
    EXPECT_THAT(e.what(), ::testing::HasSubstr("set flow.rate_fit"));
  }
}

// Table I's hardest corner for the estimator: LK at 256 px with a 110 deg
// field of view. Its valid pixels sit far from the image centre and move with
// the image, so one calibrated rotation gain subtracts the wrong yaw flow and
// the bee fell (docs/control.md). Per-pixel de-rotation holds it.
TEST(ClosedLoopDerotationTest, LucasKanadeAt256PxAnd110DegHoldsHoverWithPerPixelDerotation) {
  const testing::TempDir dir("closed_loop_derotation");
  const fs::path out = dir / "run";
  PluginLoader loader;
  RunConfig config =
      LoadRunConfig(SourceDir() / "configs" / "hover.yaml",
                    {"run.duration_s=20", "run.plot=false", "run.output_dir=" + out.string(),
                     "run.loop_rate_hz=40", "sensor.resolution_px=256", "sensor.fov_deg=110",
                     "flow.plugin=lucas_kanade", "environment.wind=impulse",
                     "environment.wind_peak_mps=3", "controller.derotation=per_pixel"},
                    loader);
  Simulation simulation(std::move(config), loader);
  const RunResult r = simulation.Run();
  EXPECT_EQ(r.metrics.status, "completed") << r.metrics.status_message;
  EXPECT_LT(r.metrics.max_abs_velocity_mps, 0.5);
  EXPECT_TRUE(std::isfinite(r.metrics.convergence_time_s));
  const std::string meta = testing::ReadFile(out / "metadata.json");
  // The flow plugin's own prediction of the calibration turn (its pixels and
  // the analytic field) against the turn the renderer drew: same sign, and
  // within 10 % (1-3 % measured with the turn prior; 24 % off without it).
  std::smatch m;
  ASSERT_TRUE(
      std::regex_search(meta, m, std::regex("\"rotation_u_px_per_s_per_radps\": (-?[0-9.e+-]+)")));
  const double measured = std::stod(m[1]);
  ASSERT_TRUE(std::regex_search(
      meta, m, std::regex("\"turn_response_u_px_per_s_per_radps\": (-?[0-9.e+-]+)")));
  const double predicted = std::stod(m[1]);
  EXPECT_GT(std::abs(measured), 5.0) << "the turn must show in the mean at 256 px";
  EXPECT_NEAR(predicted / measured, 1.0, 0.1) << predicted << " against " << measured;
  EXPECT_NE(meta.find("\"derotation_calibrated_fallback_ticks\": 0,"), std::string::npos);
}

// LK at 128 px, 110 deg and 120 Hz, where Table I with per-pixel de-rotation
// ended in a yaw limit cycle (psi' to 1.13 rad/s, `settling: limit_cycle`):
// each frame's turn is too small for the turn prior, and on the unfiltered,
// aliased rendered frames LK reads small turns several times off their field
// (tests/rendered_turn_test.cpp). With the 0.7 px prefilter it settles.
TEST(ClosedLoopDerotationTest, LucasKanadeAt128PxAnd120HzSettlesWithThePrefilter) {
  const testing::TempDir dir("closed_loop_presmooth");
  PluginLoader loader;
  RunConfig config = LoadRunConfig(
      SourceDir() / "configs" / "hover.yaml",
      {"run.duration_s=20", "run.plot=false", "run.output_dir=" + (dir / "run").string(),
       "run.loop_rate_hz=120", "sensor.resolution_px=128", "sensor.fov_deg=110",
       "flow.plugin=lucas_kanade", "flow.presmooth_sigma_px=0.7", "environment.wind=impulse",
       "environment.wind_peak_mps=3", "controller.derotation=per_pixel"},
      loader);
  Simulation simulation(std::move(config), loader);
  const RunResult r = simulation.Run();
  EXPECT_EQ(r.metrics.status, "completed") << r.metrics.status_message;
  EXPECT_EQ(r.metrics.settling, "converged");
  EXPECT_LT(r.metrics.max_abs_psidot_radps, 0.5);
  EXPECT_LT(r.metrics.max_abs_velocity_mps, 0.25);
}

/// metadata.json's calibration turn: the rate of flow v the renderer's turn
/// made (`rotation_v`, measured) and the one the flow plugin's own response
/// predicted over the same frames (`turn_response_v`).
std::pair<double, double> CalibrationTurnV(const fs::path& run) {
  const std::string meta = testing::ReadFile(run / "metadata.json");
  std::smatch m;
  const auto field = [&](const char* key) {
    EXPECT_TRUE(
        std::regex_search(meta, m, std::regex(std::string("\"") + key + "\": (-?[0-9.e+-]+)")))
        << key;
    return std::stod(m[1]);
  };
  return {field("rotation_v_px_per_s_per_radps"), field("turn_response_v_px_per_s_per_radps")};
}

// Image Interpolation at the same corner, in the step gust at 60 Hz, where
// Table I with per-pixel de-rotation lost it (docs/sweep.md): one global solve
// cannot follow a turn that moves a 256 px, 110 deg image's edge by pixels, so
// it reads the turn far from its own linear response and per-pixel
// de-rotation subtracts the wrong flow. With the gyro's turn as its prior
// (`flow.turn_prior: true`) it reads the calibration turn as predicted and
// holds hover.
TEST(ClosedLoopDerotationTest, ImageInterpolationAt256PxAnd110DegHoldsHoverWithTheTurnPrior) {
  const testing::TempDir dir("closed_loop_ii_turn_prior");
  const std::vector<std::string> common = {"run.plot=false",
                                           "run.loop_rate_hz=60",
                                           "sensor.resolution_px=256",
                                           "sensor.fov_deg=110",
                                           "flow.plugin=image_interpolation",
                                           "environment.wind=step",
                                           "environment.wind_peak_mps=3",
                                           "controller.derotation=per_pixel"};
  const auto run = [&](const std::string& name, double duration_s, bool prior) {
    std::vector<std::string> set = common;
    set.push_back("run.duration_s=" + std::to_string(duration_s));
    set.push_back("run.output_dir=" + (dir / name).string());
    set.push_back(std::string("flow.turn_prior=") + (prior ? "true" : "false"));
    PluginLoader loader;
    Simulation simulation(LoadRunConfig(SourceDir() / "configs" / "hover.yaml", set, loader),
                          loader);
    return simulation.Run();
  };
  // Without the prior (the paper's algorithm): only the calibration, which
  // shows the misreading.
  run("cold", 0.05, false);
  const auto [cold_measured, cold_predicted] = CalibrationTurnV(dir / "cold");
  EXPECT_GT(std::abs(cold_predicted / cold_measured - 1.0), 0.5)
      << cold_predicted << " against " << cold_measured;

  const RunResult r = run("primed", 20, true);
  EXPECT_EQ(r.metrics.status, "completed") << r.metrics.status_message;
  EXPECT_LT(r.metrics.max_abs_velocity_mps, 0.5);
  EXPECT_TRUE(std::isfinite(r.metrics.convergence_time_s));
  EXPECT_LT(r.metrics.max_abs_psidot_radps, 1.0);
  const auto [measured, predicted] = CalibrationTurnV(dir / "primed");
  EXPECT_GT(std::abs(measured), 5.0) << "the turn must show in the mean at 256 px";
  EXPECT_NEAR(predicted / measured, 1.0, 0.1) << predicted << " against " << measured;
}

INSTANTIATE_TEST_SUITE_P(
    Flows, ClosedLoopTest,
    ::testing::Values(Case{"lucas_kanade", "impulse"}, Case{"lucas_kanade", "step"},
                      Case{"image_interpolation", "impulse"}, Case{"image_interpolation", "step"}),
    [](const ::testing::TestParamInfo<Case>& p) { return p.param.flow + "_" + p.param.wind; });

// The sensor's response before its ADC (virtual_firefly keep_response, flow
// input: response). Keeping it changes nothing unless the flow reads it: the
// run's file is the plain run's, byte for byte. Read, it moves the flow by
// what the ADC rounds (a fraction of the flow's own spread) and the loop
// still holds the gust.
TEST(ClosedLoopResponseTest, KeptTheResponseMovesNothingReadItMovesOnlyTheFlow) {
  const testing::TempDir dir("closed_loop_response");
  auto run = [&](const std::string& name, std::vector<std::string> set) {
    for (const char* s : {"run.duration_s=3", "run.plot=false", "sensor.resolution_px=32",
                          "sensor.supersample=2", "flow.plugin=image_interpolation"}) {
      set.emplace_back(s);
    }
    set.push_back("run.output_dir=" + (dir / name).string());
    PluginLoader loader;
    Simulation simulation(LoadRunConfig(SourceDir() / "configs" / "hover.yaml", set, loader),
                          loader);
    const RunResult r = simulation.Run();
    EXPECT_EQ(r.metrics.status, "completed") << name << ": " << r.metrics.status_message;
    return testing::ReadFile(dir / name / "timeseries.csv");
  };
  const std::string plain = run("plain", {});
  EXPECT_EQ(run("kept", {"sensor.keep_response=true"}), plain);
  run("read", {"sensor.keep_response=true", "flow.input=response"});
  const auto eight_bit = testing::ReadCsvColumns(dir / "plain" / "timeseries.csv");
  const auto response = testing::ReadCsvColumns(dir / "read" / "timeseries.csv");
  const std::vector<double>& a = eight_bit.at("flow_x_px_per_s");
  const std::vector<double>& b = response.at("flow_x_px_per_s");
  ASSERT_EQ(a.size(), b.size());
  double differ = 0, spread = 0, mean = 0;
  for (double v : a) mean += v / a.size();
  for (std::size_t i = 0; i < a.size(); ++i) {
    differ = std::max(differ, std::abs(a[i] - b[i]));
    spread = std::max(spread, std::abs(a[i] - mean));
  }
  EXPECT_GT(differ, 0.0);  // the response was read
  EXPECT_LT(differ, spread);
}

TEST(ClosedLoopResponseTest, ReadingAResponseTheSensorDoesNotKeepFailsNamingTheKey) {
  const testing::TempDir dir("closed_loop_response_missing");
  PluginLoader loader;
  Simulation simulation(
      LoadRunConfig(
          SourceDir() / "configs" / "hover.yaml",
          {"run.duration_s=1", "run.plot=false", "run.output_dir=" + (dir / "run").string(),
           "sensor.resolution_px=32", "flow.plugin=image_interpolation", "flow.input=response"},
          loader),
      loader);
  try {
    (void)simulation.Run();
    ADD_FAILURE() << "the run should have failed";
  } catch (const std::exception& e) {
    EXPECT_THAT(e.what(), ::testing::HasSubstr("keep_response: true"));
  }
}

TEST(ClosedLoopResponseTest, AFlowThatCannotReadTheResponseIsAConfigError) {
  for (const char* refused : {"flow.plugin=lucas_kanade_opencv", "flow.dense_field=true"}) {
    PluginLoader loader;
    try {
      RunConfig config = LoadRunConfig(
          SourceDir() / "configs" / "hover.yaml",
          {"run.plot=false", "sensor.keep_response=true", "flow.input=response", refused}, loader);
      Simulation simulation(std::move(config), loader);
      ADD_FAILURE() << refused << ": expected a configuration error";
    } catch (const std::exception& e) {
      EXPECT_THAT(e.what(), ::testing::HasSubstr("input")) << refused;
      EXPECT_THAT(e.what(), ::testing::HasSubstr("expected image")) << refused;
    }
  }
}

}  // namespace
}  // namespace beeloop
