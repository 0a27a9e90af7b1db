// The sweep: file parsing, grid expansion and sharding against loops written
// here, and whole sweeps through the real `beeloop-sweep` and `beeloop run`.

#include "sweep.hpp"

#include <fmt/format.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <fstream>
#include <random>
#include <set>
#include <thread>

#include "beeloop/core/errors.hpp"
#include "beeloop/testing/files.hpp"
#include "beeloop/testing/run_command.hpp"
#include "beeloop/testing/temp_dir.hpp"
#include "slurm.hpp"

namespace beeloop::sweep {
namespace {

namespace fs = std::filesystem;
using ::testing::AllOf;
using ::testing::HasSubstr;
using ::testing::Not;
using ::testing::StartsWith;

using testing::ReadFile;

fs::path SourceDir() {
  const char* s = std::getenv("BEELOOP_SOURCE_DIR");
  return s ? fs::path(s) : fs::current_path();
}

class SweepTest : public ::testing::Test {
 protected:
  /// A sweep file over the repository's hover configuration.
  fs::path SweepFile(const std::string& name, const std::string& rest) {
    return temp_.Write(
        name, fmt::format("base: {}\n{}", (SourceDir() / "configs" / "hover.yaml").string(), rest));
  }
  static testing::CommandResult RunSweep(const std::string& args) {
    return testing::RunCommand(BEELOOP_SWEEP_EXE, args);
  }
  testing::TempDir temp_{"sweep"};
  const fs::path& dir_ = temp_.path();
};

TEST_F(SweepTest, GridIsEveryCombinationWithTheFirstAxisSlowest) {
  const fs::path f = SweepFile("grid.yaml",
                               "set:\n  run.duration_s: 5\naxes:\n"
                               "  flow.plugin: [lucas_kanade, image_interpolation]\n"
                               "  sensor.resolution_px: [32, 64, 128]\n"
                               "  environment.wind: [impulse, step]\n");
  const SweepSpec spec = LoadSweepFile(f);
  ASSERT_EQ(spec.axes.size(), 3u);
  EXPECT_EQ(spec.PointCount(), 12u);
  const std::vector<Point> points = ExpandGrid(spec);
  ASSERT_EQ(points.size(), 12u);
  // The same grid as three nested loops.
  std::size_t i = 0;
  for (const char* flow : {"lucas_kanade", "image_interpolation"}) {
    for (const char* res : {"32", "64", "128"}) {
      for (const char* wind : {"impulse", "step"}) {
        const Point& p = points[i];
        EXPECT_EQ(p.index, i);
        EXPECT_EQ(p.id, fmt::format("p{:03d}", i));
        EXPECT_EQ(p.overrides,
                  (std::vector<std::string>{"run.duration_s=5", std::string("flow.plugin=") + flow,
                                            std::string("sensor.resolution_px=") + res,
                                            std::string("environment.wind=") + wind}));
        ++i;
      }
    }
  }
  // Bars default to every axis.
  EXPECT_EQ(spec.bar_axes,
            (std::vector<std::string>{"flow.plugin", "sensor.resolution_px", "environment.wind"}));
}

TEST_F(SweepTest, ValuesNeedingQuotesStayOneValue) {
  const fs::path f = SweepFile("quote.yaml", "axes:\n  run.output_dir: ['a: b', plain]\n");
  const std::vector<Point> points = ExpandGrid(LoadSweepFile(f));
  ASSERT_EQ(points.size(), 2u);
  EXPECT_EQ(points[0].overrides.back(), "run.output_dir=\"a: b\"");
  EXPECT_EQ(points[1].overrides.back(), "run.output_dir=plain");
  EXPECT_EQ(points[0].labels, (std::vector<std::string>{"a: b"}));  // summary.csv text
}

// A list parameter's value, in `set` or as an axis's values: one --set each.
TEST_F(SweepTest, AListParametersValueIsOneValue) {
  const fs::path f = SweepFile(
      "lists.yaml",
      "set:\n  controller.poles_imag: [6, -6, 6, -6, 12, -12]\naxes:\n"
      "  controller.poles_real: [[-4, -4, -3, -3, -6, -6], [-8, -8, -6, -6, -12, -12]]\n");
  const std::vector<Point> points = ExpandGrid(LoadSweepFile(f));
  ASSERT_EQ(points.size(), 2u);
  EXPECT_THAT(points[0].overrides,
              ::testing::Contains("controller.poles_imag=[6, -6, 6, -6, 12, -12]"));
  EXPECT_EQ(points[1].overrides.back(), "controller.poles_real=[-8, -8, -6, -6, -12, -12]");
}

// A case axis: named cases, each a set of settings made together (how a
// sweep varies the sensor arrangement), crossed with the other axes; its
// name is the summary's column and its case names the values.
TEST_F(SweepTest, ACaseAxisMakesEachCasesSettingsTogether) {
  const fs::path f = SweepFile("cases.yaml",
                               "set:\n  run.duration_s: 5\naxes:\n"
                               "  arrangement:\n"
                               "    one: {sensor.fov_deg: 70, sensor.resolution_px: 32}\n"
                               "    base: {}\n"
                               "  environment.wind: [impulse, step]\n"
                               "plot:\n  bars: [arrangement]\n");
  const SweepSpec spec = LoadSweepFile(f);
  ASSERT_EQ(spec.axes.size(), 2u);
  EXPECT_TRUE(spec.axes[0].is_case);
  EXPECT_EQ(spec.bar_axes, (std::vector<std::string>{"arrangement"}));
  const std::vector<Point> points = ExpandGrid(spec);
  ASSERT_EQ(points.size(), 4u);
  EXPECT_EQ(points[1].overrides,
            (std::vector<std::string>{"run.duration_s=5", "sensor.fov_deg=70",
                                      "sensor.resolution_px=32", "environment.wind=step"}));
  EXPECT_EQ(points[1].labels, (std::vector<std::string>{"one", "step"}));
  EXPECT_EQ(points[2].overrides,
            (std::vector<std::string>{"run.duration_s=5", "environment.wind=impulse"}));
  EXPECT_EQ(points[2].labels, (std::vector<std::string>{"base", "impulse"}));

  const std::string base = "base: " + (SourceDir() / "configs" / "hover.yaml").string() + "\n";
  const std::vector<std::pair<std::string, std::string>> bad = {
      {base + "axes:\n  a:\n    x: {sensor.fov_deg: 70}\n    x: {}\n",
       ":5:5: axes.a: case 'x' appears twice"},
      {base + "axes:\n  a:\n    x: 3\n", ":4:8: axes.a.x: expected a mapping of SECTION.KEY"},
      {base + "axes:\n  a: {}\n", ":3:6: axes.a: a case axis"},
      {base + "axes:\n  a:\n    x: {fov_deg: 70}\n", ":4:9: expected SECTION.KEY"},
      {base + "set:\n  sensor.fov_deg: 90\naxes:\n  a:\n    x: {sensor.fov_deg: 70}\n",
       ":6:9: axes.a.x: 'sensor.fov_deg' is also under set"},
      {base + "axes:\n  sensor.fov_deg: [90]\n  a:\n    x: {sensor.fov_deg: 70}\n",
       ":5:9: axes.a.x: 'sensor.fov_deg' is also swept by axis 'sensor.fov_deg'"},
      {base + "axes:\n  a:\n    x: {sensor.fov_deg: 70}\n  sensor.fov_deg: [90]\n",
       ":5:3: axes: 'sensor.fov_deg' is also set by the cases of axis 'a'"},
      {base + "axes:\n  a:\n    x: {sensor.fov_deg: 70}\n  b:\n    y: {sensor.fov_deg: 60}\n",
       ":6:9: axes.b.y: 'sensor.fov_deg' is also swept by axis 'a'"},
  };
  for (const auto& [body, message] : bad) {
    const fs::path g = temp_.Write("bad_case.yaml", body);
    try {
      (void)LoadSweepFile(g);
      ADD_FAILURE() << "accepted: " << body;
    } catch (const ConfigError& e) {
      EXPECT_THAT(e.what(), HasSubstr(message)) << body;
    }
  }
}

TEST_F(SweepTest, BadSweepFilesNameTheLineAndWhatWasExpected) {
  struct Case {
    std::string body, message;
  };
  const std::string base = "base: " + (SourceDir() / "configs" / "hover.yaml").string() + "\n";
  const std::vector<Case> cases = {
      {base + "axes:\n  sensor.resolution_px: [32]\nextra: 1\n", ":4:1: unknown key 'extra'"},
      {"axes:\n  sensor.resolution_px: [32]\n", "missing key 'base'"},
      {"base: nowhere.yaml\naxes:\n  sensor.resolution_px: [32]\n", ":1:7: base: no such file"},
      {base, "missing key 'axes'"},
      {base + "axes:\n  resolution_px: [32]\n", ":3:3: expected SECTION.KEY"},
      {base + "axes:\n  sensors.ventral: [32]\n", ":3:3: expected sensors.NAME.KEY"},
      {base + "axes:\n  sensor.resolution_px: []\n",
       ":3:25: axes.sensor.resolution_px: expected a non-empty list"},
      {base + "axes:\n  sensor.resolution_px: 32\n",
       "expected a non-empty list of values, found '32'"},
      {base + "axes:\n  sensor.resolution_px: [32, 64, 32]\n",
       ":3:34: axes.sensor.resolution_px: value 32 appears twice"},
      {base + "axes:\n  sensor.resolution_px: [[[32, 64]]]\n",
       "expected a single value (or a list of them, for a list parameter), found a list of lists"},
      {base + "set:\n  controller.poles_real: {a: 1}\naxes:\n  sensor.resolution_px: [32]\n",
       ":3:26: set.controller.poles_real: expected a single value (or a list of them"},
      {base + "set:\n  sensor.resolution_px: 32\naxes:\n  sensor.resolution_px: [64]\n",
       "is also under set"},
      {base + "axes:\n  sensor.fov_deg: [90]\nplot:\n  panels: [sensor.resolution_px]\n",
       ":5:12: plot.panels: 'sensor.resolution_px' is not an axis"},
      {base + "axes:\n  a.x: [1]\n  b.x: [1]\n  c.x: [1]\nplot:\n  panels: [a.x, b.x, c.x]\n",
       "plot.panels: expected at most two axes"},
      {base + "axes: [1, 2\n", "YAML syntax error"},
      {base + "axes: &a\n  sensor.resolution_px: [*a]\n", "self-referencing alias"},
      // An empty mapping is named as such, with what it must hold.
      {base + "axes: {}\n",
       ":2:7: axes: expected a non-empty mapping of SECTION.KEY: [values] (at least one axis), "
       "found an empty mapping"},
      {"base: " + SourceDir().string() + "\naxes:\n  sensor.resolution_px: [32]\n",
       ":1:7: base: " + SourceDir().string() + " is a directory"},
      // What yaml-cpp alone would drop without a word.
      {base + "axes:\n  sensor.resolution_px: [32]\n---\naxes:\n  sensor.fov_deg: [90]\n",
       ":4:1: expected one YAML document, found a second one"},
      {base + "axes:\n  sensor.resolution_px: !foo [32]\n", ":3:25: expected no tag"},
      {base + "axes:\n  sensor.resolution_px: " + std::string(100, '[') + "\n",
       "expected nesting at most 64 levels deep"},
      {base + "axes:\n  sensor.resolution_px: " + std::string(5000, 'v') + "\n",
       "vvv... (5000 bytes)'"},
  };
  for (std::size_t i = 0; i < cases.size(); ++i) {
    const fs::path f = temp_.Write(fmt::format("bad{}.yaml", i), cases[i].body);
    try {
      (void)LoadSweepFile(f);
      ADD_FAILURE() << "accepted: " << cases[i].body;
    } catch (const ConfigError& e) {
      EXPECT_THAT(e.what(), HasSubstr(f.string())) << cases[i].body;
      EXPECT_THAT(e.what(), HasSubstr(cases[i].message)) << cases[i].body;
    }
  }
  // An empty file and a missing one.
  EXPECT_THROW((void)LoadSweepFile(temp_.Write("empty.yaml", "")), ConfigError);
  EXPECT_THROW((void)LoadSweepFile(dir_ / "missing.yaml"), ConfigError);
}

// A point folder read back: done, not run yet, damaged (each way a file can
// be) or interrupted; never an exception that would stop a resume.
TEST_F(SweepTest, PointFoldersReadBackAsDoneNotRunDamagedOrInterrupted) {
  const std::string metrics =
      "{\"status\": \"completed\", \"status_message\": \"\", \"max_abs_velocity_mps\": 0.25, "
      "\"convergence_time_s\": null, \"max_abs_velocity_estimate_mps\": 0.5, "
      "\"convergence_time_estimate_s\": 4.5}";
  const std::string meta = "{\"components\": {\"sensor\": {\"mass_mg\": 13.9, \"power_mW\": 2.5}}}";
  const auto folder = [&](const std::string& name, const std::optional<std::string>& m,
                          const std::optional<std::string>& md) {
    const fs::path d = dir_ / name;
    fs::create_directories(d);
    if (m) std::ofstream(d / "metrics.json") << *m;
    if (md) std::ofstream(d / "metadata.json") << *md;
    return d;
  };
  using State = PointReading::State;

  const PointReading done = ReadPoint(folder("done", metrics, meta));
  ASSERT_EQ(done.state, State::kDone) << done.problem;
  ASSERT_TRUE(done.result.has_value());
  EXPECT_EQ(done.result->status, "completed");
  EXPECT_EQ(done.result->max_abs_velocity_mps, "0.25");
  EXPECT_EQ(done.result->convergence_time_s, "nan");
  EXPECT_EQ(done.result->slot_mass_mg.front(), "13.9");
  EXPECT_TRUE(std::isnan(done.result->total_mass_mg));  // the other slots are unknown

  EXPECT_EQ(ReadPoint(folder("running", metrics, std::nullopt)).state, State::kNotRun);
  EXPECT_EQ(ReadPoint(folder("empty", std::nullopt, std::nullopt)).state, State::kNotRun);

  std::string no_field = metrics;
  no_field.erase(no_field.find("\"convergence_time_s\": null, "), 28);
  std::string interrupted = metrics;
  interrupted.replace(interrupted.find("completed"), 9, "interrupted");
  const std::vector<std::pair<std::string, std::string>> damaged = {
      {"{\"status\": \"completed\", ", "metrics.json:"},  // cut short
      {"", "metrics.json:1:1: the file is empty"},
      {"[1, 2]", "expected a JSON object, found a list"},
      {no_field, "missing key 'convergence_time_s'"},
      {std::string("{\"status\": \"x\x01\"}"), "binary byte 0x01"},
      {"{\"status\": {\"a\": 1}}", "status: expected a number or a string, found a mapping"},
  };
  for (std::size_t i = 0; i < damaged.size(); ++i) {
    const fs::path d = folder(fmt::format("damaged{}", i), damaged[i].first, meta);
    const PointReading r = ReadPoint(d);
    EXPECT_EQ(r.state, State::kDamaged) << damaged[i].first;
    EXPECT_FALSE(r.result.has_value());
    EXPECT_THAT(r.problem, HasSubstr((d / "metrics.json").string())) << r.problem;
    EXPECT_THAT(r.problem, HasSubstr(damaged[i].second)) << r.problem;
  }
  const fs::path bad_meta = folder("bad_meta", metrics, "{\"components\": [");
  EXPECT_EQ(ReadPoint(bad_meta).state, State::kDamaged);
  EXPECT_THAT(ReadPoint(bad_meta).problem, HasSubstr((bad_meta / "metadata.json").string()));
  const fs::path dir_metrics = folder("dir_metrics", std::nullopt, meta);
  fs::create_directory(dir_metrics / "metrics.json");
  EXPECT_THAT(ReadPoint(dir_metrics).problem, HasSubstr("is a directory"));

  const PointReading cut = ReadPoint(folder("interrupted", interrupted, meta));
  EXPECT_EQ(cut.state, State::kInterrupted);
  EXPECT_FALSE(cut.result.has_value());
  EXPECT_THAT(cut.problem, HasSubstr("status 'interrupted'"));
}

TEST_F(SweepTest, ShardsSplitThePointsWithoutOverlap) {
  const fs::path f = SweepFile("shard.yaml",
                               "axes:\n  sensor.resolution_px: [32, 64, 128, 256]\n"
                               "  sensor.fov_deg: [70, 90, 110]\n");
  const std::vector<Point> points = ExpandGrid(LoadSweepFile(f));
  for (std::size_t n : {1u, 2u, 5u, 12u, 13u}) {
    std::vector<int> owners(points.size(), 0);
    for (std::size_t i = 0; i < n; ++i) {
      const Shard s = ParseShard(fmt::format("{}/{}", i, n));
      for (const Point& p : points) owners[p.index] += s.Owns(p) ? 1 : 0;
    }
    for (int o : owners) EXPECT_EQ(o, 1) << n << " shards";
  }
  for (const char* bad : {"1/1", "3/2", "a/2", "1", "-1/2", "0/0", "/2", "0/", "1/2/3"}) {
    EXPECT_THROW((void)ParseShard(bad), ConfigError) << bad;
  }
}

TEST_F(SweepTest, SummaryRowsFollowTheGridAndQuoteWhatNeedsIt) {
  const fs::path f =
      SweepFile("sum.yaml", "axes:\n  run.output_dir: ['x,y', plain, 'say \"hi\"']\n");
  const SweepSpec spec = LoadSweepFile(f);
  const std::vector<Point> points = ExpandGrid(spec);
  std::vector<std::optional<PointResult>> results(3);
  PointResult r;
  r.status = "completed";
  r.max_abs_velocity_mps = "0.25";
  r.convergence_time_s = "4.5";
  r.max_abs_velocity_estimate_mps = "0.3";
  r.convergence_time_estimate_s = "nan";
  r.slot_mass_mg = {"13.9", "11", "0", "80", "0", "15"};
  r.slot_power_mW = {"2.5", "36", "0.01", "115", "0", "1.58"};
  r.total_mass_mg = 119.9;
  r.total_power_mW = 155.09;
  results[1] = r;
  const std::string csv = SummaryCsv(spec, points, results, {"not_run", "not_run", "failed"});
  const std::string costs =
      ",total_mass_mg,total_power_mW,sensor_mass_mg,sensor_power_mW,flow_mass_mg,flow_power_mW,"
      "controller_mass_mg,controller_power_mW,plant_mass_mg,plant_power_mW,environment_mass_mg,"
      "environment_power_mW,imu_mass_mg,imu_power_mW\n";
  EXPECT_EQ(csv,
            "point,run.output_dir,status,max_abs_velocity_mps,convergence_time_s,"
            "max_abs_velocity_estimate_mps,convergence_time_estimate_s,settling,"
            "rms_velocity_after_convergence_mps,thrust_limit_fraction,torque_limit_fraction,"
            "max_abs_psi_rad,max_abs_psidot_radps" +
                costs +
                "p000,\"x,y\",not_run,,,,,,,,,,,,,,,,,,,,,,,,\n"
                // A run written before the settling figures: their cells are empty.
                "p001,plain,completed,0.25,4.5,0.3,nan,,,,,,,119.9,155.09,13.9,2.5,11,36,0,"
                "0.01,80,115,0,0,15,1.58\n"
                "p002,\"say \"\"hi\"\"\",failed,,,,,,,,,,,,,,,,,,,,,,,,\n");
}

// A whole sweep: four short points in two processes. Each point folder is an
// ordinary run folder (a direct `beeloop run` with the same settings writes the
// same metrics.json bytes), the summary holds what the folders hold, a second
// invocation runs nothing, a changed sweep file runs everything again, and two
// shards together give the same summary.
TEST_F(SweepTest, RunsResumesAndShardsAWholeSweep) {
  const std::string axes =
      "axes:\n  flow.plugin: [lucas_kanade, image_interpolation]\n"
      "  environment.wind: [impulse, step]\nplot:\n  panels: [flow.plugin]\n";
  const fs::path f =
      SweepFile("small.yaml", "set:\n  run.duration_s: 4\n  sensor.resolution_px: 32\n" + axes);
  const fs::path out = dir_ / "out";
  testing::CommandResult r =
      RunSweep(fmt::format("'{}' -o '{}' -j 2 --no-plot", f.string(), out.string()));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_THAT(r.output, HasSubstr("4 points, 0 up to date, 4 to run"));
  const std::string summary = ReadFile(out / "summary.csv");
  std::istringstream lines(summary);
  std::string line;
  std::getline(lines, line);
  EXPECT_THAT(line, StartsWith("point,flow.plugin,environment.wind,status,max_abs_velocity_mps,"
                               "convergence_time_s,max_abs_velocity_estimate_mps,"
                               "convergence_time_estimate_s,settling,"
                               "rms_velocity_after_convergence_mps,thrust_limit_fraction,"
                               "torque_limit_fraction,max_abs_psi_rad,max_abs_psidot_radps,"
                               "total_mass_mg,total_power_mW,"));
  const std::vector<std::pair<std::string, std::string>> grid = {{"lucas_kanade", "impulse"},
                                                                 {"lucas_kanade", "step"},
                                                                 {"image_interpolation", "impulse"},
                                                                 {"image_interpolation", "step"}};
  for (std::size_t i = 0; i < grid.size(); ++i) {
    ASSERT_TRUE(std::getline(lines, line));
    const fs::path pd = out / "points" / fmt::format("p{:03d}", i);
    const auto result = ReadPointResult(pd);
    ASSERT_TRUE(result.has_value()) << pd;
    EXPECT_THAT(line,
                StartsWith(fmt::format(
                    "p{:03d},{},{},{},{},{},{},{},{},{},{},", i, grid[i].first, grid[i].second,
                    result->status, result->max_abs_velocity_mps, result->convergence_time_s,
                    result->max_abs_velocity_estimate_mps, result->convergence_time_estimate_s,
                    result->settling, fmt::join(result->extra_metrics, ","), result->total_mass_mg,
                    result->total_power_mW)));
    // The figures summary.csv adds come from the point's metrics.json as written.
    EXPECT_THAT(
        ReadFile(pd / "metrics.json"),
        HasSubstr(fmt::format("\"max_abs_psidot_radps\": {}", result->extra_metrics.back())));
    // Every slot's cost is known (no unknowns in the shipped plugins).
    EXPECT_TRUE(std::isfinite(result->total_mass_mg) && std::isfinite(result->total_power_mW));
    EXPECT_EQ(result->status, "completed");
    EXPECT_THAT(ReadFile(pd / "config.yaml"), HasSubstr("plugin: " + grid[i].first));
  }
  EXPECT_FALSE(std::getline(lines, line));

  // The same point by hand.
  const fs::path by_hand = dir_ / "by_hand";
  const auto by_hand_run = testing::RunCommand(
      fs::path(BEELOOP_SWEEP_EXE).parent_path() / "beeloop",
      fmt::format("run '{}' --set run.duration_s=4 --set sensor.resolution_px=32 "
                  "--set flow.plugin=image_interpolation --set environment.wind=step -o '{}' -q",
                  (SourceDir() / "configs" / "hover.yaml").string(), by_hand.string()));
  ASSERT_EQ(by_hand_run.exit_code, 0) << by_hand_run.output;
  EXPECT_EQ(ReadFile(by_hand / "metrics.json"), ReadFile(out / "points" / "p003" / "metrics.json"));
  EXPECT_EQ(ReadFile(by_hand / "timeseries.csv"),
            ReadFile(out / "points" / "p003" / "timeseries.csv"));

  // Resume: nothing to do, same summary bytes.
  r = RunSweep(fmt::format("'{}' -o '{}' --no-plot", f.string(), out.string()));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_THAT(r.output, HasSubstr("4 points, 4 up to date, 0 to run"));
  EXPECT_EQ(ReadFile(out / "summary.csv"), summary);

  // A lost point folder is run again, and only it.
  fs::remove(out / "points" / "p002" / "metadata.json");
  r = RunSweep(fmt::format("'{}' -o '{}' --no-plot", f.string(), out.string()));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_THAT(r.output, HasSubstr("3 up to date, 1 to run"));
  EXPECT_EQ(ReadFile(out / "summary.csv"), summary);

  // A damaged metrics.json and an interrupted run are points not done:
  // --summarize reports them and goes on; a resume runs them again.
  const fs::path damaged = out / "points" / "p001" / "metrics.json";
  std::ofstream(damaged, std::ios::trunc) << "{\"status\": \"completed\", ";
  const fs::path cut = out / "points" / "p002" / "metrics.json";
  std::string cut_text = ReadFile(cut);
  cut_text.replace(cut_text.find("\"completed\""), 11, "\"interrupted\"");
  std::ofstream(cut, std::ios::trunc) << cut_text;
  r = RunSweep(fmt::format("'{}' -o '{}' --summarize --no-plot", f.string(), out.string()));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_THAT(r.output, HasSubstr("point p001: " + damaged.string()));
  EXPECT_THAT(r.output, HasSubstr("point p002: " + cut.string() + ": status 'interrupted'"));
  EXPECT_THAT(r.output, HasSubstr("counted as not done"));
  EXPECT_THAT(r.output, HasSubstr("2 up to date, 2 to run"));
  const std::string reported = ReadFile(out / "summary.csv");
  EXPECT_THAT(reported, HasSubstr("\np001,lucas_kanade,step,damaged,,,"));
  EXPECT_THAT(reported, HasSubstr("\np002,image_interpolation,impulse,interrupted,,,"));
  r = RunSweep(fmt::format("'{}' -o '{}' --no-plot", f.string(), out.string()));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_THAT(r.output, HasSubstr("point p001: " + damaged.string()));
  EXPECT_THAT(r.output, HasSubstr("running it again"));
  EXPECT_THAT(r.output, HasSubstr("2 up to date, 2 to run"));
  EXPECT_EQ(ReadFile(out / "summary.csv"), summary);

  // Two shards into a fresh folder give the same summary.
  const fs::path sharded = dir_ / "sharded";
  for (const char* s : {"0/2", "1/2"}) {
    r = RunSweep(
        fmt::format("'{}' -o '{}' --shard {} -j 1 --no-plot", f.string(), sharded.string(), s));
    ASSERT_EQ(r.exit_code, 0) << r.output;
    EXPECT_THAT(r.output, HasSubstr("2 points, 0 up to date, 2 to run"));
  }
  EXPECT_EQ(ReadFile(sharded / "summary.csv"), summary);

  // A changed sweep file makes every point stale.
  const fs::path changed =
      SweepFile("small.yaml", "set:\n  run.duration_s: 3\n  sensor.resolution_px: 32\n" + axes);
  r = RunSweep(fmt::format("'{}' -o '{}' --dry-run", changed.string(), out.string()));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_THAT(r.output, HasSubstr("p003  run.duration_s=3 sensor.resolution_px=32 "
                                  "flow.plugin=image_interpolation environment.wind=step"));
  r = RunSweep(fmt::format("'{}' -o '{}' --summarize --no-plot", changed.string(), out.string()));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_THAT(r.output, HasSubstr("0 up to date, 4 to run"));
  EXPECT_THAT(ReadFile(out / "summary.csv"), HasSubstr("p000,lucas_kanade,impulse,not_run,,,,"));
}

// Points start longest first by their estimated work, so a pool of workers
// ends together; one worker (-j 1) finishes them in the order they started.
// A point whose rerun fails before its first tick writes nothing. The sweep
// removed the stale folder of its old configuration before the rerun, and
// takes a result only from a folder of the point's own configuration: the
// point is counted as failed, never as the old result.
TEST_F(SweepTest, APointThatFailsBeforeItsFirstTickIsNotItsStaleResult) {
  const std::string axes = "axes:\n  environment.wind: [impulse]\n";
  const fs::path out = dir_ / "out";
  const fs::path good =
      SweepFile("good.yaml", "set:\n  run.duration_s: 1\n  sensor.resolution_px: 32\n" + axes);
  testing::CommandResult r =
      RunSweep(fmt::format("'{}' -o '{}' -j 1 --no-plot", good.string(), out.string()));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  ASSERT_THAT(ReadFile(out / "summary.csv"), HasSubstr("p000,impulse,completed,"));
  // The same point with a bench sensor whose serial device does not exist:
  // it validates, and fails in Start.
  const fs::path missing =
      SweepFile("missing.yaml",
                "set:\n  run.duration_s: 1\n  sensor.plugin: centeye_firefly\n  sensor.transport: "
                "serial\n  sensor.device: /dev/ttyNONE9\n  sensor.display: none\n" +
                    axes);
  r = RunSweep(fmt::format("'{}' -o '{}' -j 1 --no-plot", missing.string(), out.string()));
  EXPECT_NE(r.exit_code, 0) << r.output;
  EXPECT_THAT(r.output, HasSubstr("FAILED (exit 1)"));
  EXPECT_FALSE(fs::exists(out / "points" / "p000" / "metrics.json"))
      << "neither the old result nor one of the failed rerun";
  const std::string summary = ReadFile(out / "summary.csv");
  EXPECT_THAT(summary, HasSubstr("p000,impulse,failed,"));
  EXPECT_THAT(summary, Not(HasSubstr("p000,impulse,completed,")));
}

// A point whose bee hits the ground is a result, not a failure: `beeloop
// run` exits 1 for it, the sweep exits 0, its row reads hit_ground, and a
// resume counts it as done.
TEST_F(SweepTest, APointThatHitsTheGroundIsAResultAndADonePoint) {
  // The controller thinks the bee weighs 1 mg: its thrust cannot hold 500 mg.
  const fs::path f =
      SweepFile("fall.yaml",
                "set:\n  run.duration_s: 3\n  sensor.resolution_px: 32\n  controller.mass_mg: 1\n"
                "axes:\n  environment.wind: [impulse]\n");
  const fs::path out = dir_ / "fall";
  testing::CommandResult r =
      RunSweep(fmt::format("'{}' -o '{}' -j 1 --no-plot", f.string(), out.string()));
  EXPECT_EQ(r.exit_code, 0) << r.output;
  EXPECT_THAT(ReadFile(out / "summary.csv"), HasSubstr("p000,impulse,hit_ground,"));
  r = RunSweep(fmt::format("'{}' -o '{}' -j 1 --no-plot", f.string(), out.string()));
  EXPECT_EQ(r.exit_code, 0) << r.output;
  EXPECT_THAT(r.output, HasSubstr("1 points, 1 up to date, 0 to run"));
}

// The arrangement sweep's machinery end to end: a case axis switches the
// three-sensor base's sensors off, each point's run has only the sensors its
// case leaves on, and the summary's total cost drops by what they cost.
TEST_F(SweepTest, ACaseAxisVariesTheNumberOfSensors) {
  const fs::path f =
      temp_.Write("sensors.yaml",
                  fmt::format("base: {}\nset:\n  run.duration_s: 0.2\naxes:\n  arrangement:\n"
                              "    one: {{sensors.b.enabled: false, sensors.c.enabled: false}}\n"
                              "    three: {{}}\n",
                              (SourceDir() / "configs" / "hover_3d_flow_three.yaml").string()));
  const fs::path out = dir_ / "sensors";
  const testing::CommandResult r =
      RunSweep(fmt::format("'{}' -o '{}' -j 2 --no-plot", f.string(), out.string()));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const std::string summary = ReadFile(out / "summary.csv");
  EXPECT_THAT(summary, StartsWith("point,arrangement,status,"));
  EXPECT_THAT(summary, HasSubstr("\np000,one,completed,"));
  EXPECT_THAT(summary, HasSubstr("\np001,three,completed,"));
  EXPECT_THAT(ReadFile(out / "points" / "p000" / "config.yaml"),
              AllOf(HasSubstr("  - name: a\n"), Not(HasSubstr("  - name: b\n"))));
  EXPECT_THAT(ReadFile(out / "points" / "p001" / "config.yaml"), HasSubstr("  - name: c\n"));
  const auto one = ReadPointResult(out / "points" / "p000");
  const auto three = ReadPointResult(out / "points" / "p001");
  ASSERT_TRUE(one && three);
  // Two more virtual Fireflies at 64 px (13.9 mg each) and their flow's
  // arithmetic; the flow's microcontroller (11 mg) is counted once per sensor.
  EXPECT_NEAR(three->total_mass_mg - one->total_mass_mg, 2 * (13.9 + 11), 1e-9);
  EXPECT_GT(three->total_power_mW, one->total_power_mW);
}

// SIGINT and SIGTERM to the sweep itself (not its points): it passes the
// signal on to the running point once, writes its summary, exits 128 + the
// signal, and the same command resumes to a complete sweep. The signal is
// sent once a point's run is under way (its log exists), an event the test
// sees; the poll's bound only keeps a sweep that never starts from hanging.
// Real time, so that the point is still running when the signal comes.
TEST_F(SweepTest, SigintAndSigtermToTheSweepEndItWithItsSummaryAndItResumes) {
  for (const auto& [sig, name] : {std::pair{SIGINT, "int"}, std::pair{SIGTERM, "term"}}) {
    SCOPED_TRACE(name);
    const fs::path f = SweepFile(std::string(name) + ".yaml",
                                 "set:\n  run.duration_s: 3\n  run.clock: real_time\n"
                                 "  sensor.resolution_px: 32\n"
                                 "axes:\n  environment.wind: [impulse, step]\n");
    const fs::path out = dir_ / name;
    const pid_t pid = ::fork();
    ASSERT_GE(pid, 0);
    if (pid == 0) {
      ::execl(BEELOOP_SWEEP_EXE, BEELOOP_SWEEP_EXE, f.c_str(), "-o", out.c_str(), "-j", "1",
              "--no-plot", nullptr);
      ::_exit(127);
    }
    std::error_code ec;
    for (int i = 0; i < 600 && !fs::exists(out / "logs" / "p000.log", ec); ++i) {
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    ASSERT_TRUE(fs::exists(out / "logs" / "p000.log"));
    ::kill(pid, sig);
    int status = 0;
    ASSERT_EQ(::waitpid(pid, &status, 0), pid);
    ASSERT_TRUE(WIFEXITED(status));
    EXPECT_EQ(WEXITSTATUS(status), 128 + sig);
    const std::string summary = ReadFile(out / "summary.csv");
    EXPECT_THAT(summary, HasSubstr("p000,impulse,interrupted,"));
    EXPECT_THAT(summary, Not(HasSubstr(",completed,")));
    // Resumed by the same command: both points run to the end.
    const testing::CommandResult r =
        RunSweep(fmt::format("'{}' -o '{}' -j 1 --no-plot", f.string(), out.string()));
    EXPECT_EQ(r.exit_code, 0) << r.output;
    const std::string resumed = ReadFile(out / "summary.csv");
    EXPECT_THAT(resumed, HasSubstr("p000,impulse,completed,"));
    EXPECT_THAT(resumed, HasSubstr("p001,step,completed,"));
  }
}

TEST_F(SweepTest, PointsStartLongestFirst) {
  const fs::path f =
      SweepFile("order.yaml",
                "set:\n  run.duration_s: 0.2\n"
                "axes:\n  sensor.resolution_px: [16, 64, 32]\n  run.loop_rate_hz: [50, 100]\n");
  const fs::path out = dir_ / "out";
  const testing::CommandResult r =
      RunSweep(fmt::format("'{}' -o '{}' -j 1 --no-plot", f.string(), out.string()));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  // Grid order: p000 16 px 50 Hz, p001 16 px 100 Hz, p002 64/50, p003 64/100,
  // p004 32/50, p005 32/100. Longest first by the estimate: twice the ticks
  // outweigh 4x the pixels at these sizes, where a tick's fixed part (about
  // 70 us) is most of it, so 16 px at 100 Hz comes before 32 px at 50 Hz.
  std::vector<std::string> started;
  std::istringstream lines(r.output);
  std::string line;
  while (std::getline(lines, line)) {
    if (line.rfind("[", 0) == 0) started.push_back(line.substr(line.find("] ") + 2, 4));
  }
  EXPECT_EQ(started, (std::vector<std::string>{"p003", "p002", "p005", "p001", "p004", "p000"}))
      << r.output;
}

TEST(LongestFirst, OrdersByWorkAndKeepsTies) {
  EXPECT_EQ(LongestFirst({1, 5, 3, 5, 0}), (std::vector<std::size_t>{1, 3, 2, 0, 4}));
  EXPECT_TRUE(LongestFirst({}).empty());
}

TEST_F(SweepTest, EveryPointIsCheckedBeforeAnyRuns) {
  const fs::path f = SweepFile("badpoint.yaml",
                               "set:\n  run.duration_s: 2\naxes:\n"
                               "  sensor.resolution_px: [32, 64, 100000]\n");
  const fs::path out = dir_ / "out";
  const testing::CommandResult r = RunSweep(fmt::format("'{}' -o '{}'", f.string(), out.string()));
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_THAT(r.output, HasSubstr("point p002 (sensor.resolution_px=100000)"));
  EXPECT_THAT(r.output, HasSubstr("resolution_px"));
  EXPECT_FALSE(fs::exists(out / "points")) << "nothing may run";
}

TEST(Slurm, ArrayIndexListsCompressRunsOfTasks) {
  EXPECT_EQ(ArrayIndexList({0, 1, 2, 3}), "0-3");
  EXPECT_EQ(ArrayIndexList({9, 0, 5, 7, 8, 1}), "0-1,5,7-9");
  EXPECT_EQ(ArrayIndexList({4}), "4");
  EXPECT_EQ(ArrayIndexList({2, 2, 3}), "2-3");
}

TEST(Slurm, JobIdsFromParsableOutput) {
  EXPECT_EQ(ParseJobId("123\n"), "123");
  EXPECT_EQ(ParseJobId("77;cluster_a\n"), "77");
  EXPECT_EQ(ParseJobId("sbatch: error: Batch job submission failed"), std::nullopt);
  EXPECT_EQ(ParseJobId(""), std::nullopt);
}

// The scripts a cluster runs: every shard runs the same sweep into the same
// folder with its own --shard, at the task's core count; paths survive quotes.
TEST(Slurm, ScriptsRunTheShardsAndTheSummary) {
  SlurmSweep sweep{"/opt/bee loop/bin/beeloop", "/home/a/it's.yaml", "/scratch/t1", "beeloop-t1",
                   24};
  SlurmOptions o;
  o.partition = "short";
  o.time = "02:00:00";
  o.cpus_per_task = 4;
  o.max_running = 8;
  o.sbatch_args = {"--account=lab"};
  const std::string array = ArrayScript(sweep, o, {0, 1, 2, 5});
  EXPECT_THAT(array, HasSubstr("#SBATCH --array=0-2,5%8\n"));
  EXPECT_THAT(array, HasSubstr("#SBATCH --cpus-per-task=4\n"));
  EXPECT_THAT(array, HasSubstr("#SBATCH --partition=short\n#SBATCH --time=02:00:00\n"
                               "#SBATCH --account=lab\n"));
  EXPECT_THAT(array, HasSubstr("exec '/opt/bee loop/bin/beeloop' sweep '/home/a/it'\\''s.yaml' -o "
                               "'/scratch/t1' --shard \"${SLURM_ARRAY_TASK_ID}/24\" -j "
                               "\"${SLURM_CPUS_PER_TASK:-1}\" --no-plot\n"));
  const std::string summary = SummarizeScript(sweep, o);
  EXPECT_THAT(summary, HasSubstr("--summarize\n"));
  EXPECT_THAT(summary, Not(HasSubstr("--array")));
}

TEST(Slurm, OptionsAreChecked) {
  SlurmOptions o;
  for (const char* good : {"00:30:00", "2-12:00:00", "45:00", "100:00:00"}) {
    o.time = good;
    EXPECT_NO_THROW(ValidateSlurmOptions(o)) << good;
  }
  for (const char* bad : {"30", "1:2:3:4", "00:61:00", "1h"}) {
    o.time = bad;
    EXPECT_THROW(ValidateSlurmOptions(o), ConfigError) << bad;
  }
  o.time.clear();
  o.sbatch_args = {"--mem 4G"};
  EXPECT_THROW(ValidateSlurmOptions(o), ConfigError);
  o.sbatch_args = {"account=lab"};
  EXPECT_THROW(ValidateSlurmOptions(o), ConfigError);
  o.sbatch_args = {"--mem=4G"};
  EXPECT_NO_THROW(ValidateSlurmOptions(o));
  o.partition = "a b";
  EXPECT_THROW(ValidateSlurmOptions(o), ConfigError);
}

// Brute force, written the other way round from ParetoFront: a point is on
// the front unless some other point is no worse on every objective and
// better on one.
std::vector<bool> BruteForceFront(const std::vector<std::vector<double>>& o) {
  std::vector<bool> front(o.size(), false);
  for (std::size_t i = 0; i < o.size(); ++i) {
    if (!std::all_of(o[i].begin(), o[i].end(), [](double v) { return std::isfinite(v); })) {
      continue;
    }
    bool dominated = false;
    for (std::size_t j = 0; j < o.size() && !dominated; ++j) {
      if (j == i ||
          !std::all_of(o[j].begin(), o[j].end(), [](double v) { return std::isfinite(v); })) {
        continue;
      }
      bool no_worse = true, better = false;
      for (std::size_t k = 0; k < o[i].size(); ++k) {
        no_worse = no_worse && o[j][k] <= o[i][k];
        better = better || o[j][k] < o[i][k];
      }
      dominated = no_worse && better;
    }
    front[i] = !dominated;
  }
  return front;
}

TEST(Pareto, ASmallTableWithTiesAndUnknowns) {
  const double nan = std::nan("");
  const std::vector<std::vector<double>> o = {
      {1, 5, 10, 100},   // 0: front (best first objective)
      {2, 4, 10, 100},   // 1: front
      {2, 4, 10, 100},   // 2: front (equal to 1: neither dominates)
      {2, 5, 10, 100},   // 3: dominated by 1
      {3, 3, 20, 100},   // 4: front (best second objective)
      {3, 3, 20, 101},   // 5: dominated by 4 (worse on one, equal elsewhere)
      {0.5, nan, 1, 1},  // 6: unknown objective: never on the front
      {9, 9, 1, 100},    // 7: front (least power)
  };
  const std::vector<bool> expected = {true, true, true, false, true, false, false, true};
  EXPECT_EQ(ParetoFront(o), expected);
  EXPECT_EQ(BruteForceFront(o), expected);
}

TEST(Pareto, RandomTablesAgreeWithBruteForce) {
  std::mt19937 random(5);
  std::uniform_int_distribution<int> value(0, 6);  // few values: many ties
  for (int trial = 0; trial < 200; ++trial) {
    std::vector<std::vector<double>> o(1 + trial % 40);
    for (auto& row : o) {
      for (int k = 0; k < 4; ++k) row.push_back(value(random));
    }
    ASSERT_EQ(ParetoFront(o), BruteForceFront(o)) << "trial " << trial;
  }
}

}  // namespace
}  // namespace beeloop::sweep
