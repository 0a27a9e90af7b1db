// The bridge-board firmware as the ARM binary it is: built for QEMU's
// mps2-an386 (hardware/firmware/board/mps2_an386, the NUCLEO build's core and
// flags) and run by qemu-system-arm, its UART on a pty that the host's
// drivers open as they open /dev/ttyACM0. Started and stopped here. Run by
// `scripts/beeloop.sh qemu` (a leg of .ci/run), which builds the image and
// names it in BEELOOP_QEMU_FIRMWARE; without it the suite is skipped.

#include <fcntl.h>
#include <fmt/format.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <regex>
#include <string>
#include <thread>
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
using ::testing::Not;

/// qemu-system-arm running the image, its first UART on a pty.
class Qemu {
 public:
  explicit Qemu(const std::string& image) {
    int out[2];
    if (::pipe(out) != 0) throw std::runtime_error("pipe");
    pid_ = ::fork();
    if (pid_ == 0) {
      ::dup2(out[1], STDOUT_FILENO);
      ::dup2(out[1], STDERR_FILENO);
      ::close(out[0]);
      // -icount shift=0: one instruction per nanosecond of virtual time, so
      // the board's timer counts instructions (its kFlow and kCommand cycles).
      ::execlp("qemu-system-arm", "qemu-system-arm", "-machine", "mps2-an386", "-display", "none",
               "-monitor", "none", "-serial", "pty", "-icount", "shift=0", "-kernel", image.c_str(),
               static_cast<char*>(nullptr));
      ::_exit(127);
    }
    ::close(out[1]);
    // "char device redirected to /dev/pts/N (label serial0)"
    std::string text;
    char buffer[256];
    const std::regex pty("char device redirected to (/dev/pts/[0-9]+)");
    std::smatch match;
    while (!std::regex_search(text, match, pty)) {
      const ssize_t n = ::read(out[0], buffer, sizeof buffer);
      if (n <= 0) throw std::runtime_error("qemu-system-arm said no pty: " + text);
      text.append(buffer, static_cast<std::size_t>(n));
    }
    output_fd_ = out[0];
    path_ = match[1];
    // Held open for the suite: QEMU sees a connected pty from the first
    // command on, and never a hang-up between the commands' opens.
    holder_ = ::open(path_.c_str(), O_RDWR | O_NOCTTY);
  }
  ~Qemu() {
    if (holder_ >= 0) ::close(holder_);
    if (pid_ > 0) {
      ::kill(pid_, SIGTERM);
      ::waitpid(pid_, nullptr, 0);
    }
    if (output_fd_ >= 0) ::close(output_fd_);
  }
  Qemu(const Qemu&) = delete;
  Qemu& operator=(const Qemu&) = delete;
  [[nodiscard]] const std::string& pty() const { return path_; }

 private:
  pid_t pid_ = -1;
  int output_fd_ = -1;
  int holder_ = -1;
  std::string path_;
};

class QemuBoardTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    const char* image = std::getenv("BEELOOP_QEMU_FIRMWARE");
    if (image == nullptr || !fs::exists(image)) return;
    qemu_ = new Qemu(image);
  }
  static void TearDownTestSuite() {
    delete qemu_;
    qemu_ = nullptr;
  }
  void SetUp() override {
    if (qemu_ == nullptr) {
      GTEST_SKIP() << "BEELOOP_QEMU_FIRMWARE names no image: run scripts/beeloop.sh qemu";
    }
  }
  CommandResult Beeloop(const std::string& args) {
    return beeloop::testing::RunCommand(BEELOOP_CLI, args);
  }
  /// The board plugins' keys for the QEMU board, in `slot`. QEMU takes the
  /// host's bytes at about 16 KiB/s: a 32 x 32 frame's flow answers in ~60 ms,
  /// so the runs below are short, at 32 px, with the flow gains from the
  /// configuration (the calibration pans would send ~150 frames more).
  static std::string OnQemu(const std::string& slot) {
    return fmt::format(
        "--set {0}.transport=serial --set {0}.device={1} --set {0}.connect_timeout_s=5 "
        "--set {0}.{2}=2",
        slot, qemu_->pty(), slot == "flow" ? "flow_timeout_s" : "command_timeout_s");
  }
  static Qemu* qemu_;
  const beeloop::testing::TempDir dir_{"qemu"};
};
Qemu* QemuBoardTest::qemu_ = nullptr;

TEST_F(QemuBoardTest, TheArmBinaryAnswersTheProbe) {
  const CommandResult r = Beeloop(fmt::format(
      "hardware probe configs/hover_hwil_emulated.yaml --set sensor.transport=serial "
      "--set sensor.device={} --set sensor.display=none --set sensor.connect_timeout_s=5 "
      "--frames 3",
      qemu_->pty()));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_THAT(r.output, HasSubstr("board: qemu-mps2-an386, firmware 0.3.0"));
  EXPECT_THAT(r.output, HasSubstr("chip probe: answered"));
  // The painted stack (start-up code) reports a mark: used, and less than its room.
  std::smatch m;
  const std::regex stack("board stack: ([0-9]+) of ([0-9]+) bytes");
  ASSERT_TRUE(std::regex_search(r.output, m, stack)) << r.output;
  EXPECT_GT(std::stoul(m[1]), 0u);
  EXPECT_LT(std::stoul(m[1]), std::stoul(m[2]));
}

// A short hover run whose flow the ARM binary computes, then its recorded
// frames through the host-compiled core (`beeloop replay`): the same flow,
// bit for bit, at every tick.
TEST_F(QemuBoardTest, TheArmBinarysFlowIsTheHostCompiledCoresBitForBit) {
  const fs::path run = dir_.path() / "arm";
  for (const char* algorithm : {"image_interpolation", "lucas_kanade"}) {
    const CommandResult r = Beeloop(fmt::format(
        "run configs/hover.yaml -o '{}' -q --set run.plot=false --set run.duration_s=0.5 "
        "--set sensor.resolution_px=32 --set run.record_frames=true --set flow.plugin=board_flow "
        "--set flow.algorithm={} --set controller.flow_gain=config {}",
        run.string(), algorithm, OnQemu("flow")));
    ASSERT_EQ(r.exit_code, 0) << r.output;
    const std::string meta = ReadFile(run / "metadata.json");
    EXPECT_THAT(meta, HasSubstr("\"board\": \"qemu-mps2-an386\""));
    EXPECT_EQ(JsonNumber(meta, "flows_lost"), 0);
    // Under -icount the board counts each flow's instructions.
    int counted = 0;
    const auto columns = ReadCsvColumns(run / "timeseries.csv");
    for (const double cycles : columns.at("flow_cycles")) {
      if (std::isnan(cycles)) continue;  // the first frame's: no pair yet
      EXPECT_GT(cycles, 1000) << algorithm;
      ++counted;
    }
    EXPECT_EQ(counted, 49) << algorithm;
    // The cost model's instructions per frame (board_flow's, from
    // docs/data/board_instructions.csv), which a board that counts nothing
    // (the emulated one) is priced by, are the ARM binary's own, within 3 %.
    EXPECT_THAT(meta, HasSubstr("the board's instruction count x cycles_per_instruction"));
    const fs::path emulated = dir_.path() / "emulated";
    const CommandResult e = Beeloop(fmt::format(
        "run configs/hover.yaml -o '{}' -q --set run.plot=false --set run.duration_s=0.1 "
        "--set sensor.resolution_px=32 --set flow.plugin=board_flow --set flow.algorithm={} "
        "--set flow.transport=emulated --set controller.flow_gain=config",
        emulated.string(), algorithm));
    ASSERT_EQ(e.exit_code, 0) << e.output;
    const std::string model_meta = ReadFile(emulated / "metadata.json");
    ASSERT_THAT(model_meta, HasSubstr("measured model (docs/data/board_instructions.csv)"));
    const double model = JsonNumber(model_meta, "cycles_per_frame");
    EXPECT_NEAR(JsonNumber(meta, "cycles_per_frame"), model, 0.03 * model) << algorithm;
    // The replay's board is the host-compiled core (the run's config names
    // QEMU's pty, which is still open).
    const fs::path host = run / "host";
    const CommandResult replay = Beeloop(fmt::format(
        "replay '{}' -o '{}' --set flow.transport=emulated", run.string(), host.string()));
    ASSERT_EQ(replay.exit_code, 0) << replay.output;
    EXPECT_THAT(ReadFile(host / "config.yaml"), Not(HasSubstr("transport: \"serial\"")));
    const std::string summary = ReadFile(host / "replay.json");
    EXPECT_EQ(JsonNumber(summary, "fresh_frames"), 50);
    EXPECT_EQ(JsonNumber(summary, "max_flow_difference_px_per_s"), 0) << algorithm;
    fs::remove_all(run);
  }
}

// Both slots on the ARM binary over its one UART: it flies the hover job,
// and its single-precision commands are the host-compiled core's, bit for bit.
TEST_F(QemuBoardTest, TheHoverLawRunsOnTheArmBinary) {
  const fs::path run = dir_.path() / "hover";
  const CommandResult r = Beeloop(fmt::format(
      "run configs/hover.yaml -o '{}' -q --set run.plot=false --set run.duration_s=0.5 "
      "--set sensor.resolution_px=32 --set run.record_frames=true --set flow.plugin=board_flow "
      "--set controller.plugin=board_hover --set controller.flow_gain=config {} {}",
      run.string(), OnQemu("flow"), OnQemu("controller")));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const std::string meta = ReadFile(run / "metadata.json");
  EXPECT_EQ(JsonNumber(meta, "commands"), 50);
  EXPECT_EQ(JsonNumber(meta, "commands_lost"), 0);
  EXPECT_EQ(JsonNumber(meta, "link_flows"), 50);  // one link for both slots
  // The step's instructions, counted by the binary, are the model's (what a
  // board that counts nothing, the emulated one, is priced by) within 80.
  const fs::path emulated = dir_.path() / "hover_emulated";
  const CommandResult e = Beeloop(
      fmt::format("run configs/hover.yaml -o '{}' -q --set run.plot=false --set run.duration_s=0.1 "
                  "--set sensor.resolution_px=32 --set controller.plugin=board_hover "
                  "--set controller.transport=emulated --set controller.flow_gain=config",
                  emulated.string()));
  ASSERT_EQ(e.exit_code, 0) << e.output;
  EXPECT_NEAR(JsonNumber(meta, "cycles_per_step"),
              JsonNumber(ReadFile(emulated / "metadata.json"), "cycles_per_step"), 80 * 1.5);
  const fs::path host = run / "host";
  const CommandResult replay =
      Beeloop(fmt::format("replay '{}' -o '{}' --controller --set flow.transport=emulated "
                          "--set controller.transport=emulated",
                          run.string(), host.string()));
  ASSERT_EQ(replay.exit_code, 0) << replay.output;
  EXPECT_THAT(ReadFile(host / "config.yaml"), Not(HasSubstr("transport: \"serial\"")));
  const std::string summary = ReadFile(host / "replay.json");
  EXPECT_EQ(JsonNumber(summary, "max_flow_difference_px_per_s"), 0);
  EXPECT_EQ(JsonNumber(summary, "max_thrust_difference_N"), 0);
  EXPECT_EQ(JsonNumber(summary, "max_torque_difference_Nm"), 0);
}

}  // namespace
