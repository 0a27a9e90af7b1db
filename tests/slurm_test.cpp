// `beeloop sweep --slurm` on a real single-node SLURM cluster: munged,
// slurmctld and slurmd started from a temporary folder by
// tests/slurm/single_node_cluster.sh, stopped at the end. The sweep is
// configs/sweeps/quick.yaml as 4 array tasks; its merged summary must be a
// local `-j 2` run's byte for byte, also after one task is cancelled mid-run
// and the sweep resubmitted.
//
// Skipped only when BEELOOP_SKIP_SLURM_TEST is set (its value says why).

#include <fmt/format.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <regex>
#include <thread>

#include "beeloop/testing/files.hpp"
#include "beeloop/testing/run_command.hpp"
#include "beeloop/testing/temp_dir.hpp"

namespace {

namespace fs = std::filesystem;
using beeloop::testing::CommandResult;
using beeloop::testing::ReadFile;
using beeloop::testing::RunCommand;
using ::testing::HasSubstr;
using ::testing::Not;

class SlurmSweepTest : public ::testing::Test {
 protected:
  void SetUp() override {
    if (const char* why = std::getenv("BEELOOP_SKIP_SLURM_TEST"); why != nullptr) {
      std::cout << "SLURM test skipped (BEELOOP_SKIP_SLURM_TEST): " << why << "\n";
      GTEST_SKIP() << why;
    }
    started_ = true;  // before: a start that fails half-way is stopped too (stop is idempotent)
    const CommandResult r = RunCommand("tests/slurm/single_node_cluster.sh",
                                       fmt::format("start '{}'", cluster_.string()),
                                       beeloop::testing::Capture::kStdoutAndStderr);
    ASSERT_EQ(r.exit_code, 0) << r.output;
    ::setenv("SLURM_CONF", (cluster_ / "slurm.conf").c_str(), 1);
  }
  void TearDown() override {
    if (!started_) return;
    (void)std::system("scancel --user=\"$(id -un)\" >/dev/null 2>&1");
    (void)RunCommand("tests/slurm/single_node_cluster.sh",
                     fmt::format("stop '{}'", cluster_.string()));
  }

  static CommandResult Beeloop(const std::string& args) { return RunCommand(BEELOOP_CLI, args); }
  static CommandResult Shell(const std::string& command) {
    return RunCommand("/bin/sh", "-c " + ShellQuote(command));
  }
  static std::string ShellQuote(const std::string& s) {
    // Appended piece by piece: GCC 12 warns falsely (-Wrestrict) on "'" + string.
    std::string quoted = "'";
    for (char c : s) quoted.append(c == '\'' ? std::string("'\\''") : std::string(1, c));
    return quoted.append("'");
  }

  /// `--slurm` into `dir`; returns the array and summarize job ids.
  std::pair<std::string, std::string> Submit(const fs::path& dir) {
    const CommandResult r = Beeloop(fmt::format(
        "sweep configs/sweeps/quick.yaml -o '{}' --slurm --array-tasks 4", dir.string()));
    EXPECT_EQ(r.exit_code, 0) << r.output;
    std::smatch m;
    if (!std::regex_search(r.output, m,
                           std::regex("submitted array job ([0-9]+) .* summarize job ([0-9]+)"))) {
      ADD_FAILURE() << r.output;
      return {};
    }
    return {m[1], m[2]};
  }
  /// squeue's lines for these jobs ("" once they have left the queue).
  static std::string Queued(const std::string& ids) {
    const CommandResult r = Shell(fmt::format("squeue -h -j {} -o '%i %T' 2>/dev/null", ids));
    return r.exit_code == 0 ? r.output : "";
  }
  static void WaitUntilGone(const std::string& ids) {
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::minutes(10);
    while (!Queued(ids).empty()) {
      ASSERT_LT(std::chrono::steady_clock::now(), deadline) << "jobs " << ids << " still queued";
      std::this_thread::sleep_for(std::chrono::milliseconds(200));
    }
  }

  const beeloop::testing::TempDir dir_{"slurm"};
  const fs::path cluster_ = dir_.path() / "cluster";
  bool started_ = false;
};

TEST_F(SlurmSweepTest, AnArrayOfShardsGivesTheLocalSummaryEvenAfterACancelledTask) {
  const fs::path local = dir_.path() / "local";
  CommandResult r = Beeloop(
      fmt::format("sweep configs/sweeps/quick.yaml -o '{}' -j 2 --no-plot", local.string()));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const std::string expected = ReadFile(local / "summary.csv");
  ASSERT_THAT(expected, Not(HasSubstr("not_run")));

  // The whole sweep through the cluster.
  const fs::path cluster = dir_.path() / "through_slurm";
  auto [array, summarize] = Submit(cluster);
  ASSERT_FALSE(array.empty());
  WaitUntilGone(array + "," + summarize);
  EXPECT_EQ(ReadFile(cluster / "summary.csv"), expected);
  EXPECT_TRUE(fs::exists(cluster / "fig11.png"));  // drawn by the summarize job
  EXPECT_TRUE(fs::exists(cluster / "slurm" / "array.sbatch"));
  r = Beeloop(fmt::format("sweep configs/sweeps/quick.yaml -o '{}' --status", cluster.string()));
  EXPECT_THAT(r.output, HasSubstr("done 16"));
  EXPECT_THAT(r.output, HasSubstr("none of them is queued any more"));
  // Up to date: a resubmission submits nothing.
  r = Beeloop(fmt::format("sweep configs/sweeps/quick.yaml -o '{}' --slurm --array-tasks 4",
                          cluster.string()));
  EXPECT_EQ(r.exit_code, 0) << r.output;
  EXPECT_THAT(r.output, HasSubstr("nothing to submit"));

  // Task 0 cancelled once it is running a point; the rest run to the end.
  const fs::path cancelled = dir_.path() / "cancelled";
  std::tie(array, summarize) = Submit(cancelled);
  ASSERT_FALSE(array.empty());
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::minutes(5);
  while (!fs::exists(cancelled / "logs" / "p000.log")) {
    ASSERT_LT(std::chrono::steady_clock::now(), deadline) << "task 0 never started a point";
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  r = Shell(fmt::format("scancel {}_0", array));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  WaitUntilGone(array + "," + summarize);
  const std::string partial = ReadFile(cancelled / "summary.csv");
  EXPECT_NE(partial, expected);  // shard 0's points (0, 4, 8, 12) are missing
  r = Beeloop(fmt::format("sweep configs/sweeps/quick.yaml -o '{}' --status", cancelled.string()));
  EXPECT_THAT(r.output, HasSubstr("done 12"));
  // Resubmitted: only shard 0 has work, and the result is the local one.
  r = Beeloop(fmt::format("sweep configs/sweeps/quick.yaml -o '{}' --slurm --array-tasks 4",
                          cancelled.string()));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_THAT(r.output, HasSubstr("4 of 16 points to run: 1 of 4 array tasks"));
  EXPECT_THAT(ReadFile(cancelled / "slurm" / "array.sbatch"), HasSubstr("#SBATCH --array=0\n"));
  std::smatch m;
  ASSERT_TRUE(std::regex_search(
      r.output, m, std::regex("submitted array job ([0-9]+) .* summarize job ([0-9]+)")))
      << r.output;
  WaitUntilGone(m[1].str() + "," + m[2].str());
  EXPECT_EQ(ReadFile(cancelled / "summary.csv"), expected);
}

// Bad options are refused before anything is written or submitted (no
// cluster needed).
TEST(SlurmSweepOptionsTest, BadSubmissionOptionsAreBadInput) {
  const beeloop::testing::TempDir temp{"slurm_options"};
  const fs::path dir = temp.path() / "bad";
  const auto Beeloop = [](const std::string& args) { return RunCommand(BEELOOP_CLI, args); };
  CommandResult r = Beeloop(fmt::format(
      "sweep configs/sweeps/quick.yaml -o '{}' --slurm --time 90min --print-only", dir.string()));
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_THAT(r.output, HasSubstr("--time: expected HH:MM:SS"));
  r = Beeloop(fmt::format(
      "sweep configs/sweeps/quick.yaml -o '{}' --slurm --sbatch-arg '--account lab' --print-only",
      dir.string()));
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_THAT(r.output, HasSubstr("--sbatch-arg: expected one option"));
  r = Beeloop(fmt::format("sweep configs/sweeps/quick.yaml -o '{}' --partition x", dir.string()));
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_THAT(r.output, HasSubstr("--partition requires --slurm"));
  EXPECT_FALSE(fs::exists(dir / "slurm"));
}

}  // namespace
