// The `beeloop` command line as a user drives it: flow on an image pair,
// render at a pose, plugin listing, calibrate dispatch, exit codes.

#include <fmt/format.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <sys/stat.h>

#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <regex>

#include "beeloop/flow/synthetic.hpp"
#include "beeloop/testing/files.hpp"
#include "beeloop/testing/run_command.hpp"
#include "beeloop/testing/temp_dir.hpp"

namespace {

namespace fs = std::filesystem;
using beeloop::testing::CommandResult;
using ::testing::HasSubstr;

class CliTest : public ::testing::Test {
 protected:
  /// `beeloop ARGS`: exit code and everything it printed.
  CommandResult Run(const std::string& args) {
    return beeloop::testing::RunCommand(BEELOOP_CLI, args);
  }
  fs::path WritePng(const std::string& name, const beeloop::Image& image) {
    cv::Mat m(image.height(), image.width(), CV_8UC1, const_cast<std::uint8_t*>(image.data()));
    const fs::path p = dir_ / name;
    cv::imwrite(p.string(), m);
    return p;
  }
  const beeloop::testing::TempDir dir_{"cli"};
};

// Output that never arrived is a failure: a full disk behind stdout must not
// exit 0 (here /dev/full), for the main tool and the ones it dispatches to.
TEST_F(CliTest, AFailedWriteToStdoutIsAFailure) {
  for (const char* args : {"plugins", "validate configs/hover.yaml",
                           "sweep configs/sweeps/quick.yaml --dry-run -o /tmp/beeloop_dry"}) {
    SCOPED_TRACE(args);
    const CommandResult r = beeloop::testing::RunCommand(
        "/bin/sh", fmt::format("-c \"'{}' {} >/dev/full\"", BEELOOP_CLI, args));
    EXPECT_EQ(r.exit_code, 1) << r.output;
    EXPECT_THAT(r.output, HasSubstr("cannot write to standard output"));
  }
}

// A FIFO where a file is read used to block forever (the open waits for a
// writer). Every reader of a user-named file now asks stat(2) first: an
// image, a LUT, a calibration CSV, a scene, a mask. `timeout` turns a hang
// into a failure instead of a stuck suite.
TEST_F(CliTest, AFifoWhereAFileIsReadIsBadInputNotAHang) {
  const fs::path fifo = dir_ / "pipe";
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  const std::string f = fifo.string();
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"flow '" + f + "' '" + f + "'", "found a FIFO"},
      {"calibrate build-lut '" + f + "' -o " + (dir_ / "x.lut").string(), "found a FIFO"},
      {"calibrate plot-lut '" + f + "' -o " + (dir_ / "x.png").string(), "found a FIFO"},
      {"validate configs/hover.yaml --set sensor.lut='" + f + "'", "found a FIFO"},
      {"validate configs/hover.yaml --set environment.scene='" + f + "'", "found a FIFO"},
  };
  for (const auto& [args, message] : cases) {
    SCOPED_TRACE(args);
    const CommandResult r = beeloop::testing::RunCommand(
        "/usr/bin/timeout", fmt::format("20 '{}' {}", BEELOOP_CLI, args));
    EXPECT_EQ(r.exit_code, 2) << r.output;
    EXPECT_THAT(r.output, HasSubstr(message));
  }
}

TEST_F(CliTest, FlowOfAShiftedPairMatchesTheShift) {
  const beeloop::flow::SyntheticTexture texture(7);
  const fs::path a = WritePng("a.png", texture.Render(64, 64, 0, 0));
  const fs::path b = WritePng("b.png", texture.Render(64, 64, 0.6, -0.3));
  for (const char* algorithm : {"lucas_kanade", "lucas_kanade_opencv", "image_interpolation"}) {
    SCOPED_TRACE(algorithm);
    const CommandResult r =
        Run(fmt::format("flow '{}' '{}' --algorithm {}", a.string(), b.string(), algorithm));
    ASSERT_EQ(r.exit_code, 0) << r.output;
    std::smatch m;
    ASSERT_TRUE(
        std::regex_search(r.output, m, std::regex("mean flow ([-+0-9.]+), ([-+0-9.]+) px/frame")))
        << r.output;
    EXPECT_NEAR(std::stod(m[1]), 0.6, 0.1);
    EXPECT_NEAR(std::stod(m[2]), -0.3, 0.1);
  }
  const fs::path dense = dir_ / "dense.png";
  const CommandResult r =
      Run(fmt::format("flow '{}' '{}' --dense '{}'", a.string(), b.string(), dense.string()));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const cv::Mat field = cv::imread(dense.string());
  EXPECT_EQ(field.cols, 64);
  EXPECT_EQ(field.rows, 64);
  EXPECT_EQ(Run(fmt::format("flow '{}' '{}' --algorithm image_interpolation --dense x.png",
                            a.string(), b.string()))
                .exit_code,
            2);
}

TEST_F(CliTest, FlowRejectsBadInputWithExitCodeTwo) {
  const beeloop::flow::SyntheticTexture texture(7);
  const fs::path a = WritePng("a.png", texture.Render(64, 64));
  const fs::path small = WritePng("small.png", texture.Render(32, 32));
  CommandResult r = Run(fmt::format("flow '{}' '{}'", a.string(), small.string()));
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.output, HasSubstr("expected the same size"));
  r = Run(fmt::format("flow '{}' /nonexistent.png", a.string()));
  EXPECT_EQ(r.exit_code, 2);
  r = Run(fmt::format("flow '{}' '{}' --algorithm lucas_kanda", a.string(), a.string()));
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.output, HasSubstr("lucas_kanade"));
  r = Run(fmt::format("flow '{}' '{}' -p window_px=4", a.string(), a.string()));
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.output, HasSubstr("odd"));
  // Images every algorithm refuses are bad input too, as is a rate that is not a number.
  const fs::path one = WritePng("one.png", texture.Render(1, 1));
  const fs::path thin = WritePng("thin.png", texture.Render(4000, 1));
  for (const char* algorithm : {"lucas_kanade", "lucas_kanade_opencv", "image_interpolation"}) {
    for (const fs::path& image : {one, thin}) {
      SCOPED_TRACE(fmt::format("{} {}", algorithm, image.filename().string()));
      r = Run(fmt::format("flow '{}' '{}' -a {}", image.string(), image.string(), algorithm));
      EXPECT_EQ(r.exit_code, 2) << r.output;
      EXPECT_THAT(r.output, HasSubstr("cannot use them"));
    }
  }
  for (const char* rate : {"nan", "inf", "-1", "0", "5x"}) {
    SCOPED_TRACE(rate);
    r = Run(fmt::format("flow '{}' '{}' --rate-hz {}", a.string(), a.string(), rate));
    EXPECT_EQ(r.exit_code, 2) << r.output;
    EXPECT_THAT(r.output, HasSubstr("expected a finite number > 0"));
  }
}

// A value the schema admits but the model refuses is blamed on its own key.
TEST_F(CliTest, AModelsRefusalNamesTheParameterItCameFrom) {
  for (const auto& [set, key] :
       {std::pair<std::string, std::string>{"sensor.bin_rows=3", "bin_rows"},
        {"sensor.bin_cols=8 --set sensor.resolution_px=36", "bin_cols"},
        {"controller.gain_v_px_per_s_per_mps=0", "gain_v_px_per_s_per_mps"},
        {"controller.gain_u_px_per_s_per_mps=0", "gain_u_px_per_s_per_mps"}}) {
    SCOPED_TRACE(set);
    const CommandResult r = Run("validate configs/hover.yaml --set " + set);
    EXPECT_EQ(r.exit_code, 2) << r.output;
    EXPECT_THAT(r.output, HasSubstr("rejected parameter '" + key + "'"));
  }
}

// A machine without EGL cannot render: a failed run (exit 1) naming what was
// tried, not bad input. glvnd finds no EGL vendor through this variable.
TEST_F(CliTest, NoOpenGlContextIsAFailedRunNotBadInput) {
  const CommandResult r = beeloop::testing::RunCommand(
      "/usr/bin/env", fmt::format("__EGL_VENDOR_LIBRARY_FILENAMES=/nonexistent.json '{}' validate "
                                  "configs/hover.yaml",
                                  BEELOOP_CLI));
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_THAT(r.output, HasSubstr("environment plugin 'meadow' failed to configure"));
  EXPECT_THAT(r.output, HasSubstr("no headless OpenGL"));
}

// The plot scripts say what is missing in one line (exit 2), not with a traceback.
TEST_F(CliTest, PlotOfAFolderWithoutARunIsOneLineOfBadInput) {
  const fs::path empty = dir_ / "not_a_run";
  fs::create_directories(empty);
  const CommandResult r = Run(fmt::format("plot '{}'", empty.string()));
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_THAT(r.output, HasSubstr("timeseries.csv"));
  EXPECT_THAT(r.output, ::testing::Not(HasSubstr("Traceback")));
}

TEST_F(CliTest, FlowParamValuesAreOneValueEach) {
  // A value is parsed as one YAML value, never pasted into YAML text: ": " or a
  // line break in it cannot set another key.
  const beeloop::flow::SyntheticTexture texture(7);
  const fs::path a = WritePng("a.png", texture.Render(64, 64));
  const std::string pair = fmt::format("flow '{}' '{}' ", a.string(), a.string());
  CommandResult r = Run(pair + "-p 'pyramid_levels=3: 4'");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_THAT(r.output, HasSubstr("pyramid_levels"));
  EXPECT_THAT(r.output, HasSubstr("expected"));
  r = Run(pair + "-p 'window_px=3\ndense_field: true'");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_THAT(r.output, HasSubstr("window_px"));
  r = Run(pair + "-p window_px=7 -p window_px=9");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_THAT(r.output, HasSubstr("given twice"));
  r = Run(pair + "-p window_px");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_THAT(r.output, HasSubstr("expected KEY=VALUE"));
  r = Run(pair + "-p window_px=7 -p 'min_eigenvalue=0.5'");
  EXPECT_EQ(r.exit_code, 0) << r.output;
}

TEST_F(CliTest, RenderWritesWhatTheBeeSees) {
  const CommandResult r =
      Run(fmt::format("render configs/hover.yaml --pose 0,0.5,0 --pose 0.5,1.0,0.1 -o '{}'",
                      (dir_ / "view").string()));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const cv::Mat rgb = cv::imread((dir_ / "view" / "rgb_001.png").string(), cv::IMREAD_UNCHANGED);
  const cv::Mat sensor =
      cv::imread((dir_ / "view" / "sensor_001.png").string(), cv::IMREAD_UNCHANGED);
  EXPECT_EQ(rgb.channels(), 3);
  EXPECT_EQ(rgb.cols, 64);
  EXPECT_EQ(sensor.channels(), 1);
  EXPECT_EQ(sensor.cols, 64);
  cv::Scalar mean, stddev;
  cv::meanStdDev(sensor, mean, stddev);
  EXPECT_GT(stddev[0], 5.0);  // textured, not blank
}

// The ends of the sensor's fov_deg range render: before, the schema took 170
// and the renderer refused it (fov in (0, 170)) when the run started.
TEST_F(CliTest, RenderAtTheEndsOfTheFieldOfViewRange) {
  for (const char* fov : {"1", "170"}) {
    const CommandResult r =
        Run(fmt::format("render configs/hover.yaml --set sensor.fov_deg={} -o '{}'", fov,
                        (dir_ / (std::string("fov") + fov)).string()));
    EXPECT_EQ(r.exit_code, 0) << fov << ": " << r.output;
  }
  const CommandResult r = Run("validate configs/hover.yaml --set sensor.fov_deg=171");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_THAT(r.output, HasSubstr("fov_deg"));
}

// Without --pose, the view is the one the run starts from: the same pixels as
// --pose at the plant's configured initial position.
TEST_F(CliTest, RenderWithoutAPoseShowsTheStartPose) {
  CommandResult r =
      Run(fmt::format("render configs/hover.yaml --set plant.initial_x_m=0.25 "
                      "--set plant.initial_z_m=0.75 -o '{}'",
                      (dir_ / "start").string()));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_THAT(r.output, HasSubstr("(the plant's start)"));
  r = Run(fmt::format("render configs/hover.yaml --pose 0.25,0.75,0 -o '{}'",
                      (dir_ / "given").string()));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_EQ(beeloop::testing::ReadFile(dir_ / "start" / "sensor_000.png"),
            beeloop::testing::ReadFile(dir_ / "given" / "sensor_000.png"));
}

TEST_F(CliTest, PluginsListsEverySlotAndDescribes) {
  CommandResult r = Run("plugins");
  ASSERT_EQ(r.exit_code, 0);
  for (const char* name : {"meadow", "virtual_firefly", "lucas_kanade", "lucas_kanade_opencv",
                           "image_interpolation", "hover_controller", "planar_body"}) {
    EXPECT_THAT(r.output, HasSubstr(name));
  }
  r = Run("plugins --describe virtual_firefly");
  EXPECT_EQ(r.exit_code, 0);
  EXPECT_THAT(r.output, HasSubstr("fov_deg"));
  EXPECT_EQ(Run("plugins --describe no_such_plugin").exit_code, 2);
}

// A user's library that shadows a bundled class: the listing says which is used and why.
TEST_F(CliTest, PluginsMarksWhichOfTwoSameNamedClassesIsUsed) {
  const fs::path mine = dir_ / "my_plugins";
  fs::create_directories(mine);
  fs::copy_file(fs::path(BEELOOP_CLI).parent_path().parent_path() / "lib" / "beeloop" / "plugins" /
                    "planar_body.so",
                mine / "planar_body.so");
  const CommandResult r = beeloop::testing::RunCommand(
      "/usr/bin/env",
      fmt::format("BEELOOP_PLUGIN_PATH='{}' '{}' plugins", mine.string(), BEELOOP_CLI));
  EXPECT_EQ(r.exit_code, 0) << r.output;
  EXPECT_THAT(r.output, HasSubstr("[used: first in the search path, " +
                                  (mine / "planar_body.so").string() + "]"));
  EXPECT_THAT(r.output, HasSubstr("[shadowed by " + (mine / "planar_body.so").string() +
                                  ", earlier in the search path"));
}

TEST_F(CliTest, CalibrateIsDispatchedToTheSensorsTool) {
  const CommandResult r = Run("calibrate --help");
  EXPECT_EQ(r.exit_code, 0) << r.output;
  EXPECT_THAT(r.output, HasSubstr("build-lut"));
}

TEST_F(CliTest, MetricsTableAndPythonKeysAreGeneratedFromTheOneList) {
  const CommandResult md = Run("metrics");
  ASSERT_EQ(md.exit_code, 0) << md.output;
  EXPECT_THAT(md.output, HasSubstr("| `max_abs_velocity_mps` |"));
  const std::string doc = beeloop::testing::ReadFile("docs/recording.md");
  const std::string begin = "<!-- begin generated: beeloop metrics -->\n";
  const auto from = doc.find(begin);
  const auto to = doc.find("<!-- end generated: beeloop metrics -->");
  ASSERT_NE(from, std::string::npos);
  ASSERT_NE(to, std::string::npos);
  EXPECT_EQ(doc.substr(from + begin.size(), to - from - begin.size()), md.output)
      << "docs/recording.md's metrics table is stale: paste `beeloop metrics` between its markers";
  const CommandResult py = Run("metrics --python");
  ASSERT_EQ(py.exit_code, 0) << py.output;
  EXPECT_EQ(beeloop::testing::ReadFile("core/python/beeloop_metrics.py"), py.output)
      << "run `beeloop metrics --python > core/python/beeloop_metrics.py`";
  // A planar run writes exactly the planar keys, in order.
  const CommandResult keys = beeloop::testing::RunCommand(
      "python3",
      "-c 'import sys; sys.path.insert(0, \"core/python\"); import beeloop_metrics as "
      "m; print(\",\".join(m.KEYS))'");
  ASSERT_EQ(keys.exit_code, 0) << keys.output;
  ASSERT_EQ(Run(fmt::format("run configs/hover.yaml --set run.duration_s=0.05 --set run.plot=false "
                            "-q -o '{}'",
                            (dir_ / "keys").string()))
                .exit_code,
            0);
  const std::string json = beeloop::testing::ReadFile(dir_ / "keys" / "metrics.json");
  std::string written;
  for (std::size_t at = json.find("\n  \""); at != std::string::npos;
       at = json.find("\n  \"", at + 1)) {
    const std::size_t end = json.find('"', at + 4);
    if (!written.empty()) written.push_back(',');
    written.append(json, at + 4, end - at - 4);
  }
  EXPECT_EQ(keys.output, written + "\n");
}

TEST_F(CliTest, TimeSeriesColumnTableAndPythonNamesAreGeneratedFromTheOneList) {
  const CommandResult md = Run("columns");
  ASSERT_EQ(md.exit_code, 0) << md.output;
  EXPECT_THAT(md.output, HasSubstr("| `applied_torque_Nm` |"));
  const std::string doc = beeloop::testing::ReadFile("docs/recording.md");
  const std::string begin = "<!-- begin generated: beeloop columns -->\n";
  const auto from = doc.find(begin);
  const auto to = doc.find("<!-- end generated: beeloop columns -->");
  ASSERT_NE(from, std::string::npos);
  ASSERT_NE(to, std::string::npos);
  EXPECT_EQ(doc.substr(from + begin.size(), to - from - begin.size()), md.output)
      << "docs/recording.md's column table is stale: paste `beeloop columns` between its markers";
  const CommandResult py = Run("columns --python");
  ASSERT_EQ(py.exit_code, 0) << py.output;
  EXPECT_EQ(beeloop::testing::ReadFile("core/python/beeloop_columns.py"), py.output)
      << "run `beeloop columns --python > core/python/beeloop_columns.py`";
  // The Python module names every column of a real run's header, in order.
  const CommandResult header = beeloop::testing::RunCommand(
      "python3",
      "-c 'import sys; sys.path.insert(0, \"core/python\"); import beeloop_columns as "
      "c; print(\",\".join(c.NAMES))'");
  ASSERT_EQ(header.exit_code, 0) << header.output;
  ASSERT_EQ(Run(fmt::format("run configs/hover.yaml --set run.duration_s=0.05 --set run.plot=false "
                            "-q -o '{}'",
                            (dir_ / "cols").string()))
                .exit_code,
            0);
  const std::string csv = beeloop::testing::ReadFile(dir_ / "cols" / "timeseries.csv");
  EXPECT_EQ(header.output, csv.substr(0, csv.find('\n') + 1));
}

/// `doc` without its `### \`python\`` sections: what a build without the
/// Python plugin (BEELOOP_PYTHON=OFF, the sanitizer build) writes.
std::string WithoutPythonPlugin(std::string doc) {
  const std::string head = "### `python`\n";
  for (std::size_t at = doc.find(head); at != std::string::npos; at = doc.find(head, at)) {
    std::size_t end = doc.find("\n#", at + head.size());
    end = end == std::string::npos ? doc.size() : end + 1;
    doc.erase(at, end - at);
  }
  return doc;
}

TEST_F(CliTest, ConfigurationReferenceInDocsIsUpToDate) {
  const fs::path fresh = dir_ / "configuration.md";
  ASSERT_EQ(Run(fmt::format("plugins --reference-out '{}'", fresh.string())).exit_code, 0);
  std::string doc = beeloop::testing::ReadFile("docs/configuration.md");
  // The release build has every bundled plugin; a build without the Python
  // package is checked against the rest of the page.
  if (!BEELOOP_HAS_PYTHON_PLUGIN) doc = WithoutPythonPlugin(doc);
  EXPECT_EQ(beeloop::testing::ReadFile(fresh), doc)
      << "docs/configuration.md is stale: run `beeloop plugins "
         "--reference-out docs/configuration.md`";
}

}  // namespace
