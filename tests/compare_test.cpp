// `beeloop compare` as a user drives it: short real runs through the whole
// loop (Lucas-Kanade and Image Interpolation, as Fig. 10 sets two sensing
// paths side by side), the figure and table they give, and the bad inputs.
// The expected numbers are computed here from the runs' own metrics.json and
// timeseries.csv, not taken from the tool.

#include <fmt/format.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <optional>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

#include "beeloop/testing/files.hpp"
#include "beeloop/testing/run_command.hpp"
#include "beeloop/testing/temp_dir.hpp"

namespace {

namespace fs = std::filesystem;
using beeloop::testing::CommandResult;
using beeloop::testing::ReadFile;
using beeloop::testing::TempDir;
using ::testing::AllOf;
using ::testing::HasSubstr;

/// `beeloop ARGS`: exit code and everything it printed.
CommandResult Beeloop(const std::string& args) {
  return beeloop::testing::RunCommand(BEELOOP_CLI, args);
}

fs::path SourceDir() {
  const char* dir = std::getenv("BEELOOP_SOURCE_DIR");
  return dir ? fs::path(dir) : fs::current_path();
}

std::vector<std::string> Split(const std::string& line, char separator) {
  std::vector<std::string> fields;
  std::stringstream in(line);
  std::string field;
  while (std::getline(in, field, separator)) fields.push_back(field);
  if (!line.empty() && line.back() == separator) fields.emplace_back();
  return fields;
}

/// A CSV without quoted fields as rows of named fields.
std::vector<std::map<std::string, std::string>> ReadCsv(const fs::path& path) {
  std::stringstream in(ReadFile(path));
  std::string line;
  std::getline(in, line);
  const std::vector<std::string> header = Split(line, ',');
  std::vector<std::map<std::string, std::string>> rows;
  while (std::getline(in, line)) {
    const std::vector<std::string> fields = Split(line, ',');
    EXPECT_EQ(fields.size(), header.size()) << path << ": " << line;
    std::map<std::string, std::string> row;
    for (std::size_t i = 0; i < header.size() && i < fields.size(); ++i) row[header[i]] = fields[i];
    rows.push_back(row);
  }
  return rows;
}

/// A number of metrics.json, nullopt for null (never converged).
std::optional<double> JsonNumber(const fs::path& path, const std::string& key) {
  const std::string text = ReadFile(path);
  std::smatch m;
  EXPECT_TRUE(std::regex_search(text, m, std::regex("\"" + key + "\": ([^,\\n]+)")))
      << path << " has no " << key;
  if (m.empty() || m[1] == "null") return std::nullopt;
  return std::stod(m[1]);
}

/// RMS of `column` of run b minus run a, both on one time grid.
double RmsDifference(const fs::path& a, const fs::path& b, const std::string& column) {
  const auto rows_a = ReadCsv(a / "timeseries.csv"), rows_b = ReadCsv(b / "timeseries.csv");
  EXPECT_EQ(rows_a.size(), rows_b.size());
  double sum = 0;
  for (std::size_t i = 0; i < rows_a.size() && i < rows_b.size(); ++i) {
    EXPECT_EQ(rows_a[i].at("t_s"), rows_b[i].at("t_s"));
    const double d = std::stod(rows_b[i].at(column)) - std::stod(rows_a[i].at(column));
    sum += d * d;
  }
  return std::sqrt(sum / static_cast<double>(rows_a.size()));
}

/// Three short real runs through the CLI, made once per test program: LK,
/// Image Interpolation, and LK recorded every other tick (another time grid).
/// The gust starts at 0.5 s so that it acts and the runs converge in 6 s.
class CompareRealRunsTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = std::make_unique<TempDir>("compare");
    const std::string common = fmt::format(
        "run '{}' --set run.duration_s=6 --set environment.wind_start_s=0.5 "
        "--set sensor.resolution_px=32 --set sensor.supersample=2 --set run.plot=false -q "
        // The one-gain estimator: at 32 px LK's per-frame rotational response
        // jumps with its valid-pixel mask, and the per-pixel estimate does not
        // settle within these 6 s (the true velocity does; docs/control.md).
        "--set controller.derotation=calibrated",
        (SourceDir() / "configs" / "hover.yaml").string());
    for (const auto& [name, extra] : std::vector<std::pair<std::string, std::string>>{
             {"lk", "--set flow.plugin=lucas_kanade"},
             {"ii", "--set flow.plugin=image_interpolation"},
             {"lk_coarse", "--set flow.plugin=lucas_kanade --set run.record_every=2"}}) {
      const CommandResult r =
          Beeloop(fmt::format("{} {} -o '{}'", common, extra, (*dir_ / name).string()));
      ASSERT_EQ(r.exit_code, 0) << name << ": " << r.output;
    }
  }
  static void TearDownTestSuite() { dir_.reset(); }

  static fs::path Run(const std::string& name) { return *dir_ / name; }

  static inline std::unique_ptr<TempDir> dir_;
  const TempDir out_{"compare_out"};
};

TEST_F(CompareRealRunsTest, WritesTheFigureAndATableOfDifferencesFromTheFirstRun) {
  const fs::path png = out_ / "figure" / "compare.png", csv = out_ / "compare.csv";
  const CommandResult r =
      Beeloop(fmt::format("compare '{}' '{}' -o '{}' --csv '{}'", Run("lk").string(),
                          Run("ii").string(), png.string(), csv.string()));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  // Default labels: the folder's name and its sensor plugin; the table on stdout.
  EXPECT_THAT(r.output, AllOf(HasSubstr("lk (virtual_firefly)"), HasSubstr("ii (virtual_firefly)"),
                              HasSubstr("completed")));

  const std::string image = ReadFile(png);
  EXPECT_EQ(image.substr(0, 8), std::string("\x89PNG\r\n\x1a\n", 8));
  EXPECT_GT(image.size(), 10000u);  // a drawn figure, not an empty canvas
  // Written atomically: nothing but the final files is left beside them.
  EXPECT_EQ(std::distance(fs::directory_iterator(png.parent_path()), fs::directory_iterator()), 1);
  EXPECT_EQ(std::distance(fs::directory_iterator(out_.path()), fs::directory_iterator()), 2);

  const auto rows = ReadCsv(csv);
  ASSERT_EQ(rows.size(), 2u);
  EXPECT_EQ(rows[0].at("label"), "lk (virtual_firefly)");
  EXPECT_EQ(rows[1].at("label"), "ii (virtual_firefly)");
  EXPECT_EQ(rows[1].at("folder"), Run("ii").string());
  EXPECT_EQ(rows[1].at("sensor_plugin"), "virtual_firefly");
  EXPECT_EQ(rows[1].at("status"), "completed");
  for (const std::string key : {"max_abs_velocity_mps", "convergence_time_s",
                                "max_abs_velocity_estimate_mps", "convergence_time_estimate_s"}) {
    SCOPED_TRACE(key);
    const std::optional<double> first = JsonNumber(Run("lk") / "metrics.json", key);
    const std::optional<double> second = JsonNumber(Run("ii") / "metrics.json", key);
    ASSERT_TRUE(first && second) << "the runs are made to converge";
    EXPECT_DOUBLE_EQ(std::stod(rows[1].at(key)), *second);
    EXPECT_DOUBLE_EQ(std::stod(rows[1].at("diff_" + key)), *second - *first);
    EXPECT_EQ(std::stod(rows[0].at("diff_" + key)), 0.0);
  }
  EXPECT_NE(std::stod(rows[1].at("diff_max_abs_velocity_mps")), 0.0);  // LK and II do differ
}

TEST_F(CompareRealRunsTest, RmsDifferenceIsOverMatchedTimesAndNotAvailableOnAnotherGrid) {
  const fs::path csv = out_ / "compare.csv";
  const CommandResult r = Beeloop(
      fmt::format("compare '{}' '{}' '{}' '{}' -o '{}' --csv '{}' --labels first,same,other,coarse",
                  Run("lk").string(), Run("lk").string(), Run("ii").string(),
                  Run("lk_coarse").string(), (out_ / "compare.png").string(), csv.string()));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const auto rows = ReadCsv(csv);
  ASSERT_EQ(rows.size(), 4u);
  EXPECT_EQ(rows[2].at("label"), "other");
  // A run against itself: no difference at all.
  EXPECT_EQ(std::stod(rows[1].at("rms_diff_Xdot_mps")), 0.0);
  EXPECT_EQ(std::stod(rows[1].at("rms_diff_est_Xdot_mps")), 0.0);
  // II against LK: the RMS computed here from the two time series.
  for (const std::string column : {"Xdot_mps", "est_Xdot_mps"}) {
    const double expected = RmsDifference(Run("lk"), Run("ii"), column);
    EXPECT_GT(expected, 0.0);
    EXPECT_NEAR(std::stod(rows[2].at("rms_diff_" + column)), expected, 1e-12);
  }
  // Recorded every other tick: the rows do not match by t_s.
  EXPECT_EQ(rows[3].at("rms_diff_Xdot_mps"), "n/a");
  EXPECT_EQ(rows[3].at("rms_diff_est_Xdot_mps"), "n/a");
  // ...but its metrics are the same run's: no difference.
  EXPECT_EQ(std::stod(rows[3].at("diff_max_abs_velocity_mps")), 0.0);
}

/// Hand-made run folders for the bad inputs: a finished run of three rows
/// that compares fine, so each test breaks exactly one thing.
class CompareBadInputTest : public ::testing::Test {
 protected:
  fs::path WriteRun(const std::string& name,
                    const std::string& header =
                        "t_s,X_m,Z_m,Xdot_mps,Zdot_mps,est_Xdot_mps,est_Zdot_mps,wind_X_mps") {
    const fs::path run = dir_ / name;
    fs::create_directories(run);
    std::ofstream(run / "timeseries.csv") << header << "\n"
                                          << "0,0,0.5,0,0,0,0,0\n"
                                          << "0.01,0.001,0.5,0.1,0,0.12,0,1\n"
                                          << "0.02,0.002,0.5,0.05,0,0.04,0,1\n";
    std::ofstream(run / "metrics.json")
        << R"({"status": "completed", "metrics_axis": "x", "max_abs_velocity_mps": 0.1,)"
        << R"( "convergence_time_s": null, "max_abs_velocity_estimate_mps": 0.12,)"
        << R"( "convergence_time_estimate_s": null})";
    std::ofstream(run / "metadata.json")
        << R"({"components": {"sensor": {"plugin": "virtual_firefly", "details": {}}}})";
    return run;
  }
  CommandResult Compare(const fs::path& a, const fs::path& b, const std::string& extra = "") {
    return Beeloop(fmt::format("compare '{}' '{}' -o '{}' {}", a.string(), b.string(),
                               (dir_ / "compare.png").string(), extra));
  }
  const TempDir dir_{"compare_bad"};
};

TEST_F(CompareBadInputTest, TheHandMadeRunsCompareFine) {
  const CommandResult r =
      Compare(WriteRun("a"), WriteRun("b"), "--csv '" + (dir_ / "t.csv").string() + "'");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const auto rows = ReadCsv(dir_ / "t.csv");
  ASSERT_EQ(rows.size(), 2u);
  EXPECT_EQ(rows[1].at("convergence_time_s"), "n/a");  // null in metrics.json
  EXPECT_EQ(rows[1].at("diff_convergence_time_s"), "n/a");
  EXPECT_EQ(rows[1].at("rms_diff_Xdot_mps"), "0");
}

TEST_F(CompareBadInputTest, AMissingFolderIsBadInputNamingIt) {
  const fs::path missing = dir_ / "no_such_run";
  const CommandResult r = Compare(WriteRun("a"), missing);
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_THAT(r.output, AllOf(HasSubstr(missing.string()), HasSubstr("expected a run folder")));
  EXPECT_FALSE(fs::exists(dir_ / "compare.png"));
}

TEST_F(CompareBadInputTest, AnIncompleteFolderIsBadInputNamingIt) {
  const fs::path killed = WriteRun("killed");
  std::ofstream(killed / "incomplete.json") << R"({"status": "running", "pid": 1})";
  CommandResult r = Compare(WriteRun("a"), killed);
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_THAT(r.output, AllOf(HasSubstr(killed.string()), HasSubstr("incomplete.json")));

  const fs::path unfinished = WriteRun("unfinished");
  fs::remove(unfinished / "metrics.json");
  r = Compare(unfinished, WriteRun("a"));
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_THAT(r.output, HasSubstr((unfinished / "metrics.json").string()));
  EXPECT_FALSE(fs::exists(dir_ / "compare.png"));
}

TEST_F(CompareBadInputTest, AMissingColumnIsBadInputNamingFileAndColumn) {
  const fs::path run =
      WriteRun("old", "t_s,X_m,Z_m,Xdot_mps,Zdot_mps,estimate,est_Zdot_mps,wind_X_mps");
  const CommandResult r = Compare(WriteRun("a"), run);
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_THAT(r.output, AllOf(HasSubstr((run / "timeseries.csv").string()),
                              HasSubstr("'est_Xdot_mps'"), HasSubstr("found only")));
}

TEST_F(CompareBadInputTest, AValueThatIsNotANumberIsBadInputNamingLineAndColumn) {
  const fs::path run = WriteRun("bad_value");
  std::ofstream(run / "timeseries.csv", std::ios::app) << "0.03,0,0.5,fast,0,0,0,1\n";
  const CommandResult r = Compare(WriteRun("a"), run);
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_THAT(r.output, AllOf(HasSubstr((run / "timeseries.csv").string() + ":5"),
                              HasSubstr("'Xdot_mps'"), HasSubstr("found 'fast'")));
}

TEST_F(CompareBadInputTest, LabelsMustBeOnePerRun) {
  const CommandResult r = Compare(WriteRun("a"), WriteRun("b"), "--labels only_one");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_THAT(r.output, HasSubstr("expected 2 labels (one per run folder), found 1"));
}

TEST_F(CompareBadInputTest, AFigureThatCannotBeDrawnIsAFailureAfterTheTable) {
  // A Python that fails stands in for a broken matplotlib.
  ASSERT_EQ(::setenv("BEELOOP_PYTHON", "false", 1), 0);
  const fs::path csv = dir_ / "t.csv";
  const CommandResult r = Compare(WriteRun("a"), WriteRun("b"), "--csv '" + csv.string() + "'");
  ::unsetenv("BEELOOP_PYTHON");
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_THAT(r.output, HasSubstr("figure not drawn"));
  EXPECT_TRUE(fs::exists(csv));  // the table does not depend on the figure
  EXPECT_FALSE(fs::exists(dir_ / "compare.png"));
}

}  // namespace
