// `beeloop calibrate capture` on the emulated bench, driven from the command
// line: colours shown on the stimulus display, read by the emulated chip over
// its pty link, refined to the paper's rule, then `build-lut`. The emulated
// chip's response is a LUT made by evaluating a log-response model at every
// colour, so the capture has a known truth to recover.

#include <fmt/format.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>
#include <unordered_set>

#include "beeloop/sensors/calibration_csv.hpp"
#include "beeloop/sensors/intensity_lut.hpp"
#include "beeloop/testing/files.hpp"
#include "beeloop/testing/run_command.hpp"
#include "beeloop/testing/temp_dir.hpp"

namespace {

namespace fs = std::filesystem;
using beeloop::sensors::IntensityLut;
using beeloop::testing::CommandResult;
using beeloop::testing::ReadFile;
using ::testing::HasSubstr;

constexpr const char* kEpoch = "1797084000";  // 2026-12-12T14:00:00Z

class CalibrationCaptureTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    // The capture's date comes from here, so that two captures compare byte for byte.
    ::setenv("SOURCE_DATE_EPOCH", kEpoch, 1);
    // A narrow log response, about 12 codes from black to white: a chip whose
    // calibration can meet the rule with a capture the size of the paper's.
    const CommandResult r =
        Beeloop(fmt::format("calibrate synthetic-lut -o '{}' --slope 2.5 --offset 120", TrueLut()));
    ASSERT_EQ(r.exit_code, 0) << r.output;
  }
  static void TearDownTestSuite() { fs::remove(TrueLut()); }
  static std::string TrueLut() {
    return (fs::temp_directory_path() / fmt::format("capture_truth_{}.lut", ::getpid())).string();
  }
  static CommandResult Beeloop(const std::string& args) {
    return beeloop::testing::RunCommand(BEELOOP_CLI, args);
  }
  /// The capture command on the emulated bench with that chip: 4 x 4
  /// binning (256 superpixels averaged), a fixed pattern of 1 code that
  /// dithers the ADC's steps, no temporal noise (so repeated captures agree).
  static std::string CaptureArgs(const fs::path& out, const std::string& extra = "") {
    return fmt::format(
        "calibrate capture configs/hover_hwil_emulated.yaml --set sensor.lut='{}' "
        "--set sensor.bin_rows=4 --set sensor.bin_cols=4 "
        "--set sensor.emulator.fpn_offset_sigma_codes=1 --frames 2 --settle-s 0 -o '{}' {}",
        TrueLut(), out.string(), extra);
  }
  const beeloop::testing::TempDir dir_{"capture"};
};

TEST_F(CalibrationCaptureTest, TheCapturedLutReproducesTheChipWithinOneCode) {
  const fs::path samples = dir_.path() / "samples.csv", lut_path = dir_.path() / "captured.lut";
  CommandResult r = Beeloop(CaptureArgs(samples));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_THAT(r.output, HasSubstr("rule met: every cell spans < 1 codes"));
  EXPECT_THAT(r.output, HasSubstr("round 1 (grid 9x9x9 = 729 colours)"));
  EXPECT_FALSE(fs::exists(samples.string() + ".partial"));
  beeloop::sensors::CalibrationMetadata metadata;
  const auto rows = beeloop::sensors::ReadCalibrationCsv(samples, &metadata);
  EXPECT_GT(rows.size(), 2000u);
  EXPECT_LE(rows.size(), 20000u);
  ASSERT_NE(metadata.Find("captured_utc"), nullptr);
  EXPECT_EQ(*metadata.Find("captured_utc"), "2026-12-12T14:00:00Z");

  r = Beeloop(fmt::format("calibrate build-lut '{}' -o '{}'", samples.string(), lut_path.string()));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const IntensityLut captured = IntensityLut::Load(lut_path);
  const IntensityLut truth = IntensityLut::Load(TrueLut());
  // The header says which capture and which chip mode the table is of.
  EXPECT_EQ(captured.capture().captured_unix_s, std::stoll(kEpoch));
  EXPECT_EQ(captured.capture().sensor_mode, "bin 4x4, rows 32+64, cols 96+64");
  EXPECT_EQ(captured.sample_count(), rows.size());
  EXPECT_THAT(captured.provenance(), HasSubstr("rule_result: met"));

  // Held-out colours (none of them shown): the nearest-neighbour table
  // against the chip's own response.
  std::unordered_set<std::size_t> shown;
  for (const auto& s : rows) shown.insert(IntensityLut::Index(s.r, s.g, s.b));
  std::mt19937 random(11);
  std::uniform_int_distribution<int> channel(0, 255);
  double worst = 0, sum = 0;
  int held_out = 0;
  while (held_out < 20000) {
    const auto r8 = static_cast<std::uint8_t>(channel(random));
    const auto g8 = static_cast<std::uint8_t>(channel(random));
    const auto b8 = static_cast<std::uint8_t>(channel(random));
    if (shown.contains(IntensityLut::Index(r8, g8, b8))) continue;
    const double error = std::abs(captured.ResponseAt(r8, g8, b8) - truth.ResponseAt(r8, g8, b8));
    worst = std::max(worst, error);
    sum += error;
    ++held_out;
  }
  EXPECT_LT(worst, 1.0);
  EXPECT_LT(sum / held_out, 0.3);
}

TEST_F(CalibrationCaptureTest, AKilledCaptureResumesToTheSameFile) {
  const fs::path whole = dir_.path() / "whole.csv", resumed = dir_.path() / "resumed.csv";
  ASSERT_EQ(Beeloop(CaptureArgs(whole)).exit_code, 0);
  // Killed once its journal holds 3,000 rows (of about 10,000), then, resumed,
  // killed again at 6,000: the second resume reads what the first appended.
  const std::string journal = resumed.string() + ".partial";
  for (const int rows : {3000, 6000}) {
    const std::string script = fmt::format(
        "sh -c \"'{}' {} >/dev/null 2>&1 & pid=\\$!; "
        "while kill -0 \\$pid 2>/dev/null && "
        "[ \\$(cat '{}' 2>/dev/null | wc -l) -lt {} ]; do sleep 0.01; done; "
        "kill -9 \\$pid; wait \\$pid; exit 0\"",
        BEELOOP_CLI, CaptureArgs(resumed), journal, rows);
    ASSERT_EQ(std::system(script.c_str()), 0);
    ASSERT_TRUE(fs::exists(journal)) << "the capture ended before it was killed at " << rows;
    ASSERT_FALSE(fs::exists(resumed));
  }

  // Other settings are refused: the journal's rows were measured another way.
  CommandResult r = Beeloop(CaptureArgs(resumed, "--max-colours 15000"));
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_THAT(r.output,
              HasSubstr("started with max_colours '20000', and is now asked for '15000'"));

  r = Beeloop(CaptureArgs(resumed));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_THAT(r.output, HasSubstr("resuming"));
  EXPECT_FALSE(fs::exists(journal));
  EXPECT_EQ(ReadFile(resumed), ReadFile(whole));
}

TEST_F(CalibrationCaptureTest, ADamagedJournalIsAClearError) {
  const fs::path out = dir_.path() / "damaged.csv";
  {
    std::ofstream journal(out.string() + ".partial");
    journal << "# beeloop_capture_journal: 1\n# captured_utc: 2026-12-12T14:00:00Z\n"
               "r,g,b,response\n0,0,0,108.5\n0,0,x,108.7\n";
  }
  const CommandResult r = Beeloop(CaptureArgs(out));
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_THAT(r.output, HasSubstr("damaged.csv.partial:5: column 'b'"));
  EXPECT_THAT(r.output, HasSubstr("remove it to start the capture afresh"));
}

// The default synthetic chip swings about 180 codes: 800 colours cannot meet
// the rule, and the capture says so (and where) rather than pretending.
TEST_F(CalibrationCaptureTest, ABudgetTooSmallForTheRuleIsReported) {
  const fs::path out = dir_.path() / "wide.csv";
  const CommandResult r = Beeloop(
      fmt::format("calibrate capture configs/hover_hwil_emulated.yaml --set sensor.bin_rows=8 "
                  "--set sensor.bin_cols=8 --frames 1 --settle-s 0 --max-colours 800 -o '{}'",
                  out.string()));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_THAT(r.output, HasSubstr("rule NOT met"));
  EXPECT_THAT(r.output, HasSubstr("the colour budget is spent"));
  EXPECT_THAT(r.output, HasSubstr("warning: the nearest-neighbour LUT may be off"));
  EXPECT_THAT(ReadFile(out), HasSubstr("# rule_result: NOT met"));
}

// Through a real display server: each colour shown in a fullscreen X window
// on Xvfb, the emulated chip reading the screen back. The samples are those
// of the offscreen display, value for value (the X path loses nothing).
TEST_F(CalibrationCaptureTest, ThroughAnXServerTheSamplesAreTheOffscreenOnes) {
  if (std::system("command -v Xvfb >/dev/null") != 0) GTEST_SKIP() << "Xvfb not installed";
  const fs::path x11 = dir_.path() / "x11.csv", offscreen = dir_.path() / "offscreen.csv";
  const std::string small = "--max-colours 729 --set sensor.bin_rows=8 --set sensor.bin_cols=8";
  const std::string script = fmt::format(
      "f=$(mktemp); Xvfb -displayfd 5 -screen 0 640x480x24 -nolisten tcp -noreset 5>$f "
      "2>/dev/null & x=$!; for i in $(seq 100); do [ -s $f ] && break; sleep 0.1; done; "
      "DISPLAY=:$(head -n 1 $f) '{}' {} --set sensor.display=x11 >/dev/null 2>&1; "
      "rc=$?; kill $x; wait $x; rm -f $f; exit $rc",
      BEELOOP_CLI, CaptureArgs(x11, small));
  ASSERT_EQ(std::system(script.c_str()), 0);
  ASSERT_EQ(Beeloop(CaptureArgs(offscreen, small)).exit_code, 0);
  const auto a = beeloop::sensors::ReadCalibrationCsv(x11);
  const auto b = beeloop::sensors::ReadCalibrationCsv(offscreen);
  ASSERT_EQ(a.size(), 729u);
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    ASSERT_EQ(a[i].response_codes, b[i].response_codes) << int{a[i].r} << "," << int{a[i].g};
  }
}

// A bench whose monitor beeloop does not drive (display none) cannot be
// calibrated by it: bad input, before anything is opened or written.
TEST_F(CalibrationCaptureTest, ABenchWithoutADisplayToDriveIsBadInput) {
  const fs::path out = dir_.path() / "none.csv";
  const CommandResult r = Beeloop(
      fmt::format("calibrate capture configs/hover_hwil_serial.yaml --set sensor.display=none "
                  "--set sensor.device=/nonexistent/ttyACM9 -o '{}'",
                  out.string()));
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_THAT(r.output, HasSubstr("capture uses the stimulus display"));
  EXPECT_FALSE(fs::exists(out.string() + ".partial"));
}

}  // namespace
