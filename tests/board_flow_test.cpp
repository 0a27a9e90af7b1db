// The flow and control slots on the bridge board (board_flow, board_hover),
// driven from the command line: a virtual sensor's frames go to the emulated
// board (the firmware core compiled for this host, on a pty), its
// fixed-point flow and its single-precision hover law fly the hover job.

#include <fmt/format.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <string>
#include <vector>

#include "beeloop/testing/files.hpp"
#include "beeloop/testing/run_command.hpp"
#include "beeloop/testing/temp_dir.hpp"

namespace {

namespace fs = std::filesystem;
using beeloop::testing::CommandResult;
using beeloop::testing::JsonNumber;
using beeloop::testing::ReadCsvColumns;
using beeloop::testing::ReadFile;
using ::testing::HasSubstr;

class BoardFlowTest : public ::testing::Test {
 protected:
  CommandResult Beeloop(const std::string& args) {
    return beeloop::testing::RunCommand(BEELOOP_CLI, args);
  }
  CommandResult RunTo(const fs::path& dir, const std::string& args) {
    return Beeloop(fmt::format("run configs/hover.yaml -o '{}' --set run.plot=false -q {}",
                               dir.string(), args));
  }
  const beeloop::testing::TempDir dir_{"board_flow"};
};

// The host's flow on a recorded run's frames, then the board's on the same
// frames (`beeloop replay`): every tick's flow agrees to half the Q16 format's
// last place at the loop rate, 0.5 / 65536 px x 100 Hz = 7.6e-4 px/s.
TEST_F(BoardFlowTest, OnTheSameFramesTheBoardsFlowIsTheHostsToItsLastPlace) {
  const std::pair<const char*, const char*> cases[] = {
      {"--set flow.plugin=image_interpolation", "--set flow.plugin=board_flow"},
      {"--set flow.pyramid_levels=1 --set flow.iterations=1 --set flow.turn_prior=false",
       "--set flow.plugin=board_flow --set flow.algorithm=lucas_kanade"}};
  int k = 0;
  for (const auto& [host, board] : cases) {
    const fs::path run = dir_.path() / fmt::format("recorded{}", k++);
    const CommandResult r =
        RunTo(run, fmt::format("--set run.duration_s=5 --set run.record_frames=true {}", host));
    ASSERT_EQ(r.exit_code, 0) << r.output;
    const fs::path out = run / "board";
    const CommandResult replay =
        Beeloop(fmt::format("replay '{}' -o '{}' {}", run.string(), out.string(), board));
    ASSERT_EQ(replay.exit_code, 0) << replay.output;
    const std::string summary = ReadFile(out / "replay.json");
    EXPECT_EQ(JsonNumber(summary, "fresh_frames"), 500) << summary;
    const double difference = JsonNumber(summary, "max_flow_difference_px_per_s");
    EXPECT_LE(difference, 0.5 / 65536 * 100 * 1.01) << host;
    EXPECT_GT(difference, 0) << "the board's flow is rounded to Q16: some tick must differ";
  }
}

// Closed loop, 10 s through the gust (2 s) and its convergence (about 4 s): the board's II flies
// the hover job as the host's does. The two loops part at the first tick whose Q16 rounding moves
// an 8-bit pixel of a later frame, so the test holds the paper's metrics, not the trajectories: max
// |X'| within 3 %, convergence within 0.1 s.
TEST_F(BoardFlowTest, TheBoardsFlowFliesTheHoverJob) {
  const fs::path host = dir_.path() / "host";
  const fs::path board = dir_.path() / "board";
  ASSERT_EQ(RunTo(host, "--set run.duration_s=10 --set flow.plugin=image_interpolation").exit_code,
            0);
  const CommandResult r = RunTo(board, "--set run.duration_s=10 --set flow.plugin=board_flow");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const std::string want = ReadFile(host / "metrics.json");
  const std::string got = ReadFile(board / "metrics.json");
  EXPECT_THAT(got, HasSubstr("\"status\": \"completed\""));
  EXPECT_NEAR(JsonNumber(got, "max_abs_velocity_mps"), JsonNumber(want, "max_abs_velocity_mps"),
              0.03 * JsonNumber(want, "max_abs_velocity_mps"));
  EXPECT_NEAR(JsonNumber(got, "convergence_time_s"), JsonNumber(want, "convergence_time_s"), 0.1);
  const std::string meta = ReadFile(board / "metadata.json");
  EXPECT_THAT(meta, HasSubstr("\"mode\": \"coprocessor\""));
  EXPECT_THAT(meta, HasSubstr("\"firmware\": \"0.3.0\""));
  EXPECT_EQ(JsonNumber(meta, "flows"), 1000);
  EXPECT_EQ(JsonNumber(meta, "flows_lost"), 0);
  const auto board_columns = ReadCsvColumns(board / "timeseries.csv");
  for (const double loss : board_columns.at("flow_loss")) ASSERT_EQ(loss, 0);
  // The emulated board counts nothing: its cost is the ARM binary's measured
  // instructions per frame (docs/data/board_instructions.csv: 254,240 at
  // 64 x 64) x 1.5 cycles, at 100 Hz, 3.0 V and 84 uA/MHz, beside 1 mW static.
  const double cycles = 254240 * 1.5;
  EXPECT_NEAR(JsonNumber(meta, "cycles_per_frame"), cycles, 1e-6 * cycles);
  EXPECT_NEAR(JsonNumber(meta, "required_clock_MHz"), cycles * 100 * 1e-6, 1e-6);
  const double power_mW = 1.0 + cycles * 100 * 3.0 * 84 * 1e-9;
  const auto flow = meta.find("\"flow\": {");
  ASSERT_NE(flow, std::string::npos);
  EXPECT_NEAR(JsonNumber(meta.substr(flow), "power_mW"), power_mW, 1e-9);
  EXPECT_EQ(JsonNumber(meta.substr(flow), "mass_mg"), 11);
}

// Bytes flipped on the board's answers: each flow that fails its checks is
// counted and its tick holds the last flow, as the sensor link's frames are.
TEST_F(BoardFlowTest, LostFlowsAreCountedAndHeld) {
  const fs::path out = dir_.path() / "faults";
  const CommandResult r = RunTo(out,
                                "--set run.duration_s=5 --set flow.plugin=board_flow "
                                "--set flow.emulator.bit_flip_rate=2e-3");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const auto columns = ReadCsvColumns(out / "timeseries.csv");
  const std::vector<double>& loss = columns.at("flow_loss");
  const std::vector<double>& flow = columns.at("flow_x_px_per_s");
  ASSERT_EQ(loss.size(), 500u);
  int lost = 0;
  for (std::size_t i = 1; i < loss.size(); ++i) {
    if (loss[i] == 0) continue;
    ++lost;
    EXPECT_TRUE(loss[i] == 1 || loss[i] == 2) << loss[i];  // timeout or corrupt
    EXPECT_EQ(flow[i], flow[i - 1]) << "tick " << i << ": a lost flow holds the last";
  }
  EXPECT_GT(lost, 3);  // about 500 x 62 bytes x 2e-3 = 60 bits flipped
  const std::string meta = ReadFile(out / "metadata.json");
  EXPECT_EQ(JsonNumber(meta, "flows_lost"), lost);
  EXPECT_EQ(JsonNumber(meta, "flows_lost_corrupt") + JsonNumber(meta, "flows_lost_timeout"), lost);
  EXPECT_GT(JsonNumber(meta, "link_errors"), 0);
}

// The hover law on the board against hover_controller on the same inputs
// (`beeloop replay --controller`: the recorded flow and attitude each tick):
// float against double, every tick's thrust within 1e-8 N of 4.9 mN (2e-6
// relative) and torque within 1e-13 N m of its 1e-6 N m limit.
TEST_F(BoardFlowTest, OnTheSameInputsTheBoardsCommandIsTheHostsToFloatPrecision) {
  const fs::path run = dir_.path() / "recorded";
  ASSERT_EQ(RunTo(run, "--set run.duration_s=10 --set run.record_frames=true").exit_code, 0);
  const fs::path out = run / "board";
  const CommandResult r =
      Beeloop(fmt::format("replay '{}' -o '{}' --controller --set controller.plugin=board_hover",
                          run.string(), out.string()));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const std::string summary = ReadFile(out / "replay.json");
  EXPECT_EQ(JsonNumber(summary, "max_flow_difference_px_per_s"), 0);
  const double thrust = JsonNumber(summary, "max_thrust_difference_N");
  const double torque = JsonNumber(summary, "max_torque_difference_Nm");
  EXPECT_LT(thrust, 1e-8) << summary;
  EXPECT_LT(torque, 1e-13) << summary;
  EXPECT_GT(thrust + torque, 0) << "float against double: some tick must differ";
}

// Both slots on the board, over one link: the board's flow feeds the board's
// law, and the pair flies the hover job as the host's plugins do.
TEST_F(BoardFlowTest, FlowAndControlOnOneBoardFlyTheHoverJob) {
  const fs::path host = dir_.path() / "host";
  const fs::path board = dir_.path() / "board";
  ASSERT_EQ(RunTo(host, "--set run.duration_s=10 --set flow.plugin=image_interpolation").exit_code,
            0);
  const CommandResult r = RunTo(board,
                                "--set run.duration_s=10 --set flow.plugin=board_flow "
                                "--set controller.plugin=board_hover");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const std::string want = ReadFile(host / "metrics.json");
  const std::string got = ReadFile(board / "metrics.json");
  EXPECT_NEAR(JsonNumber(got, "max_abs_velocity_mps"), JsonNumber(want, "max_abs_velocity_mps"),
              0.03 * JsonNumber(want, "max_abs_velocity_mps"));
  EXPECT_NEAR(JsonNumber(got, "convergence_time_s"), JsonNumber(want, "convergence_time_s"), 0.1);
  const std::string meta = ReadFile(board / "metadata.json");
  EXPECT_EQ(JsonNumber(meta, "commands"), 1000);
  EXPECT_EQ(JsonNumber(meta, "commands_lost"), 0);
  // The controller's link carried the flow plugin's 1000 flows: one link.
  EXPECT_EQ(JsonNumber(meta, "link_flows"), 1000);
  EXPECT_THAT(meta, HasSubstr("\"precision\": \"float32 on the board\""));
  // The emulated board counts nothing: the step's cost is the ARM binary's
  // measured instructions (docs/data/board_instructions.csv: the mean of the
  // six cases' 240-280) x 1.5 cycles at 100 Hz, 3.0 V, 84 uA/MHz.
  const double cycles = (280 + 280 + 240 + 240 + 240 + 260) / 6.0 * 1.5;
  EXPECT_NEAR(JsonNumber(meta, "cycles_per_step"), cycles, 1e-9);
  const auto controller = meta.find("\"controller\": {");
  ASSERT_NE(controller, std::string::npos);
  EXPECT_NEAR(JsonNumber(meta.substr(controller), "power_mW"), cycles * 100 * 3.0 * 84 * 1e-9,
              1e-12);
}

// With the chip itself in the sensor slot (centeye_firefly on the emulated
// bench) the board computes the flow of each frame it reads and sends it
// with the frame: the same flow, bit for bit, as the board computes for the
// same frames sent back to it (a replay in co-processor mode).
TEST_F(BoardFlowTest, OnBoardTheFlowOfTheFramesTheBoardReadsIsTheCoProcessorsOfTheSame) {
  const fs::path run = dir_.path() / "onboard";
  const CommandResult r = Beeloop(fmt::format(
      "run configs/hover_hwil_emulated.yaml -o '{}' -q --set run.plot=false "
      "--set run.duration_s=3 --set run.record_frames=true --set flow.plugin=board_flow",
      run.string()));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const std::string meta = ReadFile(run / "metadata.json");
  EXPECT_THAT(meta, HasSubstr("\"mode\": \"onboard\""));
  EXPECT_EQ(JsonNumber(meta, "flows_lost"), 0);
  const fs::path co = run / "coprocessor";
  const CommandResult replay = Beeloop(
      fmt::format("replay '{}' -o '{}' --set flow.mode=coprocessor", run.string(), co.string()));
  ASSERT_EQ(replay.exit_code, 0) << replay.output;
  const std::string summary = ReadFile(co / "replay.json");
  EXPECT_EQ(JsonNumber(summary, "max_flow_difference_px_per_s"), 0) << summary;
  EXPECT_GT(JsonNumber(summary, "fresh_frames"), 250);
  // mode onboard with a sensor that reads no board is refused, naming the fix.
  const CommandResult refused = RunTo(dir_.path() / "refused",
                                      "--set run.duration_s=0.1 --set flow.plugin=board_flow "
                                      "--set flow.mode=onboard");
  EXPECT_NE(refused.exit_code, 0);
  EXPECT_THAT(refused.output, HasSubstr("no sensor reads the board"));
}

// frame_every: on board the link carries every tick's flow and every Nth
// frame's pixels. With the ticks' intervals (frame_interval nominal) the
// emulated bench is deterministic, so sending fewer pixels may change nothing
// but what the link carries: the same flows and the same flight, bit for bit.
TEST_F(BoardFlowTest, OnBoardWithFrameEveryNTheFlowIsEveryTicksAndThePixelsEveryNths) {
  const auto fly = [&](int every) {
    const fs::path run = dir_.path() / fmt::format("every{}", every);
    const CommandResult r = Beeloop(fmt::format(
        "run configs/hover_hwil_emulated.yaml -o '{}' -q --set run.plot=false "
        "--set run.duration_s=3 --set run.record_frames=true --set flow.plugin=board_flow "
        "--set sensor.frame_interval=nominal --set flow.frame_every={} "
        // Waits long enough that a slow host (a sanitizer build) loses no frame.
        "--set sensor.frame_timeout_s=2 --set flow.flow_timeout_s=2",
        run.string(), every));
    EXPECT_EQ(r.exit_code, 0) << r.output;
    const std::string meta = ReadFile(run / "metadata.json");
    EXPECT_EQ(JsonNumber(meta, "frames_lost"), 0) << every;
    EXPECT_EQ(JsonNumber(meta, "flows_lost"), 0) << every;
    return run;
  };
  const fs::path every1 = fly(1);
  const fs::path every3 = fly(3);
  const std::string meta = ReadFile(every3 / "metadata.json");
  EXPECT_EQ(JsonNumber(meta, "frame_every"), 3);
  EXPECT_EQ(JsonNumber(meta, "flows_lost"), 0);
  // 300 ticks: the first of each three with its pixels, the other two without.
  EXPECT_EQ(JsonNumber(meta, "frames_kept_on_board"), 200);
  EXPECT_EQ(JsonNumber(ReadFile(every1 / "metadata.json"), "frames_kept_on_board"), 0);
  const auto a = ReadCsvColumns(every1 / "timeseries.csv");
  const auto b = ReadCsvColumns(every3 / "timeseries.csv");
  for (const char* column :
       {"flow_x_px_per_s", "flow_y_px_per_s", "flow_confidence", "X_m", "Xdot_mps", "psi_rad"}) {
    ASSERT_EQ(a.at(column).size(), 300u) << column;
    EXPECT_EQ(a.at(column), b.at(column)) << column;
  }
  // Every tick is a fresh frame with a flow the board computed for it, none held.
  const std::vector<double>& fresh = b.at("sensor_frame_fresh");
  const std::vector<double>& compute = b.at("flow_compute_us");
  for (std::size_t i = 1; i < fresh.size(); ++i) {
    ASSERT_EQ(fresh[i], 1) << "tick " << i;
    ASSERT_EQ(b.at("flow_loss")[i], 0) << "tick " << i;
    ASSERT_TRUE(std::isfinite(compute[i])) << "tick " << i << ": no flow computed";
  }
  // The frame log holds the 100 frames whose pixels came; a replay sends
  // them to the board as a co-processor, frame_every unused there.
  const fs::path replay = every3 / "replay";
  const CommandResult r =
      Beeloop(fmt::format("replay '{}' -o '{}'", every3.string(), replay.string()));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_EQ(JsonNumber(ReadFile(replay / "replay.json"), "fresh_frames"), 100);
  // With the host sending every frame there are no pixels to keep.
  const CommandResult refused = Beeloop(
      "validate configs/hover.yaml --set flow.plugin=board_flow --set flow.mode=coprocessor "
      "--set flow.frame_every=3");
  EXPECT_EQ(refused.exit_code, 2) << refused.output;
  EXPECT_THAT(refused.output, HasSubstr("frame_every"));
  EXPECT_THAT(refused.output, HasSubstr("expected 1 with mode coprocessor"));
}

TEST_F(BoardFlowTest, WhatTheBoardCannotTakeIsRefusedClearly) {
  // A frame beyond the co-processor's 128 x 128.
  CommandResult r = RunTo(dir_.path() / "big",
                          "--set run.duration_s=0.1 --set flow.plugin=board_flow "
                          "--set sensor.resolution_px=256");
  EXPECT_NE(r.exit_code, 0);
  EXPECT_THAT(r.output, HasSubstr("exceed the 16384 pixels the board takes"));
  // An even window, at its line.
  r = Beeloop("validate configs/hover.yaml --set flow.plugin=board_flow --set flow.window_px=4");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_THAT(r.output, HasSubstr("window_px"));
  EXPECT_THAT(r.output, HasSubstr("odd"));
  // No board on the serial device named.
  r = RunTo(dir_.path() / "absent",
            "--set run.duration_s=0.1 --set flow.plugin=board_flow --set flow.transport=serial "
            "--set flow.device=/dev/nonexistent-board");
  EXPECT_NE(r.exit_code, 0);
  EXPECT_THAT(r.output, HasSubstr("/dev/nonexistent-board"));
}

}  // namespace
