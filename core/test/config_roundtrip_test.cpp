// Property test of the resolved configuration: whatever a run's strings hold
// (line breaks, quotes, YAML indicators, control characters, non-ASCII, text
// that reads as a number or a bool), the config.yaml it writes loads again to
// the same values. The oracle is independent of the writer: the values given
// (or what LoadRunConfig made of the --set text) against what yaml-cpp's
// parser, through LoadRunConfig, reads back.

#include <fmt/format.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>
#include <set>
#include <sstream>

#include "beeloop/core/config.hpp"
#include "beeloop/testing/temp_dir.hpp"

namespace beeloop {
namespace {

namespace fs = std::filesystem;

const char* kBase = R"(run:
  duration_s: 1.0
  loop_rate_hz: 50
environment:
  plugin: fixture_world
sensor:
  plugin: fixture_camera
flow:
  plugin: fixture_flow
controller:
  plugin: fixture_controller
plant:
  plugin: fixture_plant
)";

/// Pieces that break naive YAML writers, and whole values that YAML reads as
/// something other than a string when they are not quoted.
const std::vector<std::string> kAtoms = {
    "\n",   "\r\n",   "\r",     "\t",       "\"",
    "'",    "\\",     "\\n",    "#",        " #",
    "# x",  "&a",     "*a",     ":",        ": ",
    "- ",   "{",      "}",      "[",        "]",
    ",",    "?",      "|",      ">",        "%",
    "@",    "`",      "!",      "!foo",     "---",
    "...",  " ",      "  ",     "é",        "日本",
    "😀",    "\u2028", "\u2029", "\xc2\x85", "\xef\xbb\xbf",
    "\x01", "\x7f",   "\x1b",   "\x0b",     std::string(1, '\0'),
    "yes",  "no",     "1e3",    "~",        "null",
    "true", "0x1F",   "-",      ".inf",     "=",
    "a.b",  "/",      "runs/x", "\xff",     "\xe2\x80",
    "\xc3", "\x80",
};
const std::vector<std::string> kWhole = {"",     " ",     "yes",    "no",   "1e3",  "~",
                                         "null", "true",  "- x",    "a: b", "#",    "12",
                                         "-0",   " lead", "trail ", "\n",   "\"\"", "''"};

class Generator {
 public:
  explicit Generator(std::uint32_t seed) : random_(seed) {}
  /// Any bytes, biased towards the pieces above; `utf8` keeps to well-formed UTF-8.
  std::string String(bool utf8) {
    if (Pick(6) == 0) return kWhole[Pick(kWhole.size())];
    std::string s;
    const std::size_t n = Pick(10);
    for (std::size_t i = 0; i < n; ++i) {
      switch (Pick(3)) {
        case 0: {
          const std::string& atom = kAtoms[Pick(kAtoms.size())];
          if (utf8 && (atom == "\xff" || atom == "\xe2\x80" || atom == "\xc3" || atom == "\x80")) {
            s += "x";
          } else {
            s += atom;
          }
          break;
        }
        case 1:
          s.push_back(static_cast<char>(0x20 + Pick(0x5f)));  // printable ASCII
          break;
        default:
          s.push_back(static_cast<char>(utf8 ? 0x20 + Pick(0x5f) : Pick(256)));
      }
    }
    return s;
  }
  std::size_t Pick(std::size_t n) {
    return std::uniform_int_distribution<std::size_t>(0, n - 1)(random_);
  }
  double Uniform(double lo, double hi) {
    return std::uniform_real_distribution<double>(lo, hi)(random_);
  }

 private:
  std::mt19937 random_;
};

/// `s` as a YAML double-quoted scalar by yaml-cpp's own emitter: a writer
/// other than the one under test, for --set values.
std::string EmitterQuoted(const std::string& s) {
  YAML::Emitter out;
  out << YAML::DoubleQuoted << s;
  return out.c_str();
}

class ConfigRoundTripTest : public ::testing::Test {
 protected:
  void SetUp() override { ::setenv("BEELOOP_PLUGIN_PATH", BEELOOP_FIXTURE_DIR, 1); }
  /// Every value and plugin of `b` equals `a`'s.
  static void ExpectSameRun(const RunConfig& a, const RunConfig& b) {
    EXPECT_EQ(a.run.values(), b.run.values());
    ASSERT_EQ(a.slots.size(), b.slots.size());
    for (const auto& [slot, sc] : a.slots) {
      EXPECT_EQ(sc.plugin, b.slots.at(slot).plugin) << slot;
      EXPECT_EQ(sc.params.values(), b.slots.at(slot).params.values()) << slot;
    }
  }
  const testing::TempDir dir_{"config_roundtrip"};
  const fs::path base_ = dir_.Write("base.yaml", kBase);
};

// The run section's free string (output_dir, as `-o` sets it: any bytes),
// numbers and bools through --set, and --set text with line breaks in the
// comments; the configuration's source path holds them too.
TEST_F(ConfigRoundTripTest, ArbitraryStringsAndOverridesLoadBackToTheSameRun) {
  Generator g(20240615);
  PluginLoader loader;
  std::size_t loaded = 0, refused = 0;
  for (int trial = 0; trial < 400; ++trial) {
    SCOPED_TRACE(fmt::format("trial {}", trial));
    std::vector<std::string> overrides = {
        fmt::format("run.latency_s={}", g.Uniform(0, 10)),
        fmt::format("sensor.fov_deg={}", g.Uniform(1, 170)),
        fmt::format("run.seed={}", g.Pick(1000000)),
        fmt::format("run.plot={}", g.Pick(2) ? "true" : "false"),
        std::string("run.clock=") + (g.Pick(2) ? "virtual" : "'auto'"),
    };
    std::string wanted_dir;
    const std::size_t how = g.Pick(3);
    if (how == 0) {
      // Quoted by another writer: must arrive exactly.
      wanted_dir = g.String(true);
      overrides.push_back("run.output_dir=" + EmitterQuoted(wanted_dir));
    } else if (how == 1) {
      // Raw text: whatever YAML makes of it, if anything.
      overrides.push_back("run.output_dir=" + g.String(false));
    }
    RunConfig config;
    try {
      config = LoadRunConfig(base_, overrides, loader);
    } catch (const ConfigError& e) {
      ASSERT_EQ(how, 1u) << e.what();  // only raw text may be refused
      ++refused;
      continue;
    }
    if (how == 0) {
      EXPECT_EQ(config.run.GetString("output_dir"), wanted_dir);
    }
    if (how == 2) config.run.Set("output_dir", g.String(false));  // as `-o` sets it
    config.source = "configs/" + g.String(false) + ".yaml";
    const std::string resolved = ResolvedConfigYaml(config);

    const fs::path again_path = dir_.Write(fmt::format("resolved{}.yaml", trial), resolved);
    RunConfig again;
    try {
      again = LoadRunConfig(again_path, {}, loader);
    } catch (const ConfigError& e) {
      ADD_FAILURE() << "the resolved configuration does not load: " << e.what() << "\n" << resolved;
      continue;
    }
    ++loaded;
    ExpectSameRun(config, again);
    // The comments say what the run was made of, each on its own line.
    std::istringstream lines(resolved);
    std::string line;
    std::vector<std::string> commented;
    while (std::getline(lines, line)) {
      if (line.rfind("# --set ", 0) == 0) {
        commented.push_back(YAML::Load(line.substr(8)).as<std::string>());
      }
    }
    EXPECT_EQ(commented, overrides);
    // Written again from the reloaded run: the same values, the same bytes.
    const std::string again_text = ResolvedConfigYaml(again);
    EXPECT_EQ(again_text.substr(again_text.find("\nrun:")),
              resolved.substr(resolved.find("\nrun:")));
  }
  // Both branches were exercised.
  EXPECT_GT(loaded, 300u);
  EXPECT_GT(refused, 0u);
}

// A plugin's string parameters (free, and a choice whose values need quotes)
// through the resolved YAML and back through the validation a slot gets.
TEST_F(ConfigRoundTripTest, PluginStringParametersLoadBackUnchanged) {
  ParamInfo label;
  label.name = "label";
  label.type = ParamType::kString;
  label.default_value = "\"\"";
  ParamInfo mode = label;
  mode.name = "mode";
  mode.default_value = "\"a: b\"";
  mode.choices = {"a: b", "yes", "~", "", "#x"};
  ClassInfo info;
  info.slot = "sensor";
  info.name = "fixture_camera";
  info.params = {label, mode};

  Generator g(7);
  PluginLoader loader;
  RunConfig config = LoadRunConfig(base_, {}, loader);
  for (int trial = 0; trial < 400; ++trial) {
    SCOPED_TRACE(fmt::format("trial {}", trial));
    ParameterSet params;
    params.Set("label", g.String(trial % 2 == 0));
    params.Set("mode", mode.choices[g.Pick(mode.choices.size())]);
    config.slots.at("sensor").params = params;
    std::string resolved = ResolvedConfigYaml(config);
    // The slot's own validation takes its parameters alone, without `plugin`.
    const std::string plugin_line = "  plugin: fixture_camera\n";
    ASSERT_NE(resolved.find(plugin_line), std::string::npos) << resolved;
    resolved.erase(resolved.find(plugin_line), plugin_line.size());
    ParameterSet again;
    try {
      again = ValidateSlotParameters(resolved, "sensor", info);
    } catch (const ConfigError& e) {
      ADD_FAILURE() << e.what() << "\n" << resolved;
      continue;
    }
    EXPECT_EQ(again.values(), params.values()) << resolved;
  }
}

// Line breaks in the values and comments cannot add YAML: the written text
// has exactly one line per setting (and per comment).
TEST_F(ConfigRoundTripTest, EveryValueAndCommentIsOneLine) {
  PluginLoader loader;
  RunConfig config =
      LoadRunConfig(base_, {"run.output_dir=\"a\\nb: 1\\n#c\"", "run.seed=\n  3"}, loader);
  config.source = "x\nrun: {}";
  const std::string resolved = ResolvedConfigYaml(config);
  std::size_t settings = config.run.values().size() + 1;  // and the `run:` line
  for (const auto& [slot, sc] : config.slots) {
    settings += sc.params.values().size() + 2;
    // and one `group:` line per sub-section (fixture_camera's `dark:`)
    std::set<std::string> groups;
    for (const auto& [key, value] : sc.params.values()) {
      if (key.find('.') != std::string::npos) groups.insert(key.substr(0, key.find('.')));
    }
    settings += groups.size();
  }
  EXPECT_EQ(static_cast<std::size_t>(std::count(resolved.begin(), resolved.end(), '\n')),
            settings + 1 + config.overrides.size())
      << resolved;
  EXPECT_THAT(resolved, ::testing::HasSubstr("  output_dir: \"a\\nb: 1\\n#c\"\n"));
  EXPECT_THAT(resolved, ::testing::HasSubstr("# --set \"run.seed=\\n  3\"\n"));
}

}  // namespace
}  // namespace beeloop
