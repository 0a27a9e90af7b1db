#include "beeloop/core/simulation.hpp"

#include <fmt/format.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <regex>
#include <sstream>
#include <vector>

#include "beeloop/core/recording.hpp"
#include "beeloop/testing/files.hpp"
#include "beeloop/testing/temp_dir.hpp"

namespace beeloop {
namespace {

namespace fs = std::filesystem;
using ::testing::AllOf;
using ::testing::HasSubstr;
using testing::ReadFile;

/// Value of a numeric JSON field (flat search; enough for our own files).
double JsonField(const std::string& json, const std::string& key) {
  std::smatch m;
  std::regex re("\"" + key + "\": (-?[0-9.eE+-]+|null)");
  if (!std::regex_search(json, m, re)) return std::nan("missing");
  return m[1] == "null" ? std::nan("") : std::stod(m[1]);
}

class SimulationTest : public ::testing::Test {
 protected:
  void SetUp() override {
    ::setenv("BEELOOP_PLUGIN_PATH", BEELOOP_FIXTURE_DIR, 1);
    config_ = dir_ / "run.yaml";
    std::ofstream(config_) << R"(run:
  duration_s: 2.0
  loop_rate_hz: 50
  plant_rate_hz: 1000
  plot: false
environment:
  plugin: fixture_world
  wind_mps: 1.0
  wind_start_s: 0.5
sensor:
  plugin: fixture_camera
  resolution_px: 32
flow:
  plugin: fixture_flow
controller:
  plugin: fixture_controller
plant:
  plugin: fixture_plant
)";
  }
  RunResult RunWith(std::vector<std::string> overrides, const std::string& out) {
    overrides.push_back("run.output_dir=" + (dir_ / out).string());
    PluginLoader loader;
    Simulation sim(LoadRunConfig(config_, overrides, loader), loader);
    return sim.Run();
  }
  const testing::TempDir dir_{"sim"};
  fs::path config_;
};

TEST_F(SimulationTest, SameConfigAndSeedGiveByteIdenticalOutputs) {
  RunWith({}, "a");
  RunWith({}, "b");
  const std::string a = ReadFile(dir_ / "a" / "timeseries.csv");
  ASSERT_GT(a.size(), 1000u);
  EXPECT_EQ(a, ReadFile(dir_ / "b" / "timeseries.csv"));
  EXPECT_EQ(ReadFile(dir_ / "a" / "metrics.json"), ReadFile(dir_ / "b" / "metrics.json"));
  // The resolved configs differ only in output_dir.
  EXPECT_THAT(ReadFile(dir_ / "a" / "config.yaml"), HasSubstr("plugin: fixture_camera"));
}

TEST_F(SimulationTest, WritesDocumentedColumnsAtTheLoopRate) {
  RunResult r = RunWith({}, "cols");
  const std::string csv = ReadFile(dir_ / "cols" / "timeseries.csv");
  const std::string header = csv.substr(0, csv.find('\n'));
  EXPECT_EQ(header, fmt::format("{}", fmt::join(beeloop::TimeSeriesColumnNames(), ",")));
  EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), 1 + 100);  // 2 s at 50 Hz
  EXPECT_EQ(r.timing.ticks, 100);
  EXPECT_FALSE(r.real_time);
  EXPECT_EQ(r.metrics.status, "completed");
}

// The vector path every stage took is in the metadata (a speed aim of
// docs/performance.md). The test asks
// the compiler that built it, which is the one that built the library.
TEST_F(SimulationTest, MetadataRecordsTheSimdPath) {
  RunWith({}, "simd");
  const std::string meta = ReadFile(dir_ / "simd" / "metadata.json");
#if defined(__AVX512F__)
  EXPECT_THAT(meta, HasSubstr("\"simd\": \"x86-64 AVX-512\""));
#elif defined(__AVX2__)
  EXPECT_THAT(meta, HasSubstr("\"simd\": \"x86-64 AVX2\""));
#elif defined(__SSE4_2__)
  EXPECT_THAT(meta, HasSubstr("\"simd\": \"x86-64 SSE4.2\""));
#elif defined(__SSE2__)
  EXPECT_THAT(meta, HasSubstr("\"simd\": \"x86-64 SSE2\""));
#else
  EXPECT_THAT(meta, HasSubstr("\"simd\": \""));
#endif
}

TEST_F(SimulationTest, CalibrationPanMeasuresThePinholeGain) {
  RunWith({}, "cal");
  const std::string meta = ReadFile(dir_ / "cal" / "metadata.json");
  // 32 px across 90 deg: focal length 16 px; a wall 1 m away moving at 1 m/s
  // flows at 16 px/s, leftwards for +X motion and downwards for +Z motion.
  // The fixture's central differences over-read texture of period P px by
  // (2 pi / P) / sin(2 pi / P): 7 % for X (P = 9.8 px), 13 % for Z (P = 7.5 px).
  EXPECT_NEAR(JsonField(meta, "lateral_px_per_s_per_mps"), -16.0 * 1.07, 0.4);
  EXPECT_NEAR(JsonField(meta, "vertical_px_per_s_per_mps"), 16.0 * 1.125, 0.4);
  EXPECT_THAT(meta, HasSubstr("calibration pan"));
}

TEST_F(SimulationTest, LatencyDelaysTheAppliedCommandByWholeTicks) {
  // 40 ms latency at 50 Hz is two ticks: the command applied at tick k is the
  // one computed at tick k - 2 (recorded in the same file).
  RunWith({"run.latency_s=0.04"}, "lat");
  std::ifstream in(dir_ / "lat" / "timeseries.csv");
  std::string line;
  std::getline(in, line);
  const std::vector<std::string> cols = beeloop::TimeSeriesColumnNames();
  const auto cmd = std::find(cols.begin(), cols.end(), "cmd_thrust_N") - cols.begin();
  const auto applied = std::find(cols.begin(), cols.end(), "applied_thrust_N") - cols.begin();
  std::vector<double> c, a;
  while (std::getline(in, line)) {
    std::vector<double> v;
    std::stringstream ss(line);
    std::string item;
    while (std::getline(ss, item, ',')) v.push_back(std::stod(item));
    c.push_back(v[cmd]);
    a.push_back(v[applied]);
  }
  ASSERT_GT(c.size(), 10u);
  // The record shows the command in force over the first plant step of tick k:
  // with two ticks of latency, the one computed at tick k - 2.
  int differing = 0;
  for (std::size_t k = 2; k < c.size(); ++k) {
    EXPECT_DOUBLE_EQ(a[k], c[k - 2]) << k;
    if (c[k] != c[k - 2]) ++differing;
  }
  // The gust makes the commands vary tick to tick, so a latency of 0 or 1
  // tick would have failed the comparison above.
  EXPECT_GT(differing, 20);
}

TEST_F(SimulationTest, RealTimeAccountingReflectsABlockingSensor) {
  // A sensor that blocks 30 ms per capture at 50 Hz (20 ms period) misses
  // every deadline; one that blocks 2 ms misses none and is busy >= 2 ms.
  RunResult slow = RunWith(
      {"sensor.plugin=fixture_camera_hw", "sensor.capture_delay_s=0.03", "run.duration_s=0.2"},
      "slow");
  EXPECT_TRUE(slow.real_time);  // chosen automatically: a hardware plugin is loaded
  EXPECT_EQ(slow.timing.ticks, 10);
  EXPECT_EQ(slow.timing.deadline_misses, 10);
  EXPECT_GE(slow.timing.busy_min_s, 0.03);
  EXPECT_GE(slow.timing.lateness_max_s, 0.01 * 8);  // 10 ms later each tick
  const std::string meta = ReadFile(dir_ / "slow" / "metadata.json");
  EXPECT_EQ(JsonField(meta, "deadline_misses"), 10);
  EXPECT_THAT(meta, HasSubstr("\"clock\": \"real_time\""));

  RunResult ok =
      RunWith({"sensor.capture_delay_s=0.002", "run.clock=real_time", "run.duration_s=0.2"}, "ok");
  EXPECT_TRUE(ok.real_time);
  EXPECT_GE(ok.timing.busy_min_s, 0.002);
  EXPECT_GE(ok.timing.sensor_mean_s, 0.002);
  // Paced: the run cannot finish before its virtual duration has elapsed.
  EXPECT_GE(ok.wall_time_s, 0.2 - 0.02);
}

TEST_F(SimulationTest, LeavingTheFlightVolumeEndsTheRunWithAStatus) {
  // No thrust authority (mass mismatch): the fixture plant falls to the ground.
  RunResult r = RunWith({"controller.mass_kg=1e-6"}, "fall");
  EXPECT_EQ(r.metrics.status, "hit_ground");
  EXPECT_LT(r.virtual_time_s, 2.0);
  EXPECT_THAT(ReadFile(dir_ / "fall" / "metrics.json"), HasSubstr("\"status\": \"hit_ground\""));
}

// A plugin that throws is named with its slot and where the run was: the
// calibration pan or the tick; the folder records the same message.
TEST_F(SimulationTest, AFailureNamesTheSlotThePluginAndThePhase) {
  for (const auto& [fail_at, where] :
       {std::pair<std::string, std::string>{"1.0", "at tick 50 (t = 1 s)"},
        std::pair<std::string, std::string>{"0", "during calibration pan 'calibration_h'"}}) {
    SCOPED_TRACE(where);
    try {
      (void)RunWith({"flow.fail_at_s=" + fail_at}, "fail_" + fail_at);
      FAIL() << "expected the run to fail";
    } catch (const Error& e) {
      EXPECT_THAT(e.what(), HasSubstr("flow plugin 'fixture_flow' failed " + where +
                                      ": fixture flow fails as configured"));
    }
    const fs::path folder = dir_ / ("fail_" + fail_at);
    if (fail_at == "0") {
      // Before the first tick: nothing recorded, so nothing written.
      EXPECT_FALSE(fs::exists(folder));
      EXPECT_FALSE(fs::exists(dir_ / ("fail_" + fail_at + ".partial")));
      continue;
    }
    const std::string metrics = testing::ReadFile(folder / "metrics.json");
    EXPECT_THAT(metrics, AllOf(HasSubstr("\"status\": \"failed\""),
                               HasSubstr("flow plugin 'fixture_flow' failed " + where)));
  }
}

/// The test's configuration with `sensors:` in place of `sensor:` and `flow:`:
/// the same first sensor, and `second` (YAML lines of a second entry).
std::string WithSensorList(const std::string& text, const std::string& second) {
  const std::string one =
      "sensor:\n  plugin: fixture_camera\n  resolution_px: 32\nflow:\n  plugin: fixture_flow\n";
  const auto at = text.find(one);
  EXPECT_NE(at, std::string::npos);
  std::string out = text;
  return out.replace(
      at, one.size(),
      "sensors:\n  - name: front\n    plugin: fixture_camera\n    resolution_px: 32\n"
      "    flow:\n      plugin: fixture_flow\n" +
          second);
}

/// Points config_ at a copy of the test's configuration in the `sensors:`
/// form, with `second` as its second entry.
void UseSensorList(const fs::path& dir, fs::path* config, const std::string& stem,
                   const std::string& second) {
  const std::string text = ReadFile(*config);
  *config = dir / (stem + ".yaml");
  std::ofstream(*config) << WithSensorList(text, second);
}

/// A time series as columns by name.
std::map<std::string, std::vector<std::string>> Columns(const fs::path& csv) {
  std::istringstream in(ReadFile(csv));
  std::string line;
  std::getline(in, line);
  std::vector<std::string> names;
  std::istringstream header(line);
  for (std::string name; std::getline(header, name, ',');) names.push_back(name);
  std::map<std::string, std::vector<std::string>> out;
  while (std::getline(in, line)) {
    std::istringstream row(line);
    std::size_t k = 0;
    for (std::string v; std::getline(row, v, ',') && k < names.size(); ++k)
      out[names[k]].push_back(v);
  }
  return out;
}

// A second sensor that is the first's twin runs through the same capture,
// attitude and flow as the first: its flow columns are the first's, value for
// value. Adding it leaves the first sensor's run as it was, byte for byte,
// and the controller is handed both, in the list's order.
TEST_F(SimulationTest, ATwinSecondSensorGivesTheFirstsFlowAndLeavesTheRunAsItWas) {
  RunWith({}, "one");
  UseSensorList(dir_.path(), &config_, "two",
                "  - name: twin\n    plugin: fixture_camera\n"
                "    resolution_px: 32\n    flow: {plugin: fixture_flow}\n");
  const RunResult r = RunWith({"controller.record_sensors=true"}, "two");
  ASSERT_EQ(r.metrics.status, "completed");
  auto one = Columns(dir_ / "one" / "timeseries.csv");
  auto two = Columns(dir_ / "two" / "timeseries.csv");
  for (const auto& [name, values] : one) EXPECT_EQ(two.at(name), values) << name;
  for (const char* c : {"flow_x_px_per_s", "flow_y_px_per_s", "flow_confidence", "flow_valid_px"}) {
    EXPECT_EQ(two.at(std::string("twin_") + c), two.at(c)) << c;
  }
  EXPECT_EQ(two.at("controller_sensors"), std::vector<std::string>(100, "2"));
  EXPECT_EQ(two.at("controller_last_sensor_flow_x_px_per_s"), two.at("twin_flow_x_px_per_s"));
  // Its cost counts: the components list it, and the totals add it.
  const std::string meta = ReadFile(dir_ / "two" / "metadata.json");
  EXPECT_THAT(meta, AllOf(HasSubstr("\"twin_sensor\": {"), HasSubstr("\"twin_flow\": {")));
  EXPECT_THAT(ReadFile(dir_ / "two" / "config.yaml"), HasSubstr("  - name: twin\n"));
}

// A sensor at a third of the loop rate takes a frame every third tick and
// holds its flow between them; its flow is then per second over the three
// ticks between its frames, about the mean of the first sensor's over them.
TEST_F(SimulationTest, ASlowerSensorHoldsItsFlowBetweenItsFrames) {
  UseSensorList(dir_.path(), &config_, "slow",
                "  - name: slow\n    plugin: fixture_camera\n    resolution_px: 32\n"
                "    frame_rate_hz: 16.666666666666668\n    flow: {plugin: fixture_flow}\n");
  const RunResult r = RunWith({"controller.record_sensors=true"}, "slow");
  ASSERT_EQ(r.metrics.status, "completed");
  auto c = Columns(dir_ / "slow" / "timeseries.csv");
  // The wind pushes the body along X: the flow along u.
  const auto& slow = c.at("slow_flow_x_px_per_s");
  const auto& first = c.at("flow_x_px_per_s");
  const auto& fresh = c.at("controller_last_sensor_fresh");
  double worst = 0, largest = 0;
  for (std::size_t k = 0; k < slow.size(); ++k) {
    EXPECT_EQ(fresh[k], k % 3 == 0 ? "1" : "0") << k;
    if (k % 3 != 0) {
      EXPECT_EQ(slow[k], slow[k - 1]) << k;
    } else if (k >= 3) {
      const double mean =
          (std::stod(first[k]) + std::stod(first[k - 1]) + std::stod(first[k - 2])) / 3;
      worst = std::max(worst, std::abs(std::stod(slow[k]) - mean));
      largest = std::max(largest, std::abs(mean));
    }
  }
  EXPECT_GT(largest, 1.0) << "the body moved, so the check had something to see";
  EXPECT_LT(worst, 0.05 * largest) << "largest " << largest;
}

// A second sensor's failure names its entry, its plugin and the tick.
TEST_F(SimulationTest, ASecondSensorsFailureNamesItsEntry) {
  UseSensorList(dir_.path(), &config_, "failing",
                "  - name: down\n    plugin: fixture_camera\n    flow: "
                "{plugin: fixture_flow, fail_at_s: 1.0}\n");
  try {
    (void)RunWith({}, "failing");
    FAIL() << "expected the run to fail";
  } catch (const Error& e) {
    EXPECT_THAT(e.what(), HasSubstr("sensors.down.flow plugin 'fixture_flow' failed at tick 50 "
                                    "(t = 1 s): fixture flow fails as configured"));
  }
}

TEST(ConvergenceTimeTest, MatchesHandComputedExample) {
  // 10 Hz samples: quiet, a peak at 1.0 s, decays under 0.1 at 1.6 s and stays.
  std::vector<double> t, v;
  for (int i = 0; i <= 40; ++i) {
    t.push_back(0.1 * i);
    const double ti = 0.1 * i;
    v.push_back(ti < 0.5 ? 0.0 : ti <= 1.0 ? ti : std::max(0.0, 1.0 - 1.5 * (ti - 1.0)));
  }
  // After the peak, v(1.5) = 0.25, v(1.6) = 0.1, then 0: first under 0.2 at 1.6.
  EXPECT_NEAR(ConvergenceTime(t, v, 0.2, 0.5), 1.6, 1e-9);
  // The quiet start before the peak does not count.
  EXPECT_GT(ConvergenceTime(t, v, 0.2, 0.3), 1.0);
  // An excursion inside the following 0.5 s moves convergence past it...
  v[19] = 0.5;
  EXPECT_NEAR(ConvergenceTime(t, v, 0.2, 0.5), 2.0, 1e-9);
  // ...one after the hold interval does not (the paper's definition).
  v[19] = 0;
  v[30] = 0.5;
  EXPECT_NEAR(ConvergenceTime(t, v, 0.2, 0.5), 1.6, 1e-9);
  // Not enough quiet time before the end of the record: never.
  EXPECT_TRUE(std::isnan(ConvergenceTime(t, v, 0.2, 2.5)));
  // Never above the threshold at all: converged from the first sample.
  EXPECT_DOUBLE_EQ(ConvergenceTime(t, v, 2.0, 0.5), 0.0);
}

// Settling on signals whose answer is known by construction (100 Hz, 30 s).
TEST(SettlingTest, TellsASustainedOscillationFromADecayingOneAndFromNoise) {
  std::vector<double> t;
  for (int i = 0; i < 3000; ++i) t.push_back(0.01 * i);
  auto signal = [&](auto&& f) {
    std::vector<double> v;
    for (double s : t) v.push_back(f(s));
    return v;
  };
  const double kPi = 3.14159265358979;
  // 0.3 m/s at 1 Hz to the end: a limit cycle, whatever the convergence time says.
  EXPECT_EQ(Settling(t, signal([&](double s) { return 0.3 * std::sin(2 * kPi * s); }), 0.1, 2.0),
            "limit_cycle");
  // The same swing dying out with a 5 s time constant: still 0.37 m/s at the
  // window's start (20 s), but halving in less than 5 s: not sustained.
  EXPECT_EQ(
      Settling(t, signal([&](double s) { return 20 * std::exp(-s / 5) * std::sin(2 * kPi * s); }),
               0.1, std::nan("")),
      "not_converged");
  // An oscillation under the threshold is not one that matters.
  EXPECT_EQ(Settling(t, signal([&](double s) { return 0.05 * std::sin(2 * kPi * s); }), 0.1, 4.0),
            "converged");
  // Noise well under the threshold with one spike above it: a converged run
  // that was knocked once, not a cycle (sign changes galore, but no sustained swing).
  std::uint64_t x = 12345;
  auto noise = [&]() {  // uniform in [-1, 1), a fixed sequence
    x = x * 6364136223846793005ULL + 1442695040888963407ULL;
    return static_cast<double>(x >> 11) / 4503599627370496.0 - 1.0;
  };
  std::vector<double> knocked = signal([&](double) { return 0.04 * noise(); });
  knocked[2500] = 0.15;
  EXPECT_EQ(Settling(t, knocked, 0.1, 3.0), "converged");
  // A slow drift that never settles (one swing in the window) is not a cycle.
  EXPECT_EQ(Settling(t, signal([&](double s) { return 0.02 * s; }), 0.1, std::nan("")),
            "not_converged");
  // Too short a record to judge: the convergence time decides.
  EXPECT_EQ(Settling({0, 0.01}, {1, -1}, 0.1, 0.0), "converged");
}

TEST(DeriveSeedTest, DiffersPerSlotAndIsStable) {
  EXPECT_NE(DeriveSeed(1, "sensor"), DeriveSeed(1, "flow"));
  EXPECT_NE(DeriveSeed(1, "sensor"), DeriveSeed(2, "sensor"));
  // Pinned across builds: every seeded result depends on these. The values
  // are from an independent implementation of FNV-1a and the SplitMix64
  // finaliser (Python, integers mod 2^64).
  EXPECT_EQ(DeriveSeed(1, "sensor"), 5526808873933123711ULL);
  EXPECT_EQ(DeriveSeed(1, "flow"), 3721065528885544913ULL);
  EXPECT_EQ(DeriveSeed(7, "imu"), 5154336948307674558ULL);
  EXPECT_EQ(DeriveSeed(0, "calibration_h"), 16729891266905303232ULL);
}

}  // namespace
}  // namespace beeloop
