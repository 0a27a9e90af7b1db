// Recorded frames and replay (docs/recording.md): a run with
// run.record_frames keeps every sensor frame in frames.bfl; `beeloop replay`
// runs plugins on them. The checks are against the run itself: replaying the
// plugins the run used must give back its flow and commands bit for bit, and
// the Python reader (a second implementation of the format) must read the
// same records as the C++ one.

#include <fmt/format.h>
#include <fmt/printf.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <vector>

#include "beeloop/core/errors.hpp"
#include "beeloop/core/frame_log.hpp"
#include "beeloop/testing/files.hpp"
#include "beeloop/testing/run_command.hpp"
#include "beeloop/testing/temp_dir.hpp"

namespace {

namespace fs = std::filesystem;
using beeloop::FrameLogReader;
using beeloop::FramePhase;
using beeloop::testing::CommandResult;
using beeloop::testing::ReadFile;
using ::testing::HasSubstr;

class ReplayTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new beeloop::testing::TempDir("replay");
    run_ = dir_->path() / "run";
    // 3 s of the hover job with its calibration pans, every frame kept.
    const CommandResult r =
        Beeloop(fmt::format("run configs/hover.yaml --set run.duration_s=3 --set run.plot=false "
                            "--set run.record_frames=true -o '{}'",
                            run_.string()));
    ASSERT_EQ(r.exit_code, 0) << r.output;
  }
  static void TearDownTestSuite() {
    delete dir_;
    dir_ = nullptr;
  }
  static CommandResult Beeloop(const std::string& args) {
    return beeloop::testing::RunCommand(BEELOOP_CLI, args);
  }
  static beeloop::testing::TempDir* dir_;
  static fs::path run_;
};

beeloop::testing::TempDir* ReplayTest::dir_ = nullptr;
fs::path ReplayTest::run_;

TEST_F(ReplayTest, TheLogHoldsEveryTickAndThePansWithWhatTheLoopRecorded) {
  const FrameLogReader log(run_ / "frames.bfl");
  EXPECT_TRUE(log.complete());
  EXPECT_EQ(log.loop_period_s(), 0.01);
  const auto series = beeloop::testing::ReadCsvColumns(run_ / "timeseries.csv");
  std::size_t loop = 0, pans[4] = {0, 0, 0, 0};
  for (std::size_t i = 0; i < log.size(); ++i) {
    const beeloop::FrameRecord r = log.Read(i);
    ++pans[static_cast<int>(r.phase)];
    if (r.phase != FramePhase::kLoop) continue;
    ASSERT_EQ(r.index, static_cast<std::int64_t>(loop));
    EXPECT_EQ(r.frame.image.width(), log.width());
    // The same numbers the time series holds for this tick.
    EXPECT_EQ(r.flow.flow_x_px_per_s, series.at("flow_x_px_per_s").at(loop));
    EXPECT_EQ(r.flow.flow_y_px_per_s, series.at("flow_y_px_per_s").at(loop));
    EXPECT_EQ(r.attitude.PlanarPsi(), series.at("psi_rad").at(loop));
    EXPECT_EQ(r.command.thrust_N, series.at("cmd_thrust_N").at(loop));
    EXPECT_EQ(r.command.torque_body_Nm.z, series.at("cmd_torque_Nm").at(loop));
    ++loop;
  }
  EXPECT_EQ(loop, series.at("t_s").size());
  EXPECT_EQ(loop, 300u);
  // Each calibration pan (run.calibration_duration_s / period frames, plus one).
  EXPECT_GT(pans[1], 2u);
  EXPECT_EQ(pans[1], pans[2]);
  EXPECT_EQ(pans[1], pans[3]);
}

TEST_F(ReplayTest, ReplayingTheRunsOwnPluginsGivesBackItsFlowAndCommandsBitForBit) {
  const fs::path out = dir_->path() / "same";
  const CommandResult r =
      Beeloop(fmt::format("replay '{}' --controller -o '{}'", run_.string(), out.string()));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const std::string json = ReadFile(out / "replay.json");
  EXPECT_THAT(json, HasSubstr("\"max_flow_difference_px_per_s\": 0,"));
  EXPECT_THAT(json, HasSubstr("\"max_thrust_difference_N\": 0,"));
  EXPECT_THAT(json, HasSubstr("\"max_torque_difference_Nm\": 0,"));
  const auto replay = beeloop::testing::ReadCsvColumns(out / "replay.csv");
  const auto series = beeloop::testing::ReadCsvColumns(run_ / "timeseries.csv");
  EXPECT_EQ(replay.at("t_s"), series.at("t_s"));
  for (const char* column : {"flow_x_px_per_s", "flow_y_px_per_s", "flow_confidence",
                             "flow_valid_px", "cmd_thrust_N", "cmd_torque_Nm"}) {
    EXPECT_EQ(replay.at(column), series.at(column)) << column;
  }
  // The gain the replayed pans measured is the one the run calibrated.
  const std::string meta = ReadFile(run_ / "metadata.json");
  const auto gain_of = [](const std::string& text, const std::string& key) {
    const auto at = text.find("\"" + key + "\": ");
    return at == std::string::npos ? std::string("missing")
                                   : text.substr(at, text.find_first_of(",}", at) - at);
  };
  EXPECT_EQ(gain_of(json, "lateral_px_per_s_per_mps"), gain_of(meta, "lateral_px_per_s_per_mps"));
  EXPECT_EQ(gain_of(json, "vertical_px_per_s_per_mps"), gain_of(meta, "vertical_px_per_s_per_mps"));
  EXPECT_EQ(gain_of(json, "rotation_u_px_per_s_per_radps"),
            gain_of(meta, "rotation_u_px_per_s_per_radps"));
  // Its config.yaml writes elsewhere than the source run: rerunning it as a
  // run must not replace the recording.
  EXPECT_THAT(ReadFile(out / "config.yaml"),
              HasSubstr(fmt::format("output_dir: \"{}\"", (out / "run").string())));
}

TEST_F(ReplayTest, AnotherFlowPluginRunsOnTheSameFrames) {
  const CommandResult r =
      Beeloop(fmt::format("replay '{}' --set flow.plugin=image_interpolation", run_.string()));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const fs::path out = run_ / "replay-image_interpolation";
  const auto replay = beeloop::testing::ReadCsvColumns(out / "replay.csv");
  const auto series = beeloop::testing::ReadCsvColumns(run_ / "timeseries.csv");
  ASSERT_EQ(replay.at("t_s"), series.at("t_s"));
  EXPECT_EQ(replay.at("recorded_flow_x_px_per_s"), series.at("flow_x_px_per_s"));
  // A different algorithm on the same pictures: close, not equal. During the
  // gust the two agree on the sign and rough size of the lateral flow.
  const auto& mine = replay.at("flow_x_px_per_s");
  const auto& theirs = replay.at("recorded_flow_x_px_per_s");
  double max_diff = 0, dot = 0, norm_a = 0, norm_b = 0;
  for (std::size_t i = 0; i < mine.size(); ++i) {
    max_diff = std::max(max_diff, std::abs(mine[i] - theirs[i]));
    dot += mine[i] * theirs[i];
    norm_a += mine[i] * mine[i];
    norm_b += theirs[i] * theirs[i];
  }
  EXPECT_GT(max_diff, 0);
  EXPECT_GT(dot / std::sqrt(norm_a * norm_b), 0.9);
  EXPECT_THAT(ReadFile(out / "config.yaml"), HasSubstr("plugin: image_interpolation"));
}

// A run with a second sensor keeps its frames in frames-NAME.bfl, on its own
// ticks (every other one at 50 Hz), with the attitude its flow was given:
// replaying that sensor's own flow plugin on them gives back its recorded
// flow column bit for bit, and another plugin runs on the same frames.
TEST_F(ReplayTest, ASecondSensorsFramesReplayOnTheirOwn) {
  const fs::path run = dir_->path() / "two";
  ASSERT_EQ(Beeloop(fmt::format("run configs/hover_two_sensors.yaml --set run.duration_s=2 "
                                "--set run.plot=false --set run.record_frames=true -o '{}'",
                                run.string()))
                .exit_code,
            0);
  const beeloop::FrameLogReader log(run / beeloop::ChannelFrameLogName("ventral"));
  EXPECT_EQ(log.size(), 100u);  // 2 s at 50 Hz
  EXPECT_EQ(log.Read(1).index, 2);
  const CommandResult r = Beeloop(fmt::format("replay '{}' --sensor ventral", run.string()));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_THAT(r.output, HasSubstr("largest difference from the recorded flow 0 px/s"));
  const auto replay =
      beeloop::testing::ReadCsvColumns(run / "replay-ventral-lucas_kanade" / "replay.csv");
  const auto series = beeloop::testing::ReadCsvColumns(run / "timeseries.csv");
  const auto& column = series.at("ventral_flow_x_px_per_s");
  const auto& replayed = replay.at("flow_x_px_per_s");
  ASSERT_EQ(replayed.size(), 100u);
  for (std::size_t i = 0; i < replayed.size(); ++i) EXPECT_EQ(replayed[i], column[2 * i]) << i;
  const CommandResult other = Beeloop(fmt::format(
      "replay '{}' --sensor ventral --set sensors.ventral.flow.plugin=image_interpolation",
      run.string()));
  ASSERT_EQ(other.exit_code, 0) << other.output;
  EXPECT_TRUE(fs::exists(run / "replay-ventral-image_interpolation" / "replay.csv"));
  const CommandResult first_flow =
      Beeloop(fmt::format("replay '{}' --sensor ventral --set flow.window_px=7", run.string()));
  EXPECT_NE(first_flow.exit_code, 0);
  EXPECT_THAT(first_flow.output, HasSubstr("the replayed sensor's is sensors.ventral.flow"));
  const CommandResult wrong = Beeloop(fmt::format("replay '{}' --sensor side", run.string()));
  EXPECT_NE(wrong.exit_code, 0);
  EXPECT_THAT(wrong.output, HasSubstr("--sensor side: expected a sensor of its sensors: after "
                                      "the first (ventral)"));
}

// A mounted first sensor (configs/hover_3d_flow.yaml: ventral, its fit's
// rates the gyro's turned into its axes): the log keeps the attitude its flow
// was given as well as the controller's, so its replay is bit for bit too
// (with the controller's attitude in its place the flow replays 0.01 px/s off).
TEST_F(ReplayTest, AMountedSensorsFlowReplaysWithTheAttitudeItWasGiven) {
  const fs::path run = dir_->path() / "ventral";
  ASSERT_EQ(Beeloop(fmt::format("run configs/hover_3d_flow.yaml --set run.duration_s=1 "
                                "--set run.plot=false --set run.record_frames=true -o '{}'",
                                run.string()))
                .exit_code,
            0);
  const beeloop::FrameLogReader log(run / beeloop::FrameLogWriter::kFileName);
  const beeloop::FrameRecord r = log.Read(log.size() - 1);
  // Down is the sensor's optical axis: its attitude is not the body's.
  EXPECT_FALSE(r.frame.attitude.orientation == r.attitude.orientation);
  const CommandResult replay = Beeloop(fmt::format("replay '{}'", run.string()));
  ASSERT_EQ(replay.exit_code, 0) << replay.output;
  EXPECT_THAT(replay.output, HasSubstr("largest difference from the recorded flow 0 px/s"));
}

TEST_F(ReplayTest, ThePythonReaderReadsTheSameRecords) {
  const CommandResult r = beeloop::testing::RunCommand(
      "python3",
      fmt::format("core/python/beeloop_frames.py '{}' --dump", (run_ / "frames.bfl").string()),
      beeloop::testing::Capture::kStdoutAndStderr);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const FrameLogReader log(run_ / "frames.bfl");
  std::string expected;
  for (std::size_t i = 0; i < log.size(); ++i) {
    const beeloop::FrameRecord rec = log.Read(i);
    std::uint64_t sum = 0;
    if (rec.frame.fresh) {
      for (std::size_t p = 0; p < rec.frame.image.size_bytes(); ++p)
        sum += rec.frame.image.data()[p];
    }
    const beeloop::Quaternion& q = rec.attitude.orientation;
    const beeloop::Quaternion& fq = rec.frame.attitude.orientation;
    const beeloop::Vec3& tau = rec.command.torque_body_Nm;
    expected += fmt::format(
        "{} {} {} {} {} {} {} {} {} {} {} {} {} {} {} {} {} {}\n", beeloop::ToString(rec.phase),
        rec.index, rec.frame.fresh ? 1 : 0, sum, fmt::sprintf("%.17g", rec.flow.flow_x_px_per_s),
        fmt::sprintf("%.17g", rec.flow.flow_y_px_per_s), fmt::sprintf("%.17g", q.w),
        fmt::sprintf("%.17g", q.x), fmt::sprintf("%.17g", q.y), fmt::sprintf("%.17g", q.z),
        fmt::sprintf("%.17g", rec.command.thrust_N), fmt::sprintf("%.17g", tau.x),
        fmt::sprintf("%.17g", tau.y), fmt::sprintf("%.17g", tau.z), fmt::sprintf("%.17g", fq.w),
        fmt::sprintf("%.17g", fq.x), fmt::sprintf("%.17g", fq.y), fmt::sprintf("%.17g", fq.z));
  }
  EXPECT_EQ(r.output, expected);
}

#ifdef BEELOOP_REPLAY_BENCHMARK
TEST_F(ReplayTest, TheBenchmarkTimesAFlowPluginOnTheRecordedFrames) {
  // Whether it runs and times the plugin named, not how fast (no thresholds).
  const CommandResult r = beeloop::testing::RunCommand(
      BEELOOP_REPLAY_BENCHMARK,
      fmt::format("'{}' --set flow.plugin=image_interpolation --benchmark_min_time=0.01",
                  run_.string()));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_THAT(r.output, HasSubstr("BM_FlowOnRecordedFrames"));
  EXPECT_THAT(r.output, HasSubstr("image_interpolation on 300 frames"));
  const CommandResult bad =
      beeloop::testing::RunCommand(BEELOOP_REPLAY_BENCHMARK, "/nonexistent_run");
  EXPECT_EQ(bad.exit_code, 2) << bad.output;
}
#endif

TEST_F(ReplayTest, BothReadersRefuseADamagedLogNamingTheSameByte) {
  const fs::path copy = dir_->path() / "damaged.bfl";
  fs::copy_file(run_ / "frames.bfl", copy, fs::copy_options::overwrite_existing);
  {
    // Record 3's pixel count no longer matches the header's image size.
    std::fstream f(copy, std::ios::in | std::ios::out | std::ios::binary);
    // Version 3 records: a 224-byte head, its pixel count at byte 124.
    const std::streamoff record3 = 64 + 3 * (224 + 64 * 64);
    f.seekp(record3 + 124);
    f.write("\x01\0\0\0", 4);
  }
  std::string cpp;
  try {
    FrameLogReader damaged(copy);
  } catch (const beeloop::ConfigError& e) {
    cpp = e.what();
  }
  const std::string byte = fmt::format("byte {}:", 64 + 3 * (224 + 64 * 64));
  EXPECT_THAT(cpp, HasSubstr(byte));
  const CommandResult py = beeloop::testing::RunCommand(
      "python3", fmt::format("core/python/beeloop_frames.py '{}'", copy.string()));
  EXPECT_EQ(py.exit_code, 2) << py.output;
  EXPECT_THAT(py.output, HasSubstr(byte));
  // A replay of a damaged log is bad input too.
  const fs::path run_copy = dir_->path() / "damaged_run";
  fs::create_directories(run_copy);
  fs::copy_file(run_ / "config.yaml", run_copy / "config.yaml");
  fs::copy_file(copy, run_copy / "frames.bfl");
  const CommandResult r = Beeloop(fmt::format("replay '{}'", run_copy.string()));
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_THAT(r.output, HasSubstr(byte));
}

TEST_F(ReplayTest, SettingsTheRecordingFixedCannotChange) {
  const CommandResult pan =
      Beeloop(fmt::format("replay '{}' --controller --set run.calibration_speed_mps=2 -o '{}'",
                          run_.string(), (dir_->path() / "pan").string()));
  EXPECT_EQ(pan.exit_code, 2) << pan.output;
  EXPECT_THAT(pan.output,
              HasSubstr("run.calibration_speed_mps: the recorded pans were taken at 1"));
  const CommandResult rate = Beeloop(fmt::format("replay '{}' --set run.loop_rate_hz=50 -o '{}'",
                                                 run_.string(), (dir_->path() / "rate").string()));
  EXPECT_EQ(rate.exit_code, 2) << rate.output;
  EXPECT_THAT(rate.output, HasSubstr("cannot change in a replay"));
}

TEST_F(ReplayTest, ARunWithoutFramesIsBadInput) {
  const fs::path plain = dir_->path() / "plain";
  ASSERT_EQ(Beeloop(fmt::format("run configs/hover.yaml --set run.duration_s=3 "
                                "--set run.plot=false -o '{}'",
                                plain.string()))
                .exit_code,
            0);
  // Keeping the frames changes nothing else the run writes.
  EXPECT_EQ(ReadFile(plain / "timeseries.csv"), ReadFile(run_ / "timeseries.csv"));
  EXPECT_EQ(ReadFile(plain / "metrics.json"), ReadFile(run_ / "metrics.json"));
  const CommandResult r = Beeloop(fmt::format("replay '{}'", plain.string()));
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_THAT(r.output, HasSubstr("record_frames: true"));
  const CommandResult none = Beeloop(fmt::format("replay '{}'", (dir_->path() / "nope").string()));
  EXPECT_EQ(none.exit_code, 2) << none.output;
  EXPECT_THAT(none.output, HasSubstr("expected a run folder, found nothing"));
}

}  // namespace
