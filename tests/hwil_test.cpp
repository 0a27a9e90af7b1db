// Hardware in the loop on the emulated bench, driven from the command line as
// a researcher drives it: render -> stimulus display -> emulated chip ->
// firmware core -> pty -> driver -> flow -> control, in real time.

#include <fmt/format.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <map>
#include <numeric>
#include <regex>
#include <sstream>
#include <thread>

#include "beeloop/testing/files.hpp"
#include "beeloop/testing/run_command.hpp"
#include "beeloop/testing/temp_dir.hpp"

namespace {

namespace fs = std::filesystem;
using beeloop::testing::CommandResult;
using beeloop::testing::JsonNumber;
using beeloop::testing::ReadFile;
using ::testing::HasSubstr;
using ::testing::Not;

/// A CSV file as columns of text cells (the numbers as written).
struct Table {
  std::vector<std::string> header;
  std::vector<std::vector<std::string>> rows;
  [[nodiscard]] int Column(const std::string& name) const {
    for (std::size_t i = 0; i < header.size(); ++i) {
      if (header[i] == name) return static_cast<int>(i);
    }
    return -1;
  }
  [[nodiscard]] std::vector<double> Numbers(const std::string& name) const {
    const int c = Column(name);
    std::vector<double> out;
    if (c < 0) return out;
    for (const auto& r : rows) out.push_back(std::stod(r[c]));
    return out;
  }
};

Table ReadCsv(const fs::path& path) {
  Table t;
  std::istringstream in(ReadFile(path));
  std::string line;
  auto split = [](const std::string& s) {
    std::vector<std::string> cells;
    std::stringstream ss(s);
    std::string cell;
    while (std::getline(ss, cell, ',')) cells.push_back(cell);
    return cells;
  };
  if (std::getline(in, line)) t.header = split(line);
  while (std::getline(in, line)) t.rows.push_back(split(line));
  return t;
}

class HwilTest : public ::testing::Test {
 protected:
  CommandResult Beeloop(const std::string& args) {
    return beeloop::testing::RunCommand(BEELOOP_CLI, args);
  }
  /// `beeloop run CONFIG -o DIR args` with the plot off.
  CommandResult RunTo(const std::string& config, const fs::path& dir, const std::string& args) {
    return Beeloop(
        fmt::format("run {} -o '{}' --set run.plot=false -q {}", config, dir.string(), args));
  }
  const beeloop::testing::TempDir dir_{"hwil"};
};

TEST_F(HwilTest, TheEmulatedBenchHoldsHoverInRealTime) {
  const fs::path out = dir_.path() / "bench";
  const CommandResult r = RunTo("configs/hover_hwil_emulated.yaml", out, "--set run.duration_s=5");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const std::string meta = ReadFile(out / "metadata.json");
  EXPECT_THAT(meta, HasSubstr("\"clock\": \"real_time\""));
  EXPECT_THAT(meta, HasSubstr("\"transport\": \"emulated\""));
  EXPECT_THAT(meta, HasSubstr("\"firmware\": \"0.3.0\""));
  // Paced to the wall clock (a check of pacing, not of speed): 500 ticks start 10 ms apart.
  EXPECT_GE(JsonNumber(meta, "wall_time_s"), 4.99);
  // A frame late on a loaded 2-core machine (CI runs two tests at once beside
  // the emulator's process) is lost and its tick holds the last flow, as on a
  // bench. How many is the machine's load, not the bench's, so the test holds
  // the accounting instead: every loss held, counted, and a row without a
  // fresh frame (below).
  const double lost = JsonNumber(meta, "frames_lost");
  EXPECT_EQ(JsonNumber(meta, "frames_held"), lost);
  EXPECT_THAT(ReadFile(out / "metrics.json"), HasSubstr("\"status\": \"completed\""));
  const Table t = ReadCsv(out / "timeseries.csv");
  ASSERT_EQ(t.rows.size(), 500u);
  for (double z : t.Numbers("Z_m")) EXPECT_NEAR(z, 0.5, 0.05);  // hover held through the gust
  // The sensor's own columns: fresh frames in order, exposures 10 ms apart on average.
  const std::vector<double> exposure = t.Numbers("sensor_exposure_s");
  const std::vector<double> index = t.Numbers("sensor_frame_index");
  const std::vector<double> fresh = t.Numbers("sensor_frame_fresh");
  const std::vector<double> latency = t.Numbers("sensor_capture_latency_s");
  ASSERT_EQ(exposure.size(), 500u);
  double fresh_count = 0, last_index = -1, first_exposure = std::nan(""), last_exposure = 0;
  double first_index = 0;
  for (std::size_t i = 0; i < fresh.size(); ++i) {
    if (fresh[i] != 1) continue;
    fresh_count += 1;
    EXPECT_GT(index[i], last_index);
    EXPECT_GT(latency[i], 0);
    if (std::isnan(first_exposure)) {
      first_exposure = exposure[i];
      first_index = index[i];
    }
    last_index = index[i];
    last_exposure = exposure[i];
  }
  EXPECT_EQ(fresh_count, 500 - lost);
  // Exposures on the run's axis advance with the board's frames. Their
  // spacing against the ticks' is FrameClock's to check, with its bounds
  // (protocol_faults_test); the mean spacing here would be the machine's
  // pacing, so only the order is held.
  EXPECT_GT(last_exposure, first_exposure);
  EXPECT_GT(last_index, first_index);
}

/// With the emulator's noise off and the loop period as the frame interval,
/// the whole hardware path gives the virtual sensor's run bit for bit.
TEST_F(HwilTest, WithNominalIntervalsTheBenchReproducesTheVirtualRunExactly) {
  const fs::path hw = dir_.path() / "hw", sim = dir_.path() / "sim";
  ASSERT_EQ(RunTo("configs/hover_hwil_emulated.yaml", hw,
                  "--set run.duration_s=3 --set sensor.frame_interval=nominal")
                .exit_code,
            0);
  ASSERT_EQ(RunTo("configs/hover.yaml", sim, "--set run.duration_s=3").exit_code, 0);
  const Table a = ReadCsv(hw / "timeseries.csv"), b = ReadCsv(sim / "timeseries.csv");
  ASSERT_EQ(a.rows.size(), b.rows.size());
  ASSERT_GT(a.header.size(), b.header.size());  // the sensor's columns come last
  for (std::size_t c = 0; c < b.header.size(); ++c) {
    ASSERT_EQ(a.header[c], b.header[c]);
    for (std::size_t i = 0; i < b.rows.size(); ++i) {
      ASSERT_EQ(a.rows[i][c], b.rows[i][c]) << b.header[c] << " at row " << i;
    }
  }
}

/// The same through a real display server: the render shown fullscreen in an
/// X window on Xvfb (scaled 7.5 times), the emulated chip reading the screen
/// back, still the virtual sensor's run bit for bit.
TEST_F(HwilTest, ThroughAnXServerTheBenchStillReproducesTheVirtualRun) {
  const fs::path hw = dir_.path() / "x11", sim = dir_.path() / "sim";
  const std::string script = fmt::format(
      "f=$(mktemp); Xvfb -displayfd 5 -screen 0 640x480x24 -nolisten tcp -noreset 5>$f "
      "2>/dev/null & x=$!; for i in $(seq 100); do [ -s $f ] && break; sleep 0.1; done; "
      "DISPLAY=:$(head -n 1 $f) '{}' run configs/hover_hwil_display.yaml -o '{}' -q "
      "--set run.plot=false --set run.duration_s=2 --set sensor.frame_interval=nominal; "
      "rc=$?; kill $x; wait $x; rm -f $f; exit $rc",
      BEELOOP_CLI, hw.string());
  if (std::system("command -v Xvfb >/dev/null") != 0) GTEST_SKIP() << "Xvfb not installed";
  ASSERT_EQ(std::system(script.c_str()), 0);  // /bin/sh runs it
  ASSERT_EQ(RunTo("configs/hover.yaml", sim, "--set run.duration_s=2").exit_code, 0);
  EXPECT_THAT(ReadFile(hw / "metadata.json"), HasSubstr("X11 display"));
  const Table a = ReadCsv(hw / "timeseries.csv"), b = ReadCsv(sim / "timeseries.csv");
  ASSERT_EQ(a.rows.size(), b.rows.size());
  for (std::size_t i = 0; i < b.rows.size(); ++i) {
    for (std::size_t c = 0; c < b.header.size(); ++c) {
      ASSERT_EQ(a.rows[i][c], b.rows[i][c]) << b.header[c] << " at row " << i;
    }
  }
}

/// With measured intervals the flow differs by the bench's timing jitter;
/// the calibration pans (open loop, the same images) bound it. One late or
/// early frame in a pan of n frames moves G by about 1/n, so the pans here
/// are 2 s (200 frames) and G must stay within 5 %: 0.05 % on an idle
/// machine, 2.5 % seen under sanitizers with the suite running beside it.
TEST_F(HwilTest, WithMeasuredIntervalsTheFlowGainStaysWithinFivePercent) {
  const fs::path hw = dir_.path() / "hw", sim = dir_.path() / "sim";
  const std::string pans = "--set run.duration_s=0.5 --set run.calibration_duration_s=2";
  ASSERT_EQ(RunTo("configs/hover_hwil_emulated.yaml", hw, pans).exit_code, 0);
  ASSERT_EQ(RunTo("configs/hover.yaml", sim, pans).exit_code, 0);
  const std::string a = ReadFile(hw / "metadata.json"), b = ReadFile(sim / "metadata.json");
  for (const char* key : {"lateral_px_per_s_per_mps", "vertical_px_per_s_per_mps"}) {
    const double measured = JsonNumber(a, key), nominal = JsonNumber(b, key);
    // The margin, from the configuration: the pan's gain is its whole
    // displacement over its whole measured time, so the clock's error enters
    // only at the pan's two ends, at most a frame interval (10 ms) each over
    // 2 s, 1 %; the chip's frames against the model's rendering add 1-3 %
    // (the prediction below). A frame lost at an end moves the end by one
    // interval, already counted.
    EXPECT_NEAR(measured / nominal, 1.0, 0.05) << key << ": " << measured << " vs " << nominal;
    // The bench's own prediction (the pans on the rendering, as luminance,
    // without the chip) agrees with the Firefly model's gain: 1-3 % here.
    const double predicted = JsonNumber(a, std::string("predicted_") + key);
    EXPECT_NEAR(predicted / nominal, 1.0, 0.05) << key << ": " << predicted << " vs " << nominal;
  }
  EXPECT_TRUE(std::isnan(JsonNumber(b, "predicted_lateral_px_per_s_per_mps")))
      << "a virtual sensor is the model: no prediction to check against";
}

// The calibration accepts no gain far from the model's: a chip that sees a
// uniform display measures a gain of 0, which is refused before the first
// tick, naming both gains and the band.
TEST_F(HwilTest, ACalibrationGainFarFromTheModelsIsRefused) {
  const fs::path out = dir_.path() / "uniform_pans";
  const std::string uniform =
      "--set run.duration_s=2 --set sensor.emulator.uniform_from_frame=1 "
      "--set sensor.emulator.uniform_frames=1000000 --set sensor.emulator.uniform_value=255 ";
  CommandResult r = RunTo("configs/hover_hwil_emulated.yaml", out, uniform);
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_THAT(r.output, HasSubstr("calibration pans: the lateral flow gain 0 px/s per m/s is "
                                  "outside the band around the model's predicted -17."));
  EXPECT_THAT(r.output, HasSubstr("run.flow_gain_band = 2"));
  EXPECT_THAT(r.output, HasSubstr("run failed before its first tick"));
  EXPECT_FALSE(fs::exists(out));
  // With the check off, only the controller's own check of a zero gain is left.
  r = RunTo("configs/hover_hwil_emulated.yaml", out, uniform + "--set run.flow_gain_band=0");
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_THAT(r.output, Not(HasSubstr("outside the band")));
  EXPECT_THAT(r.output, HasSubstr("flow gain must be finite and non-zero"));
  r = RunTo("configs/hover_hwil_emulated.yaml", out, "--set run.flow_gain_band=0.5");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_THAT(r.output, HasSubstr("expected 0 (no check) or a factor >= 1, found 0.5"));
}

TEST_F(HwilTest, LostFramesAreHeldOverAndCounted) {
  const fs::path out = dir_.path() / "lossy";
  // 2e-5 of a 64 x 64 frame's ~4.2 kB: about one frame in twelve is hit.
  const CommandResult r = RunTo("configs/hover_hwil_emulated.yaml", out,
                                "--set run.duration_s=3 --set sensor.emulator.bit_flip_rate=2e-5");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const std::string meta = ReadFile(out / "metadata.json");
  const double held = JsonNumber(meta, "frames_held");
  EXPECT_GT(held, 0);
  EXPECT_EQ(held, JsonNumber(meta, "frames_lost"));
  EXPECT_GT(JsonNumber(meta, "link_errors"), 0);
  const Table t = ReadCsv(out / "timeseries.csv");
  double stale_rows = 0;
  const std::vector<double> fresh = t.Numbers("sensor_frame_fresh");
  const std::vector<double> flow = t.Numbers("flow_x_px_per_s");
  for (std::size_t i = 1; i < fresh.size(); ++i) {
    if (fresh[i] == 0) {
      ++stale_rows;
      EXPECT_EQ(flow[i], flow[i - 1]) << "row " << i << ": the last flow is held";
    }
  }
  EXPECT_EQ(stale_rows, held);
}

// The chip as the second of two sensors (sensors:): its lost frames are the
// run's (metrics.json counts them), its flow is held over each, and the first,
// virtual sensor flies as it does alone.
TEST_F(HwilTest, TheChipAsASecondSensorHasItsLostFramesHeldAndCounted) {
  const fs::path out = dir_.path() / "second";
  const CommandResult r =
      RunTo("configs/hover_hwil_two_sensors.yaml", out,
            "--set run.duration_s=3 --set sensors.ventral.emulator.frame_loss_rate=0.1");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const std::string metrics = ReadFile(out / "metrics.json");
  const Table t = ReadCsv(out / "timeseries.csv");
  const std::vector<double> lost = t.Numbers("ventral_sensor_frames_lost");
  const std::vector<double> fresh = t.Numbers("ventral_sensor_frame_fresh");
  const std::vector<double> flow = t.Numbers("ventral_flow_x_px_per_s");
  EXPECT_GT(lost.back(), 0);
  EXPECT_EQ(JsonNumber(metrics, "frames_lost"), lost.back());
  double held = 0;
  for (std::size_t i = 0; i < fresh.size(); i += 2) {  // its frames: every other tick (50 Hz)
    if (fresh[i] == 0) {
      ++held;
      if (i > 0) {
        EXPECT_EQ(flow[i], flow[i - 1]) << "row " << i << ": its last flow is held";
      }
    }
  }
  EXPECT_EQ(held, lost.back());
  const CommandResult alone =
      RunTo("configs/hover.yaml", dir_.path() / "alone", "--set run.duration_s=3");
  ASSERT_EQ(alone.exit_code, 0) << alone.output;
  EXPECT_EQ(t.Numbers("X_m"), ReadCsv(dir_.path() / "alone" / "timeseries.csv").Numbers("X_m"));
}

TEST_F(HwilTest, FramesFromTheChipAreRecordedAndReplayedBitForBit) {
  // What run.record_frames is for: frames the chip delivered (lost ones
  // included) kept for developing flow offline. Replaying the bench run's own
  // plugins on them gives back its flow and commands exactly, with the
  // device's exposure times and the held flow of the lost frames.
  const fs::path out = dir_.path() / "recorded";
  ASSERT_EQ(RunTo("configs/hover_hwil_emulated.yaml", out,
                  "--set run.duration_s=2 --set run.record_frames=true "
                  "--set sensor.emulator.bit_flip_rate=2e-5")
                .exit_code,
            0);
  const CommandResult r = Beeloop(fmt::format("replay '{}' --controller", out.string()));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_THAT(r.output, HasSubstr("largest difference from the recorded flow 0 px/s"));
  EXPECT_THAT(r.output, HasSubstr("largest command difference: thrust 0 N, torque 0 N m"));
  const Table replay = ReadCsv(out / "replay-lucas_kanade" / "replay.csv");
  const std::vector<double> fresh = replay.Numbers("fresh");
  const double lost = static_cast<double>(std::count(fresh.begin(), fresh.end(), 0.0));
  EXPECT_GT(lost, 0);
  EXPECT_EQ(lost, JsonNumber(ReadFile(out / "metadata.json"), "frames_held"));
}

/// Uniform frames (a saturated chip) are delivered flagged blind, counted in
/// metrics.json and the sensor_blind column, and the estimate holds through
/// them instead of reading zero velocity.
TEST_F(HwilTest, UniformFramesAreBlindAndTheEstimateHoldsThroughThem) {
  const fs::path out = dir_.path() / "blind";
  // The calibration pans read about 300 frames; frames 600-649 are inside the flight.
  const CommandResult r =
      RunTo("configs/hover_hwil_emulated.yaml", out,
            "--set run.duration_s=6 --set sensor.emulator.uniform_from_frame=600 "
            "--set sensor.emulator.uniform_frames=50");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const std::string metrics = ReadFile(out / "metrics.json");
  const double blind = JsonNumber(metrics, "frames_blind");
  // Each of the 50 uniform frames arrives flagged blind or is lost (a frame
  // late on a loaded machine is lost instead): how many is the machine's load,
  // so the check is the accounting, not a count.
  EXPECT_LE(blind, 50);
  EXPECT_GE(blind + JsonNumber(metrics, "frames_lost"), 50);
  EXPECT_GT(blind, 0);
  const Table t = ReadCsv(out / "timeseries.csv");
  const std::vector<double> flag = t.Numbers("sensor_blind");
  const std::vector<double> confidence = t.Numbers("flow_confidence");
  const std::vector<double> xdot = t.Numbers("est_xdot_b_mps");
  const std::vector<double> ydot = t.Numbers("est_ydot_b_mps");
  EXPECT_EQ(std::accumulate(flag.begin(), flag.end(), 0.0), blind);
  const std::vector<double> fresh = t.Numbers("sensor_frame_fresh");
  bool after_blind = false;  // the first fresh frame after a blind one
  int transitions = 0;
  for (std::size_t i = 1; i < flag.size(); ++i) {
    const bool pair_holds_blind = flag[i] == 1 || (after_blind && fresh[i] == 1);
    if (fresh[i] == 1) after_blind = flag[i] == 1;
    if (!pair_holds_blind) continue;
    transitions += flag[i] == 1 ? 0 : 1;
    // Its flow read the texture appearing, not motion: no confidence either.
    EXPECT_EQ(confidence[i], 0) << i;
    EXPECT_EQ(xdot[i], xdot[i - 1]) << i;  // held, not zero
    EXPECT_EQ(ydot[i], ydot[i - 1]) << i;
  }
  EXPECT_GE(transitions, 1);
}

TEST_F(HwilTest, ASensorBlindForLongerThanMaxBlindEndsTheRun) {
  const fs::path out = dir_.path() / "covered";
  const CommandResult r =
      RunTo("configs/hover_hwil_emulated.yaml", out,
            "--set run.duration_s=8 --set sensor.emulator.uniform_from_frame=600 "
            "--set sensor.emulator.uniform_frames=100000 "
            "--set sensor.emulator.uniform_value=0 --set run.max_blind_s=0.5");
  EXPECT_EQ(r.exit_code, 1) << r.output;
  const std::string metrics = ReadFile(out / "metrics.json");
  EXPECT_THAT(metrics, HasSubstr("\"status\": \"sensor_blind\""));
  EXPECT_THAT(metrics, HasSubstr("run.max_blind_s = 0.5 s"));
  const std::vector<double> t = ReadCsv(out / "timeseries.csv").Numbers("t_s");
  ASSERT_FALSE(t.empty());
  EXPECT_LT(t.back(), 7.0);
}

/// A board clock that steps back 9.9 ms (172x a tick's flow before FrameClock)
/// is flagged, and the flow of that tick keeps its size.
TEST_F(HwilTest, ABoardClockStepIsCountedAndKeptOutOfTheFlow) {
  const fs::path out = dir_.path() / "clock_step";
  const CommandResult r =
      RunTo("configs/hover_hwil_emulated.yaml", out,
            "--set run.duration_s=5 --set sensor.emulator.clock_step_at_frame=600 "
            "--set sensor.emulator.clock_step_s=-0.0099");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const std::string metrics = ReadFile(out / "metrics.json");
  EXPECT_GE(JsonNumber(metrics, "clock_steps"), 1);
  const Table t = ReadCsv(out / "timeseries.csv");
  const std::vector<double> exposure = t.Numbers("sensor_exposure_s");
  const std::vector<double> fresh = t.Numbers("sensor_frame_fresh");
  // Every interval the flow divided by stays within the tolerance of its ticks'.
  double last = std::nan(""), last_t = 0;
  const std::vector<double> time = t.Numbers("t_s");
  for (std::size_t i = 0; i < fresh.size(); ++i) {
    if (fresh[i] != 1) continue;
    if (!std::isnan(last)) {
      const double ticks = time[i] - last_t;
      EXPECT_GE(exposure[i] - last, 0.5 * ticks - 1e-9) << i;
      EXPECT_LE(exposure[i] - last, 1.5 * ticks + 1e-9) << i;
    }
    last = exposure[i];
    last_t = time[i];
  }
  EXPECT_LT(JsonNumber(metrics, "max_abs_velocity_mps"), 0.3);
}

/// Frames lost on the link are given up at once, counted by kind in
/// metrics.json, and the ticks' loss reasons are in the time series.
TEST_F(HwilTest, CorruptedFramesAreCountedByKindAndInTheTimeSeries) {
  const fs::path out = dir_.path() / "lossy";
  const CommandResult r =
      RunTo("configs/hover_hwil_emulated.yaml", out,
            "--set run.duration_s=4 --set sensor.emulator.frame_loss_rate=0.05");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const std::string metrics = ReadFile(out / "metrics.json");
  const double corrupt = JsonNumber(metrics, "frames_lost_corrupt");
  EXPECT_GT(corrupt, 0);
  const std::vector<double> reason = ReadCsv(out / "timeseries.csv").Numbers("sensor_loss_reason");
  EXPECT_EQ(static_cast<double>(std::count(reason.begin(), reason.end(), 2.0)), corrupt);
  EXPECT_EQ(JsonNumber(metrics, "frames_lost"),
            static_cast<double>(
                std::count_if(reason.begin(), reason.end(), [](double c) { return c != 0; })));
}

TEST_F(HwilTest, ADisconnectEndsTheRunWithItsFolderComplete) {
  const fs::path out = dir_.path() / "unplugged";
  // The board powers up about 0.1 s before the calibration pans (1.5 s).
  const CommandResult r =
      RunTo("configs/hover_hwil_emulated.yaml", out,
            "--set run.duration_s=10 --set sensor.emulator.disconnect_after_s=3");
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_THAT(r.output, HasSubstr("disconnected"));
  const std::string metrics = ReadFile(out / "metrics.json");
  EXPECT_THAT(metrics, HasSubstr("\"status\": \"failed\""));
  EXPECT_THAT(metrics, HasSubstr("disconnected"));
  // The device's counts up to the disconnect are kept.
  EXPECT_THAT(ReadFile(out / "metadata.json"), HasSubstr("\"frames_delivered\""));
  EXPECT_FALSE(fs::exists(out / "incomplete.json"));
  const Table t = ReadCsv(out / "timeseries.csv");
  ASSERT_FALSE(t.rows.empty());
  const double last = t.Numbers("t_s").back();
  EXPECT_GT(last, 0.5);
  EXPECT_LT(last, 3.0);
}

// A board that is missing, or silent from the start, fails the run before its
// first tick: nothing is written and the previous run in the folder stays.
TEST_F(HwilTest, ARunThatFailsBeforeItsFirstTickLeavesThePreviousRunAlone) {
  const fs::path out = dir_.path() / "kept";
  ASSERT_EQ(RunTo("configs/hover_hwil_emulated.yaml", out, "--set run.duration_s=2").exit_code, 0);
  const std::string metrics = ReadFile(out / "metrics.json");
  const std::string series = ReadFile(out / "timeseries.csv");
  const auto unchanged = [&] {
    EXPECT_EQ(ReadFile(out / "metrics.json"), metrics);
    EXPECT_EQ(ReadFile(out / "timeseries.csv"), series);
    EXPECT_FALSE(fs::exists(dir_.path() / "kept.partial"));
    EXPECT_FALSE(fs::exists(dir_.path() / "kept.failed"));
  };
  // Silent: every frame is late, so the calibration pans lose six in a row.
  CommandResult r =
      RunTo("configs/hover_hwil_emulated.yaml", out,
            "--set sensor.emulator.stall_rate=1 --set sensor.emulator.stall_s=0.08 "
            "--set sensor.frame_timeout_s=0.02 --set sensor.max_consecutive_losses=5");
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_THAT(r.output, HasSubstr("6 frames lost in a row (limit max_consecutive_losses = 5"));
  EXPECT_THAT(r.output, HasSubstr("run failed before its first tick"));
  EXPECT_THAT(r.output,
              HasSubstr(fmt::format("nothing was written; {} is as it was", out.string())));
  unchanged();
  // Missing: the serial device does not exist.
  r = RunTo("configs/hover_hwil_serial.yaml", out,
            "--set sensor.device=/dev/ttyNONE9 --set sensor.display=none");
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_THAT(r.output, HasSubstr("cannot open serial device /dev/ttyNONE9"));
  EXPECT_THAT(r.output, HasSubstr("run failed before its first tick"));
  unchanged();
}

TEST_F(HwilTest, AKilledRunKeepsItsRowsAndSaysItIsIncomplete) {
  const fs::path out = dir_.path() / "killed";
  // The run writes into killed.partial and takes the name "killed" only when
  // it ends (core/include/beeloop/core/run_folder.hpp): a killed run leaves
  // no folder that looks like a run, and its rows beside it.
  const fs::path partial = dir_.path() / "killed.partial";
  // Killed once the 2 s flushes have put 100 whole rows on disk: an event the
  // test sees, however long start-up takes (seconds under sanitizers). The
  // poll's own bound only keeps a run that never writes from hanging the test.
  const fs::path rows = partial / "timeseries.partial.csv";
  const pid_t pid = ::fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    ::execl(BEELOOP_CLI, BEELOOP_CLI, "run", "configs/hover_hwil_emulated.yaml", "-o", out.c_str(),
            "--set", "run.duration_s=60", "-q", nullptr);
    ::_exit(127);
  }
  const auto whole_rows = [&] {
    std::error_code ec;
    if (!fs::exists(rows, ec)) return std::size_t{0};
    const std::string text = ReadFile(rows);
    return static_cast<std::size_t>(std::count(text.begin(), text.end(), '\n'));
  };
  for (int i = 0; i < 1200 && whole_rows() < 101; ++i) {  // the header and 100 rows
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  ::kill(pid, SIGKILL);
  int status = 0;
  ASSERT_EQ(::waitpid(pid, &status, 0), pid);
  ASSERT_TRUE(WIFSIGNALED(status)) << "the run ended before it was killed";
  EXPECT_FALSE(fs::exists(out));
  EXPECT_THAT(ReadFile(partial / "incomplete.json"), HasSubstr("\"status\": \"running\""));
  EXPECT_FALSE(fs::exists(partial / "metrics.json"));
  EXPECT_FALSE(fs::exists(partial / "timeseries.csv"));
  EXPECT_TRUE(fs::exists(partial / "config.yaml"));
  const Table t = ReadCsv(partial / "timeseries.partial.csv");
  EXPECT_EQ(t.header.front(), "t_s");
  ASSERT_GE(t.rows.size(), 100u);
  EXPECT_EQ(t.rows.back().size(), t.header.size());  // whole rows only
}

TEST_F(HwilTest, ProbeSaysWhatAnswersAndFailsClearly) {
  CommandResult r = Beeloop("hardware probe configs/hover_hwil_emulated.yaml --frames 10");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_THAT(r.output, HasSubstr("board: emulated-bench, firmware 0.3.0"));
  EXPECT_THAT(r.output, HasSubstr("chip probe: answered"));
  // The board's status message: the emulated board has no clock tree or
  // stack to report, and a pty loses nothing.
  EXPECT_THAT(r.output, HasSubstr("board clock: unknown\n"));
  EXPECT_THAT(r.output, HasSubstr("board link: 0 overruns, 0 line errors, 0 bytes dropped in, 0 "
                                  "out, 0 messages rejected; ADC timeouts 0"));
  EXPECT_THAT(r.output, Not(HasSubstr("board stack")));
  for (const char* row :
       {"1x1       64x64", "2x2       32x32", "4x4       16x16", "8x8        8x8"}) {
    EXPECT_THAT(r.output, HasSubstr(row));
  }
  r = Beeloop(
      "hardware probe configs/hover_hwil_emulated.yaml --set sensor.emulator.chip_present=false");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.output, HasSubstr("no FireflySmall answers the probe: expected the ADC codes"));
  EXPECT_THAT(r.output, HasSubstr("found a mean change of 0.0 codes"));
  // The bench configs show the world on an X display; the probe needs none.
  const std::string bench = " --set sensor.display=none";
  r = Beeloop("hardware probe configs/hover_hwil_serial.yaml --set sensor.device=/dev/ttyNONE9" +
              bench);
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.output, HasSubstr("cannot open serial device /dev/ttyNONE9"));
  const fs::path plain = dir_.path() / "not_a_tty";
  std::fclose(std::fopen(plain.c_str(), "w"));
  r = Beeloop(fmt::format("hardware probe configs/hover_hwil_serial.yaml --set sensor.device={}",
                          plain.string()) +
              bench);
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.output, HasSubstr("is not a terminal device"));
  r = Beeloop("hardware probe configs/hover_hwil_gpio.yaml" + bench);
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.output, HasSubstr("/dev/gpiochip0"));
  r = Beeloop("hardware probe configs/hover.yaml");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.output, HasSubstr("expected sensor.plugin: centeye_firefly"));
}

// The GPIO transport end to end: the same GpioChipBus, chip layer and device
// code a Raspberry Pi bench runs, over an emulated GPIO chip wired to the chip
// emulator (hardware/gpio_chip_emulator.hpp), since gpio-sim is not loadable
// here. The probe reads twice and with the reference stepped, so neither an
// empty bus with its pull-ups nor a floating one passes for a chip.
TEST_F(HwilTest, TheGpioTransportRunsEndToEndAndItsProbeRefusesAnEmptyOrFloatingBus) {
  const std::string gpio =
      "configs/hover_hwil_gpio.yaml --set sensor.transport=emulated_gpio "
      "--set sensor.display=offscreen";
  CommandResult r = Beeloop("hardware probe " + gpio + " --frames 5");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_THAT(r.output, HasSubstr("board: emulated GPIO, firmware host"));
  EXPECT_THAT(r.output, HasSubstr("chip probe: answered"));
  // Nothing on the bus, pull-ups honoured: every read is 0xFF.
  r = Beeloop("hardware probe " + gpio + " --set sensor.emulator.chip_present=false");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_THAT(r.output, HasSubstr("found a mean change of 0.0 codes (first read 0xFF)"));
  // Nothing on the bus and a GPIO driver that ignores bias: the lines float.
  // Their noise moves with the reference step as much as a chip's codes do;
  // the repeated read tells them apart.
  r = Beeloop("hardware probe " + gpio +
              " --set sensor.emulator.chip_present=false"
              " --set sensor.emulator.gpio_bias_supported=false");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_THAT(r.output, HasSubstr("expected the ADC codes of 16 centre pixels to repeat"));
  EXPECT_THAT(r.output, HasSubstr("the data bus floats"));

  // A run: every 3000th read of D0-D7 fails (EIO), which loses that frame
  // (kind read_error) and not the run.
  const fs::path out = dir_.path() / "gpio";
  r = RunTo(gpio, out,
            "--set run.duration_s=3 --set run.deadline_policy=warn "
            "--set sensor.emulator.gpio_read_error_every=3000");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_THAT(ReadFile(out / "metadata.json"), HasSubstr("\"transport\": \"emulated_gpio\""));
  const std::string metrics = ReadFile(out / "metrics.json");
  EXPECT_THAT(metrics, HasSubstr("\"status\": \"completed\""));
  const double read_errors = JsonNumber(metrics, "frames_lost_read_error");
  // 3 s of 16 x 16 superpixels at 100 Hz: 76,800 reads, so about 25 lost.
  EXPECT_GE(read_errors, 20);
  EXPECT_LE(read_errors, 27);
  EXPECT_EQ(JsonNumber(metrics, "frames_lost"), read_errors);
  EXPECT_EQ(JsonNumber(metrics, "link_errors"), read_errors);
  const std::vector<double> reason = ReadCsv(out / "timeseries.csv").Numbers("sensor_loss_reason");
  EXPECT_EQ(std::count(reason.begin(), reason.end(), 6.0), read_errors)
      << "each lost frame is a row with loss reason 6 (read_error)";
}

// The link's rate is agreed in one place: the board reports its own at
// identify and the host refuses another, naming both.
TEST_F(HwilTest, ABoardOnAnotherBaudRateIsNamed) {
  const CommandResult r =
      Beeloop("hardware probe configs/hover_hwil_emulated.yaml --set sensor.emulator.baud=1000000");
  EXPECT_NE(r.exit_code, 0) << r.output;
  EXPECT_THAT(r.output, HasSubstr("board 'emulated-bench' on "));
  EXPECT_THAT(r.output, HasSubstr("runs its link at 1000000 baud, but the host opened it at "
                                  "2000000 (sensor.baud): set sensor.baud: 1000000"));
}

/// Fig. 9 on the emulated bench: with an ideal lens the chip and the model
/// agree to the code; a blurred, shifted lens widens the histogram and the
/// fitted alignment finds the shift that was configured.
TEST_F(HwilTest, ValidateSensorFindsTheLensThatWasConfigured) {
  auto summary_of = [&](const std::string& name, const std::string& lens) {
    const fs::path out = dir_.path() / name;
    const CommandResult r = Beeloop(
        fmt::format("validate-sensor configs/hover_hwil_emulated.yaml --images 6 -o '{}' {}",
                    out.string(), lens));
    EXPECT_EQ(r.exit_code, 0) << r.output;
    EXPECT_TRUE(fs::exists(out / "fig9.png"));
    EXPECT_TRUE(fs::exists(out / "histogram.csv"));
    EXPECT_EQ(ReadCsv(out / "images.csv").rows.size(), 6u);
    return ReadFile(out / "summary.json");
  };
  const std::string ideal = summary_of("ideal", "");
  EXPECT_EQ(JsonNumber(ideal, "sd_diff_codes"), 0);
  EXPECT_EQ(JsonNumber(ideal, "mean_abs_diff_codes"), 0);
  EXPECT_NEAR(JsonNumber(ideal, "dx_px"), 0, 0.05);
  EXPECT_NEAR(JsonNumber(ideal, "scale"), 1, 0.005);
  const std::string off = summary_of("off",
                                     "--set sensor.emulator.lens_offset_px=[1.5,-1.0] "
                                     "--set sensor.emulator.lens_blur_sigma_px=0.8");
  EXPECT_GT(JsonNumber(off, "sd_diff_codes"), 5);
  EXPECT_NEAR(JsonNumber(off, "dx_px"), 1.5, 0.3);
  EXPECT_NEAR(JsonNumber(off, "dy_px"), -1.0, 0.3);
  const std::string zoomed = summary_of("zoomed", "--set sensor.emulator.lens_scale=1.05");
  EXPECT_NEAR(JsonNumber(zoomed, "scale"), 1.05, 0.01);
}

/// The sensor as a photodiode: a display that takes 20 ms to show a frame is
/// measured as 20 ms. 20 ms is a lower bound by construction; a slow capture
/// loop adds to it, so the upper bound is loose (it tells a measured lag from
/// a detection that failed or timed out at 2 s, not a speed).
TEST_F(HwilTest, CalibrateLatencyMeasuresTheDisplaysLag) {
  const CommandResult r = Beeloop(
      "calibrate latency configs/hover_hwil_emulated.yaml --trials 8 "
      "--set sensor.emulator.display_lag_s=0.02");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  std::smatch m;
  ASSERT_TRUE(std::regex_search(r.output, m, std::regex("median ([0-9.]+) ms"))) << r.output;
  const double median_ms = std::stod(m[1]);
  EXPECT_GE(median_ms, 19.9);
  EXPECT_LE(median_ms, 60.0);
  // The suggestion is the median in seconds (4 decimals: a median of 19.91 ms
  // suggests 0.0199, one of 20.00 ms 0.0200).
  ASSERT_TRUE(std::regex_search(
      r.output, m, std::regex(R"(suggested: --set run\.latency_s=([0-9.]+) \(the median\))")))
      << r.output;
  EXPECT_NEAR(std::stod(m[1]), median_ms / 1000.0, 0.00006) << r.output;
}

TEST_F(HwilTest, AFixedPatternMaskIsCapturedAndUsedByName) {
  const fs::path masks = dir_.path() / "fpn";
  CommandResult r =
      Beeloop(fmt::format("calibrate fpn configs/hover_hwil_emulated.yaml --frames 16 -o '{}' "
                          "--set sensor.emulator.fpn_offset_sigma_codes=4",
                          masks.string()));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_TRUE(fs::exists(masks / "fpn_b1x1_r32+64_c96+64_g1.pgm"));
  // A run in that mode loads it; another mode has none and says how to make it.
  const fs::path out = dir_.path() / "masked";
  r = RunTo("configs/hover_hwil_emulated.yaml", out,
            fmt::format("--set run.duration_s=0.5 --set sensor.fpn_mask_dir='{}' "
                        "--set sensor.emulator.fpn_offset_sigma_codes=4",
                        masks.string()));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_THAT(ReadFile(out / "metadata.json"),
              HasSubstr("\"fpn_mask\": \"fpn_b1x1_r32+64_c96+64_g1.pgm\""));
  r = Beeloop(
      fmt::format("validate configs/hover_hwil_emulated.yaml --set sensor.fpn_mask_dir='{}' "
                  "--set sensor.bin_rows=2",
                  masks.string()));
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.output, HasSubstr("no fixed-pattern mask for mode b2x1_r32+64_c96+64_g1"));
  EXPECT_THAT(r.output, HasSubstr("hover_hwil_emulated.yaml"));
}

}  // namespace
