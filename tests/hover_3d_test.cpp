// configs/hover_3d.yaml end to end (the 6-DOF body under the 6-DOF hover law through a 3-D
// gust and Dryden turbulence), and the controllers refusing the body they were not designed for.
#include <fmt/format.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <numbers>
#include <string>
#include <utility>
#include <vector>

#include "beeloop/core/geometry.hpp"
#include "beeloop/testing/files.hpp"
#include "beeloop/testing/run_command.hpp"
#include "beeloop/testing/temp_dir.hpp"

namespace {

using ::testing::AllOf;
using ::testing::HasSubstr;

class Hover3dTest : public ::testing::Test {
 protected:
  beeloop::testing::CommandResult Run(const std::string& args) {
    return beeloop::testing::RunCommand(BEELOOP_CLI, args,
                                        beeloop::testing::Capture::kStdoutAndStderr);
  }
  const beeloop::testing::TempDir dir_{"hover_3d"};
};

/// What a flow-flown run's filter made of the truth: the RMS and largest
/// velocity error (per axis, world), and the largest position error.
struct EstimateErrors {
  double velocity_rms_mps = 0, velocity_max_mps = 0, position_max_m = 0, peak_speed_mps = 0;
  double updates = 0;
};

EstimateErrors ErrorsOf(const std::filesystem::path& run) {
  const auto s = beeloop::testing::ReadCsvColumns(run / "timeseries.csv");
  EstimateErrors e;
  double square = 0;
  const std::size_t n = s.at("t_s").size();
  for (const char* axis : {"X", "Y", "Z"}) {
    const auto& v = s.at(fmt::format("{}dot_mps", axis));
    const auto& ev = s.at(fmt::format("controller_est_{}dot_mps", axis));
    const auto& p = s.at(fmt::format("{}_m", axis));
    const auto& ep = s.at(fmt::format("controller_est_{}_m", axis));
    for (std::size_t i = 0; i < n; ++i) {
      square += (ev[i] - v[i]) * (ev[i] - v[i]);
      e.velocity_max_mps = std::max(e.velocity_max_mps, std::abs(ev[i] - v[i]));
      e.position_max_m = std::max(e.position_max_m, std::abs(ep[i] - p[i]));
    }
  }
  for (std::size_t i = 0; i < n; ++i) {
    e.peak_speed_mps =
        std::max(e.peak_speed_mps, std::hypot(s.at("Xdot_mps")[i], s.at("Ydot_mps")[i]));
  }
  e.velocity_rms_mps = std::sqrt(square / (3.0 * n));
  e.updates = s.at("controller_flow_updates").back();
  return e;
}

// The 6-DOF hover flown on the flow (configs/hover_3d_flow.yaml: a ventral
// sensor's fitted translation over the ground, a MEMS gyro, the Kalman
// filter) rides out the 3-D gust and the turbulence as the true state's law
// does: the filter's velocity stays within 0.1 m/s RMS of the truth and its
// position within 0.15 m (0.25 m with the accelerometer), each tick after the first takes a
// measurement, and the peak horizontal speed is within 10 % of the true-state run's. A frontal
// second sensor adds its measurement to each tick; the accelerometer of
// imu: mems_imu lowers the filter's error.
TEST_F(Hover3dTest, FlownOnTheFlowTheHoverIsHeldThroughTheGustAndTheTurbulence) {
  const auto truth = dir_.path() / "truth";
  ASSERT_EQ(
      Run(fmt::format("run configs/hover_3d.yaml -q --set run.plot=false -o '{}'", truth.string()))
          .exit_code,
      0);
  const auto s = beeloop::testing::ReadCsvColumns(truth / "timeseries.csv");
  double true_peak = 0;
  for (std::size_t i = 0; i < s.at("t_s").size(); ++i) {
    true_peak = std::max(true_peak, std::hypot(s.at("Xdot_mps")[i], s.at("Ydot_mps")[i]));
  }
  std::map<std::string, EstimateErrors> errors;
  struct Case {
    std::string config;
    double sensors, position_bound_m;
  };
  for (const auto& [config, sensors, position_bound_m] :
       {Case{"hover_3d_flow", 1, 0.15}, Case{"hover_3d_flow_two", 2, 0.15},
        Case{"hover_3d_flow_imu", 1, 0.25}}) {
    SCOPED_TRACE(config);
    const auto run = dir_.path() / config;
    const auto r = Run(
        fmt::format("run configs/{}.yaml -q --set run.plot=false -o '{}'", config, run.string()));
    ASSERT_EQ(r.exit_code, 0) << r.output;
    EXPECT_THAT(beeloop::testing::ReadFile(run / "metrics.json"),
                HasSubstr("\"status\": \"completed\""));
    const EstimateErrors e = ErrorsOf(run);
    std::printf(
        "%s: velocity error %.4f m/s RMS (max %.3f), position error max %.3f m, peak "
        "speed %.3f m/s (true state %.3f)\n",
        config.c_str(), e.velocity_rms_mps, e.velocity_max_mps, e.position_max_m, e.peak_speed_mps,
        true_peak);
    EXPECT_LT(e.velocity_rms_mps, 0.1);
    EXPECT_LT(e.position_max_m, position_bound_m);
    EXPECT_EQ(e.updates, sensors * 3999);
    EXPECT_NEAR(e.peak_speed_mps, true_peak, 0.1 * true_peak);
    errors[config] = e;
  }
  // The accelerometer reads the wind's push, which the thrust model leaves
  // to the filter's noise: the velocity error falls by more than a third
  // (0.045 to 0.018 m/s RMS, its largest 0.65 to 0.11 m/s, measured). Its
  // position drifts further (0.19 m against 0.11): trusting the prediction
  // more, the filter keeps more of what the attitude's error tilts into it.
  EXPECT_LT(errors["hover_3d_flow_imu"].velocity_rms_mps,
            0.6 * errors["hover_3d_flow"].velocity_rms_mps);
}

/// The least-squares gain of a sensor's fitted translation over depth against
/// the truth (the body's world velocity in the sensor's axes over its height,
/// averaged over each frame pair), per sensor axis: 1 reads it right.
std::array<double, 3> TranslationGains(const std::filesystem::path& run, double mount_pitch_deg) {
  const auto s = beeloop::testing::ReadCsvColumns(run / "timeseries.csv");
  const beeloop::Quaternion mount =
      beeloop::Quaternion::FromRollPitchYaw(0, mount_pitch_deg * std::numbers::pi / 180, 0);
  const std::size_t n = s.at("t_s").size();
  std::vector<std::array<double, 3>> truth(n);
  for (std::size_t i = 0; i < n; ++i) {
    const beeloop::Quaternion body{s.at("q_w")[i], s.at("q_x")[i], s.at("q_y")[i], s.at("q_z")[i]};
    const beeloop::Vec3 v{s.at("Xdot_mps")[i], s.at("Ydot_mps")[i], s.at("Zdot_mps")[i]};
    const beeloop::Vec3 t = (1 / s.at("Z_m")[i]) * (body * mount).Conjugate().Rotate(v);
    truth[i] = {t.x, t.y, t.z};
  }
  std::array<double, 3> gains{};
  for (int a = 0; a < 3; ++a) {
    const auto& measured = s.at(fmt::format("flow_translation_{}_per_s", "xyz"[a]));
    double tm = 0, tt = 0;
    for (std::size_t i = 1; i < n; ++i) {
      if (!std::isfinite(measured[i]) || s.at("t_s")[i] < 0.5) continue;
      const double t = 0.5 * (truth[i][a] + truth[i - 1][a]);
      tm += t * measured[i];
      tt += t * t;
    }
    gains[a] = tm / tt;
  }
  return gains;
}

// A sensor pitched 45 deg down sees the ground at a depth that changes
// across its image. `rate_fit_plane: ground` places the fit's plane from each
// frame's attitude, so the translation it fits is the velocity over the height
// on every axis (gains 0.99, 1.05, 1.16 measured through the gust); the fixed
// plane facing the sensor misplaces it (0.82, 0.62, 0.80).
TEST_F(Hover3dTest, TheGroundPlaneReadsATiltedSensorsTranslationOverTheHeight) {
  std::map<std::string, std::array<double, 3>> gains;
  for (const char* plane : {"ground", "normal"}) {
    const auto run = dir_.path() / plane;
    const auto r =
        Run(fmt::format("run configs/hover_3d.yaml -q --set run.plot=false --set run.duration_s=10 "
                        "--set 'sensor.mount_rpy_deg=[0, -45, 0]' --set flow.rate_fit=translation "
                        "--set flow.presmooth_sigma_px=1 --set flow.rate_fit_plane={} -o '{}'",
                        plane, run.string()));
    ASSERT_EQ(r.exit_code, 0) << r.output;
    gains[plane] = TranslationGains(run, -45);
    std::printf("rate_fit_plane %s: translation gains %.3f %.3f %.3f\n", plane, gains[plane][0],
                gains[plane][1], gains[plane][2]);
  }
  for (int a = 0; a < 3; ++a) {
    EXPECT_NEAR(gains["ground"][a], 1.0, 0.25) << "axis " << a;
  }
  EXPECT_LT(gains["normal"][1], 0.75);
}

// The accelerometer is the only difference between mems_imu and mems_gyro:
// told to predict with the thrust, the filter flies the gyro's run byte for
// byte; told to use an accelerometer the imu slot lacks, the run fails
// naming the plugin that has one.
TEST_F(Hover3dTest, TheAccelerometerIsAllThatMemsImuAdds) {
  const auto gyro = dir_.path() / "gyro", thrust = dir_.path() / "thrust";
  const std::string shorter = "--set run.plot=false --set run.duration_s=4";
  ASSERT_EQ(Run(fmt::format("run configs/hover_3d_flow.yaml -q {} -o '{}'", shorter, gyro.string()))
                .exit_code,
            0);
  ASSERT_EQ(Run(fmt::format("run configs/hover_3d_flow_imu.yaml -q {} --set "
                            "controller.estimator_prediction=thrust -o '{}'",
                            shorter, thrust.string()))
                .exit_code,
            0);
  EXPECT_EQ(beeloop::testing::ReadFile(gyro / "timeseries.csv"),
            beeloop::testing::ReadFile(thrust / "timeseries.csv"));
  const auto r = Run(fmt::format(
      "run configs/hover_3d_flow.yaml -q {} --set controller.estimator_prediction=accelerometer "
      "-o '{}'",
      shorter, (dir_.path() / "refused").string()));
  EXPECT_NE(r.exit_code, 0);
  EXPECT_THAT(r.output, AllOf(HasSubstr("estimator_prediction: accelerometer"),
                              HasSubstr("imu: mems_imu has one")));
}

TEST_F(Hover3dTest, TheGustAndTheTurbulenceAreRiddenOutAndHoverIsHeld) {
  const auto run = dir_.path() / "run";
  const auto r = Run(fmt::format("run configs/hover_3d.yaml -q -o '{}'", run.string()));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const auto s = beeloop::testing::ReadCsvColumns(run / "timeseries.csv");
  const auto& t = s.at("t_s");
  ASSERT_EQ(t.size(), 4000U);
  double worst_norm = 0, peak_speed = 0, peak_wind_y = 0, peak_roll = 0;
  for (std::size_t i = 0; i < t.size(); ++i) {
    const double norm =
        std::sqrt(s.at("q_w")[i] * s.at("q_w")[i] + s.at("q_x")[i] * s.at("q_x")[i] +
                  s.at("q_y")[i] * s.at("q_y")[i] + s.at("q_z")[i] * s.at("q_z")[i]);
    worst_norm = std::max(worst_norm, std::abs(norm - 1));
    peak_speed = std::max(peak_speed, std::hypot(s.at("Xdot_mps")[i], s.at("Ydot_mps")[i]));
    peak_wind_y = std::max(peak_wind_y, std::abs(s.at("wind_Y_mps")[i]));
    peak_roll = std::max(peak_roll, std::abs(s.at("roll_rad")[i]));
  }
  EXPECT_LT(worst_norm, 1e-12);
  // The gust from azimuth 45 deg blows as much along Y as along X, and the body is pushed,
  // rolls and pitches to fight it: the run is 3-D, not the planar one in disguise.
  EXPECT_GT(peak_wind_y, 1.5);
  EXPECT_GT(peak_speed, 0.5);
  EXPECT_GT(peak_roll, 0.01);
  // 14 s after the turbulence ends the body is back at its start, at rest.
  const std::size_t last = t.size() - 1;
  EXPECT_LT(std::abs(s.at("X_m")[last]), 1e-3);
  EXPECT_LT(std::abs(s.at("Y_m")[last]), 1e-3);
  EXPECT_LT(std::abs(s.at("Z_m")[last] - 0.5), 1e-3);
  EXPECT_LT(std::hypot(s.at("Xdot_mps")[last], s.at("Ydot_mps")[last]), 1e-3);
  // The 3-D figure (top and side views, attitude, commands) was drawn from these columns.
  ASSERT_TRUE(std::filesystem::exists(run / "plot.png"));
  EXPECT_GT(std::filesystem::file_size(run / "plot.png"), 50000U);
  const std::string metrics = beeloop::testing::ReadFile(run / "metrics.json");
  EXPECT_THAT(metrics, AllOf(HasSubstr("\"status\": \"completed\""),
                             HasSubstr("\"settling\": \"converged\"")));
  // The 3-D metrics, recomputed here from the series: the gust blows along azimuth 45 deg.
  double along = 0, across = 0;
  const double d = std::sqrt(0.5);
  for (std::size_t i = 0; i < t.size(); ++i) {
    const double vx = s.at("Xdot_mps")[i], vy = s.at("Ydot_mps")[i];
    along = std::max(along, std::abs(d * vx + d * vy));
    across = std::max(across, std::abs(-d * vx + d * vy));
  }
  const auto number = [&](const std::string& key) {
    const auto at = metrics.find("\"" + key + "\": ");
    EXPECT_NE(at, std::string::npos) << key;
    return std::stod(metrics.substr(at + key.size() + 4));
  };
  // The series is written with 17 digits; the direction the run found is the strongest
  // wind's, within the turbulence's few degrees of 45.
  EXPECT_NEAR(number("max_abs_velocity_along_gust_mps"), along, 0.02 * along);
  EXPECT_NEAR(number("max_abs_velocity_across_gust_mps"), across, 0.2 * along);
  EXPECT_GT(number("max_abs_velocity_along_gust_mps"),
            3 * number("max_abs_velocity_across_gust_mps"));
  EXPECT_EQ(number("torque_x_limit_fraction"), 0);
  EXPECT_GT(number("convergence_time_horizontal_s"), 3.0);
}

TEST_F(Hover3dTest, EachControllerRefusesTheBodyItWasNotDesignedFor) {
  auto r = Run("validate configs/hover_3d.yaml --set controller.plugin=hover_controller");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_THAT(r.output, AllOf(HasSubstr("hover_controller"), HasSubstr("rigid_body"),
                              HasSubstr("6-DOF"), HasSubstr("use controller.plugin: rigid_hover")));
  const auto planar = dir_.path() / "planar_rigid_hover.yaml";
  beeloop::testing::WriteFile(planar,
                              "environment: {plugin: meadow}\n"
                              "sensor: {plugin: virtual_firefly}\n"
                              "flow: {plugin: lucas_kanade}\n"
                              "controller: {plugin: rigid_hover}\n"
                              "plant: {plugin: planar_body}\n");
  r = Run(fmt::format("validate '{}'", planar.string()));
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_THAT(r.output, AllOf(HasSubstr("planar_body"), HasSubstr("planar"),
                              HasSubstr("use controller.plugin: hover_controller")));
  EXPECT_EQ(Run("validate configs/hover_3d.yaml").exit_code, 0);
}

TEST_F(Hover3dTest, APlanarRunKeepsExactlyThePlanarColumns) {
  const auto run = dir_.path() / "planar";
  const auto r =
      Run(fmt::format("run configs/hover.yaml -q -o '{}' --set run.duration_s=0.1", run.string()));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const std::string header = beeloop::testing::ReadFile(run / "timeseries.csv").substr(0, 400);
  EXPECT_THAT(header, HasSubstr("wind_X_mps,wind_Z_mps\n"));
  EXPECT_THAT(header, ::testing::Not(HasSubstr("q_w")));
}

}  // namespace
