// The metrics beyond max |X'| and convergence time (docs/recording.md,
// metrics.json): saturation, attitude, what is left after convergence, and
// whether a run ended oscillating. Checked on a run built to saturate (the
// LQR design with its default, too stiff, torque weight at 60 Hz) against the
// run's own time series, and the closed-loop conditioning against numpy.

#include <fmt/format.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <vector>

#include "beeloop/testing/files.hpp"
#include "beeloop/testing/run_command.hpp"
#include "beeloop/testing/temp_dir.hpp"

namespace {

namespace fs = std::filesystem;
using beeloop::testing::CommandResult;
using beeloop::testing::ReadFile;
using ::testing::HasSubstr;

/// The number after `"key": ` in a JSON text (NaN for null).
double Number(const std::string& json, const std::string& key) {
  const auto at = json.find("\"" + key + "\": ");
  if (at == std::string::npos) return std::nan("missing");
  const std::string rest = json.substr(at + key.size() + 4);
  return rest.rfind("null", 0) == 0 ? std::nan("") : std::stod(rest);
}

class MetricsTest : public ::testing::Test {
 protected:
  CommandResult Run(const fs::path& out, const std::string& args) {
    return beeloop::testing::RunCommand(
        BEELOOP_CLI,
        fmt::format("run configs/hover_lqr_step.yaml --set run.plot=false -q -o '{}' {}",
                    out.string(), args));
  }
  const beeloop::testing::TempDir dir_{"metrics"};
};

TEST_F(MetricsTest, ARunThatSaturatesSaysSoAndTheFiguresMatchItsTimeSeries) {
  // A torque weight five times below Bryson's default, 1 / (0.22 uN m)^2: the
  // attitude loop is far too fast for 60 Hz and chatters between the torque
  // limits (docs/control.md; Bryson's own default chatters too when the flow
  // misreads turns, and does not with LK's turn prior, beeloop 0.3.0 and later).
  const fs::path out = dir_.path() / "chatter";
  ASSERT_EQ(Run(out, "--set 'controller.lqr_r_diag=[665031,2e13]'").exit_code, 0);
  const std::string metrics = ReadFile(out / "metrics.json");
  const auto series = beeloop::testing::ReadCsvColumns(out / "timeseries.csv");
  const auto& t = series.at("t_s");
  const auto& torque = series.at("cmd_torque_Nm");
  const auto& thrust = series.at("cmd_thrust_N");
  const double torque_max = 1e-6;  // hover_controller's torque_max_Nm default
  const std::string meta = ReadFile(out / "metadata.json");
  // One value: a plain number in metadata.json.
  const auto list_at = meta.find("\"thrust_max_N\": ");
  ASSERT_NE(list_at, std::string::npos);
  const double thrust_max = std::stod(meta.substr(list_at + 16));

  double at_limit = 0, thrust_at_limit = 0, psi = 0, psidot = 0, xdot = 0, xdot_est = 0;
  for (std::size_t i = 0; i < t.size(); ++i) {
    at_limit += std::abs(torque[i]) >= torque_max ? 1 : 0;
    thrust_at_limit += thrust[i] <= 0 || thrust[i] >= thrust_max ? 1 : 0;
    psi = std::max(psi, std::abs(series.at("psi_rad")[i]));
    psidot = std::max(psidot, std::abs(series.at("psidot_radps")[i]));
    xdot = std::max(xdot, std::abs(series.at("Xdot_mps")[i]));
    xdot_est = std::max(xdot_est, std::abs(series.at("est_Xdot_mps")[i]));
  }
  // The paper's metric is the true velocity's; the estimate's has its own.
  EXPECT_DOUBLE_EQ(Number(metrics, "max_abs_velocity_mps"), xdot);
  EXPECT_DOUBLE_EQ(Number(metrics, "max_abs_velocity_estimate_mps"), xdot_est);
  EXPECT_NE(xdot, xdot_est);
  EXPECT_DOUBLE_EQ(Number(metrics, "torque_limit_fraction"), at_limit / t.size());
  EXPECT_GT(Number(metrics, "torque_limit_fraction"), 0.5);
  EXPECT_DOUBLE_EQ(Number(metrics, "thrust_limit_fraction"), thrust_at_limit / t.size());
  EXPECT_DOUBLE_EQ(Number(metrics, "max_abs_psi_rad"), psi);
  EXPECT_DOUBLE_EQ(Number(metrics, "max_abs_psidot_radps"), psidot);
  EXPECT_GT(psidot, 5.0);
  // X' converges while the attitude chatters: completed, but a limit cycle.
  EXPECT_THAT(metrics, HasSubstr("\"status\": \"completed\""));
  EXPECT_THAT(metrics, HasSubstr("\"settling\": \"limit_cycle\""));
  const double converged_at = Number(metrics, "convergence_time_s");
  ASSERT_FALSE(std::isnan(converged_at));
  double sum = 0, n = 0;
  for (std::size_t i = 0; i < t.size(); ++i) {
    if (t[i] < converged_at) continue;
    sum += series.at("Xdot_mps")[i] * series.at("Xdot_mps")[i];
    ++n;
  }
  EXPECT_NEAR(Number(metrics, "rms_velocity_after_convergence_mps"), std::sqrt(sum / n), 1e-15);
}

// Thrust allowed only 2 % above the weight: holding height against the step
// gust's tilt needs more, so the thrust sits at its limit for part of the
// run, and thrust_limit_fraction is the share of rows at it.
TEST_F(MetricsTest, ARunBuiltToSaturateItsThrustCountsTheTicksAtTheLimit) {
  const fs::path out = dir_.path() / "thrust";
  const CommandResult r = Run(out,
                              "--set controller.thrust_max_weight_multiple=1.02 "
                              "--set run.duration_s=10");
  ASSERT_NE(r.exit_code, 2) << r.output;  // it may fall: the figures are what counts
  const std::string metrics = ReadFile(out / "metrics.json");
  const auto series = beeloop::testing::ReadCsvColumns(out / "timeseries.csv");
  const std::string meta = ReadFile(out / "metadata.json");
  const auto at = meta.find("\"thrust_max_N\": ");
  ASSERT_NE(at, std::string::npos);
  const double thrust_max = std::stod(meta.substr(at + 16));
  const auto& thrust = series.at("cmd_thrust_N");
  double at_limit = 0;
  for (double f : thrust) at_limit += f <= 0 || f >= thrust_max ? 1 : 0;
  EXPECT_GT(at_limit, 0) << "the run was built to saturate";
  EXPECT_DOUBLE_EQ(Number(metrics, "thrust_limit_fraction"), at_limit / thrust.size());
}

TEST_F(MetricsTest, TheShippedWeightsNeitherSaturateNorOscillate) {
  const fs::path out = dir_.path() / "shipped";
  ASSERT_EQ(Run(out, "").exit_code, 0);
  const std::string metrics = ReadFile(out / "metrics.json");
  EXPECT_EQ(Number(metrics, "torque_limit_fraction"), 0);
  EXPECT_EQ(Number(metrics, "thrust_limit_fraction"), 0);
  EXPECT_LT(Number(metrics, "max_abs_psidot_radps"), 0.5);
  EXPECT_THAT(metrics, HasSubstr("\"settling\": \"converged\""));
}

TEST_F(MetricsTest, MetadataRecordsTheWeightsAndTheConditioningNumpyFindsToo) {
  const fs::path out = dir_.path() / "meta";
  ASSERT_EQ(Run(out, "--set run.duration_s=0.1").exit_code, 0);
  // numpy (LAPACK) recomputes the eigenvector condition number of A - B K
  // from the A, B and K written beside it, and reads Q and R back.
  const std::string script = fmt::format(
      "import json, numpy as np; c = json.load(open('{}'))['components']['controller']['details']; "
      "A, B, K = (np.array(c[k]) for k in 'ABK'); "
      "w, V = np.linalg.eig(A - B @ K); "
      "print(np.linalg.cond(V) / c['eigenvector_condition']); "
      "print(c['design'], np.array(c['Q']).shape, np.array(c['R']).diagonal()[1])",
      (out / "metadata.json").string());
  // Debian's interpreter, which has python3-numpy (as the CLI picks it; a
  // pyenv shim first on PATH may lack it).
  const fs::path python = fs::exists("/usr/bin/python3") ? "/usr/bin/python3" : "python3";
  const CommandResult r = beeloop::testing::RunCommand(python, "-c \"" + script + "\"");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  std::istringstream lines(r.output);
  double ratio = 0;
  lines >> ratio;
  EXPECT_NEAR(ratio, 1.0, 1e-6);
  std::string rest;
  std::getline(lines >> std::ws, rest);
  EXPECT_EQ(rest, "lqr (6, 6) 2500000000000000");
}

TEST_F(MetricsTest, SweepMediansArePerPanelWithHingesAndCounts) {
  // Seven points: a panel with five (one failed, one never converged) and
  // one with two, whose figures are worked out by hand below.
  const fs::path csv = dir_.path() / "summary.csv";
  std::ofstream(csv) << "point,flow.plugin,sensor.resolution_px,status,max_abs_velocity_mps,"
                        "convergence_time_s\n"
                        "p0,lk,32,completed,0.1,4\n"
                        "p1,lk,32,completed,0.3,nan\n"
                        "p2,lk,32,completed,0.2,3\n"
                        "p3,lk,32,completed,0.4,5\n"
                        "p4,lk,32,hit_ground,9,nan\n"
                        "p5,ii,32,completed,0.5,2\n"
                        "p6,ii,32,completed,0.7,6\n";
  const CommandResult r = beeloop::testing::RunCommand(
      "python3", fmt::format("core/python/beeloop_sweep_medians.py '{}' --panels flow.plugin "
                             "--by sensor.resolution_px",
                             csv.string()));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  // lk: max |X'| of 0.1 0.2 0.3 0.4 -> median 0.25, hinges 0.15 and 0.35.
  EXPECT_THAT(r.output, HasSubstr("| lk | 0.250 [0.150, 0.350] (4); 1 not completed |"));
  // lk: converged times 3 4 5 -> median 4, hinges (of 3 4 and 4 5) 3.5 and 4.5.
  EXPECT_THAT(r.output,
              HasSubstr("| lk | 4.00 [3.50, 4.50] (3); 1 not completed, 1 never converged |"));
  EXPECT_THAT(r.output, HasSubstr("| ii | 0.600 [0.500, 0.700] (2) |"));
  const CommandResult bad = beeloop::testing::RunCommand(
      "python3",
      fmt::format("core/python/beeloop_sweep_medians.py '{}' --panels nope --by x", csv.string()));
  EXPECT_EQ(bad.exit_code, 2) << bad.output;
}

}  // namespace
