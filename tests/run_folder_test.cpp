// A run folder is a transaction (core/include/beeloop/core/run_folder.hpp):
// checked and locked before any work, written beside the old run and put in
// its place only at the end; signals end a run with everything written; a
// real-time run that misses its deadlines says so.

#include "beeloop/core/run_folder.hpp"

#include <fmt/format.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <set>
#include <thread>

#include "beeloop/core/errors.hpp"
#include "beeloop/testing/files.hpp"
#include "beeloop/testing/run_command.hpp"
#include "beeloop/testing/temp_dir.hpp"

namespace {

namespace fs = std::filesystem;
using beeloop::testing::CommandResult;
using beeloop::testing::ReadFile;
using ::testing::AllOf;
using ::testing::HasSubstr;
using ::testing::Not;

std::set<std::string> Names(const fs::path& dir) {
  std::set<std::string> names;
  for (const auto& e : fs::directory_iterator(dir)) names.insert(e.path().filename().string());
  return names;
}

class RunFolderTest : public ::testing::Test {
 protected:
  CommandResult Beeloop(const std::string& args) {
    return beeloop::testing::RunCommand(BEELOOP_CLI, args);
  }
  const beeloop::testing::TempDir dir_{"run_folder"};
};

TEST_F(RunFolderTest, UnusableFoldersAreNamedBeforeAnyWork) {
  const fs::path file = dir_.path() / "a_file";
  std::ofstream(file) << "x";
  EXPECT_THAT(beeloop::RunFolderProblem(file).value_or(""), HasSubstr("is not a folder"));
  EXPECT_THAT(beeloop::RunFolderProblem(file / "run").value_or(""), HasSubstr("is not a folder"));
  EXPECT_THAT(beeloop::RunFolderProblem(dir_.path() / std::string(300, 'n')).value_or(""),
              HasSubstr("bytes: expected at most"));
  fs::path deep = dir_.path();
  for (int i = 0; i < 40; ++i) deep /= std::string(120, 'd');
  EXPECT_THAT(beeloop::RunFolderProblem(deep).value_or(""), HasSubstr("PATH_MAX"));
  EXPECT_FALSE(beeloop::RunFolderProblem(dir_.path() / "new" / "run").has_value());
  EXPECT_FALSE(fs::exists(dir_.path() / "new"));  // checking creates nothing

  // Through the command line: exit 2 from `validate` and from `run`, and the
  // run does no work (no calibration, no staging folder).
  for (const char* command : {"validate", "run"}) {
    SCOPED_TRACE(command);
    const CommandResult r = Beeloop(fmt::format(
        "{} configs/hover.yaml --set 'run.output_dir=\"{}\"'", command, (file / "run").string()));
    EXPECT_EQ(r.exit_code, 2) << r.output;
    EXPECT_THAT(r.output, AllOf(HasSubstr("run.output_dir"), HasSubstr("is not a folder")));
  }
}

TEST_F(RunFolderTest, ASecondWriterOfTheSameFolderIsRefused) {
  const fs::path run = dir_.path() / "locked";
  beeloop::RunFolder first(run);
  try {
    beeloop::RunFolder second(run);
    FAIL() << "expected ConfigError";
  } catch (const beeloop::ConfigError& e) {
    EXPECT_THAT(e.what(),
                AllOf(HasSubstr("another run"), HasSubstr(fmt::format("process {}", ::getpid()))));
  }
}

TEST_F(RunFolderTest, CommitReplacesTheOldRunWhole) {
  const fs::path run = dir_.path() / "replaced";
  fs::create_directories(run);
  std::ofstream(run / "metrics.json") << "old";
  std::ofstream(run / "plot.png") << "old";
  {
    beeloop::RunFolder folder(run);
    EXPECT_EQ(folder.staging(), dir_.path() / "replaced.partial");
    std::ofstream(folder.staging() / "metrics.json") << "new";
    // Until the commit, readers see the old run whole.
    EXPECT_EQ(ReadFile(run / "metrics.json"), "old");
    folder.Commit();
  }
  EXPECT_EQ(Names(run), (std::set<std::string>{"metrics.json"}));
  EXPECT_EQ(ReadFile(run / "metrics.json"), "new");
  EXPECT_FALSE(fs::exists(dir_.path() / "replaced.partial"));
}

TEST_F(RunFolderTest, AKilledRunsRowsAreMovedAsideByTheNextRun) {
  const fs::path run = dir_.path() / "killed";
  {
    beeloop::RunFolder folder(run);
    std::ofstream(folder.staging() / "timeseries.partial.csv") << "t_s\n0\n";
    // No Commit: as if killed.
  }
  {
    beeloop::RunFolder next(run);
    EXPECT_THAT(next.note(), AllOf(HasSubstr("killed run into this folder were moved to"),
                                   HasSubstr("killed.killed")));
    EXPECT_THAT(next.note(), Not(HasSubstr("in place of")));
    EXPECT_EQ(ReadFile(dir_.path() / "killed.killed" / "timeseries.partial.csv"), "t_s\n0\n");
    EXPECT_TRUE(Names(next.staging()).empty());
    std::ofstream(next.staging() / "timeseries.partial.csv") << "t_s\n1\n";
    std::ofstream(next.staging() / beeloop::kIncompleteMarker) << R"({"status": "running"})";
  }
  // Killed again: the older killed run's rows are replaced, and the note says so.
  beeloop::RunFolder third(run);
  EXPECT_THAT(third.note(), HasSubstr("(in place of the older killed run's there)"));
  EXPECT_EQ(ReadFile(dir_.path() / "killed.killed" / "timeseries.partial.csv"), "t_s\n1\n");
}

TEST_F(RunFolderTest, AFailedRunsRowsAreMovedAsideAsFailed) {
  const fs::path run = dir_.path() / "broken";
  for (const char* marker : {R"({"status": "failed", "message": "disk full"})", "", "renamed"}) {
    SCOPED_TRACE(marker);
    {
      beeloop::RunFolder folder(run);
      std::ofstream(folder.staging() / "timeseries.partial.csv") << "t_s\n0\n";
      if (std::string(marker) == "renamed") {
        // A disk too full for the "failed" marker: the running one was renamed.
        std::ofstream(folder.staging() / beeloop::kFailedMarker) << R"({"status": "running"})";
      } else if (*marker != 0) {
        std::ofstream(folder.staging() / beeloop::kIncompleteMarker) << marker;
      } else {
        // No marker but the finished files: it failed to take its name.
        std::ofstream(folder.staging() / "metrics.json") << "{}";
      }
    }
    beeloop::RunFolder next(run);
    EXPECT_THAT(next.note(), AllOf(HasSubstr("failed run into this folder were moved to"),
                                   HasSubstr((dir_.path() / "broken.failed").string())));
    EXPECT_FALSE(fs::exists(dir_.path() / "broken.killed"));
    EXPECT_EQ(ReadFile(dir_.path() / "broken.failed" / "timeseries.partial.csv"), "t_s\n0\n");
    next.Abandon();  // as a run that fails before its first tick
    EXPECT_FALSE(fs::exists(next.staging()));
    EXPECT_FALSE(fs::exists(run));
  }
}

// A rerun that fails while writing (here the file-size limit stands in for a
// full disk: writes past it fail with EFBIG) leaves the earlier run as it was.
TEST_F(RunFolderTest, ARerunThatFailsWritingLeavesTheEarlierRunWhole) {
  const fs::path run = dir_.path() / "full_disk";
  ASSERT_EQ(Beeloop(fmt::format("run configs/hover.yaml -q -o '{}' --set run.duration_s=2 "
                                "--set run.plot=false",
                                run.string()))
                .exit_code,
            0);
  const std::string metrics = ReadFile(run / "metrics.json");
  const std::string series = ReadFile(run / "timeseries.csv");
  // ulimit -f counts 512-byte blocks in dash: 64 KiB, well short of 10 s of rows.
  const CommandResult r = beeloop::testing::RunCommand(
      "/bin/sh", fmt::format("-c \"trap '' XFSZ; ulimit -f 128; exec '{}' run configs/hover.yaml "
                             "-q -o '{}' --set run.duration_s=10 --set run.plot=false\"",
                             BEELOOP_CLI, run.string()));
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_THAT(r.output, HasSubstr("File too large"));
  EXPECT_EQ(ReadFile(run / "metrics.json"), metrics);
  EXPECT_EQ(ReadFile(run / "timeseries.csv"), series);
  EXPECT_EQ(Names(run), (std::set<std::string>{"config.yaml", "metadata.json", "metrics.json",
                                               "timeseries.csv"}));
  // Its rows stay in the staging folder, marked as a failed run's; the next
  // run moves them to full_disk.failed and says so.
  const fs::path partial = dir_.path() / "full_disk.partial";
  EXPECT_THAT(ReadFile(partial / beeloop::kIncompleteMarker),
              AllOf(HasSubstr("\"status\": \"failed\""), HasSubstr("File too large")));
  const CommandResult next = Beeloop(fmt::format(
      "run configs/hover.yaml -o '{}' --set run.duration_s=1 --set run.plot=false", run.string()));
  EXPECT_EQ(next.exit_code, 0) << next.output;
  EXPECT_THAT(next.output, HasSubstr(fmt::format("failed run into this folder were moved to {}",
                                                 (dir_.path() / "full_disk.failed").string())));
  EXPECT_TRUE(fs::exists(dir_.path() / "full_disk.failed" / beeloop::kIncompleteMarker));
}

// SIGINT, SIGTERM and SIGHUP end the run at a tick boundary, with the folder
// complete and the shell's exit status for the signal.
TEST_F(RunFolderTest, ASignalEndsTheRunWithEverythingWritten) {
  for (const auto& [sig, name] :
       {std::pair{SIGINT, "SIGINT"}, std::pair{SIGTERM, "SIGTERM"}, std::pair{SIGHUP, "SIGHUP"}}) {
    SCOPED_TRACE(name);
    const fs::path run = dir_.path() / name;
    const pid_t pid = ::fork();
    ASSERT_GE(pid, 0);
    if (pid == 0) {
      // Real time, so that the run is still going when the signal comes.
      ::execl(BEELOOP_CLI, BEELOOP_CLI, "run", "configs/hover.yaml", "-q", "-o", run.c_str(),
              "--set", "run.clock=real_time", "--set", "run.plot=false", "--set",
              "run.calibration_duration_s=0.05", nullptr);
      ::_exit(127);
    }
    // Wait until the run is under way: its staging folder holds rows.
    const fs::path rows = dir_.path() / (std::string(name) + ".partial") / "timeseries.partial.csv";
    for (int i = 0; i < 600 && !(fs::exists(rows) && fs::file_size(rows) > 0); ++i) {
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
    ::kill(pid, sig);
    int status = 0;
    ASSERT_EQ(::waitpid(pid, &status, 0), pid);
    ASSERT_TRUE(WIFEXITED(status));
    EXPECT_EQ(WEXITSTATUS(status), 128 + sig);
    const std::string metrics = ReadFile(run / "metrics.json");
    EXPECT_THAT(metrics, AllOf(HasSubstr("\"status\": \"interrupted\""),
                               HasSubstr(fmt::format("{} received at t = ", name))));
    EXPECT_FALSE(fs::exists(run / "incomplete.json"));
    const std::string series = ReadFile(run / "timeseries.csv");
    EXPECT_GT(std::count(series.begin(), series.end(), '\n'), 2);
    EXPECT_EQ(series.back(), '\n');  // whole rows only
    EXPECT_FALSE(fs::exists(dir_.path() / (std::string(name) + ".partial")));
  }
}

// A loop rate the machine cannot hold in real time: a 100 us period for a
// tick that renders and integrates a 128 x 128 px image (about 1 ms here,
// still more than 100 us on a GPU: the read-back alone is longer).
TEST_F(RunFolderTest, ARealTimeRunThatMissesItsDeadlinesSaysSo) {
  const std::string common = fmt::format(
      "run configs/hover.yaml -q --set run.clock=real_time --set run.loop_rate_hz=10000 "
      "--set run.plant_rate_hz=10000 --set run.duration_s=0.05 --set run.plot=false "
      "--set sensor.resolution_px=128 "
      "--set run.calibration_duration_s=0.01");
  // Not hardware: the default policy warns and the run completes.
  CommandResult r = Beeloop(fmt::format("{} -o '{}'", common, (dir_.path() / "warn").string()));
  EXPECT_EQ(r.exit_code, 0) << r.output;
  EXPECT_THAT(r.output, HasSubstr("did not keep real time"));
  EXPECT_THAT(ReadFile(dir_.path() / "warn" / "metrics.json"),
              HasSubstr("\"status\": \"completed\""));
  // fail: a distinct status and exit 1 (the default for hardware runs).
  r = Beeloop(fmt::format("{} -o '{}' --set run.deadline_policy=fail", common,
                          (dir_.path() / "fail").string()));
  EXPECT_EQ(r.exit_code, 1) << r.output;
  const std::string metrics = ReadFile(dir_.path() / "fail" / "metrics.json");
  EXPECT_THAT(metrics,
              AllOf(HasSubstr("\"status\": \"missed_deadlines\""), HasSubstr("ended after their")));
}

}  // namespace
