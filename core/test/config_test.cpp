#include "beeloop/core/config.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>

#include "beeloop/testing/run_command.hpp"
#include "beeloop/testing/temp_dir.hpp"

namespace beeloop {
namespace {

namespace fs = std::filesystem;
using ::testing::AllOf;
using ::testing::HasSubstr;
using ::testing::MatchesRegex;
using ::testing::Not;

const char* kValid = R"(run:
  duration_s: 1.0
  loop_rate_hz: 50
environment:
  plugin: fixture_world
sensor:
  plugin: fixture_camera
  resolution_px: 16
flow:
  plugin: fixture_flow
controller:
  plugin: fixture_controller
plant:
  plugin: fixture_plant
)";

class ConfigTest : public ::testing::Test {
 protected:
  void SetUp() override { ::setenv("BEELOOP_PLUGIN_PATH", BEELOOP_FIXTURE_DIR, 1); }

  std::string ErrorOf(const fs::path& p, const std::vector<std::string>& overrides = {}) {
    PluginLoader loader;
    try {
      (void)LoadRunConfig(p, overrides, loader);
    } catch (const ConfigError& e) {
      return e.what();
    }
    return "no error";
  }
  /// Exit code and stderr of `beeloop validate FILE`.
  testing::CommandResult Cli(const fs::path& p) {
    return testing::RunCommand(BEELOOP_CLI, "validate '" + p.string() + "'",
                               testing::Capture::kStderr);
  }
  std::string Replace(std::string text, const std::string& from, const std::string& to) {
    auto pos = text.find(from);
    EXPECT_NE(pos, std::string::npos) << from;
    return text.replace(pos, from.size(), to);
  }
  const testing::TempDir dir_{"config"};
};

TEST_F(ConfigTest, ValidConfigLoadsWithDefaultsFilledIn) {
  PluginLoader loader;
  RunConfig c = LoadRunConfig(dir_.Write("ok.yaml", kValid), {}, loader);
  EXPECT_DOUBLE_EQ(c.run.GetDouble("loop_rate_hz"), 50);
  EXPECT_DOUBLE_EQ(c.run.GetDouble("plant_rate_hz"), 10000);  // default
  EXPECT_EQ(c.slots.at("sensor").params.GetInt("resolution_px"), 16);
  EXPECT_DOUBLE_EQ(c.slots.at("sensor").params.GetDouble("fov_deg"), 90);  // default
  EXPECT_EQ(c.slots.at("sensor").params.Origin("resolution_px"),
            dir_.Write("ok.yaml", kValid).string() + ":8:18");
}

TEST_F(ConfigTest, OverridesReplaceValuesAndAreChecked) {
  PluginLoader loader;
  const fs::path p = dir_.Write("ok.yaml", kValid);
  RunConfig c = LoadRunConfig(p, {"sensor.resolution_px=64", "run.seed=7"}, loader);
  EXPECT_EQ(c.slots.at("sensor").params.GetInt("resolution_px"), 64);
  EXPECT_EQ(c.run.GetInt("seed"), 7);
  EXPECT_THAT(ErrorOf(p, {"sensor.resolution_px=-3"}), HasSubstr("from --set"));
  EXPECT_THAT(ErrorOf(p, {"sensor.resolution=64"}), HasSubstr("did you mean 'resolution_px'"));
  EXPECT_THAT(ErrorOf(p, {"nonsense"}), HasSubstr("SECTION.KEY=VALUE"));
}

TEST_F(ConfigTest, ResolvedConfigLoadsBackToTheSameValues) {
  PluginLoader loader;
  RunConfig c = LoadRunConfig(dir_.Write("ok.yaml", kValid), {"run.latency_s=0.003"}, loader);
  const std::string resolved = ResolvedConfigYaml(c);
  RunConfig again = LoadRunConfig(dir_.Write("resolved.yaml", resolved), {}, loader);
  const std::string again_text = ResolvedConfigYaml(again);
  EXPECT_EQ(again_text.substr(again_text.find("\nrun:")), resolved.substr(resolved.find("\nrun:")));
  EXPECT_DOUBLE_EQ(again.run.GetDouble("latency_s"), 0.003);
}

// The attitude source's section may be left out (the true attitude, as the
// paper's set-up and every configuration written before it) or named by its
// plugin alone; an unknown one is named with its line.
TEST_F(ConfigTest, TheImuSectionIsOptionalAndMayBeJustThePluginName) {
  PluginLoader loader;
  RunConfig c = LoadRunConfig(dir_.Write("no_imu.yaml", kValid), {}, loader);
  EXPECT_EQ(c.slots.at("imu").plugin, "ideal");
  EXPECT_THAT(ResolvedConfigYaml(c), HasSubstr("\nimu:\n  plugin: ideal\n"));
  const std::string named = std::string(kValid) + "imu: mems_gyro\n";
  c = LoadRunConfig(dir_.Write("named.yaml", named), {"imu.sample_rate_hz=500"}, loader);
  EXPECT_EQ(c.slots.at("imu").plugin, "mems_gyro");
  EXPECT_DOUBLE_EQ(c.slots.at("imu").params.GetDouble("sample_rate_hz"), 500);
  c = LoadRunConfig(dir_.Write("no_imu.yaml", kValid), {"imu.plugin=mems_gyro"}, loader);
  EXPECT_EQ(c.slots.at("imu").plugin, "mems_gyro");
  EXPECT_THAT(ErrorOf(dir_.Write("bad_imu.yaml", std::string(kValid) + "imu: ideall\n")),
              AllOf(HasSubstr("bad_imu.yaml:15:6"), HasSubstr("imu.plugin"),
                    HasSubstr("did you mean 'ideal'")));
}

const char* kSensors = R"(run:
  duration_s: 1.0
  loop_rate_hz: 50
environment:
  plugin: fixture_world
sensors:
  - name: front
    plugin: fixture_camera
    resolution_px: 16
    flow:
      plugin: fixture_flow
  - name: down
    plugin: fixture_camera
    frame_rate_hz: 25
    flow: {plugin: fixture_flow}
controller:
  plugin: fixture_controller
plant:
  plugin: fixture_plant
)";

// `sensors:` puts its first entry in the sensor and flow slots (what every
// one-sensor reader reads) and keeps the others, each with its own
// parameters and ticks per frame; `sensors.NAME.KEY` reaches either kind,
// and the resolved configuration loads back to the same entries.
TEST_F(ConfigTest, ASensorListFillsTheSlotsWithItsFirstEntryAndKeepsTheOthers) {
  PluginLoader loader;
  const fs::path p = dir_.Write("sensors.yaml", kSensors);
  RunConfig c = LoadRunConfig(p, {}, loader);
  EXPECT_EQ(c.first_sensor_name, "front");
  EXPECT_EQ(c.slots.at("sensor").params.GetInt("resolution_px"), 16);
  EXPECT_EQ(c.slots.at("flow").plugin, "fixture_flow");
  ASSERT_EQ(c.extra_sensors.size(), 1u);
  EXPECT_EQ(c.extra_sensors[0].name, "down");
  EXPECT_EQ(c.extra_sensors[0].frame_divisor, 2);
  EXPECT_EQ(c.extra_sensors[0].sensor.plugin, "fixture_camera");
  c = LoadRunConfig(p,
                    {"sensors.down.resolution_px=8", "sensors.front.resolution_px=32",
                     "sensors.down.frame_rate_hz=10", "sensor.fov_deg=70"},
                    loader);
  EXPECT_EQ(c.extra_sensors[0].sensor.params.GetInt("resolution_px"), 8);
  EXPECT_EQ(c.extra_sensors[0].frame_divisor, 5);
  EXPECT_EQ(c.slots.at("sensor").params.GetInt("resolution_px"), 32);
  EXPECT_DOUBLE_EQ(c.slots.at("sensor").params.GetDouble("fov_deg"), 70);
  const std::string resolved = ResolvedConfigYaml(c);
  EXPECT_THAT(resolved, HasSubstr("\nsensors:\n  - name: front\n"));
  EXPECT_THAT(resolved, HasSubstr("\n  - name: down\n    frame_rate_hz: 10"));
  RunConfig again = LoadRunConfig(dir_.Write("resolved.yaml", resolved), {}, loader);
  const std::string again_text = ResolvedConfigYaml(again);
  EXPECT_EQ(again_text.substr(again_text.find("\nrun:")), resolved.substr(resolved.find("\nrun:")));
  EXPECT_EQ(again.extra_sensors[0].frame_divisor, 5);
}

// `enabled: false` leaves an entry out, from the file or by --set (how a
// sweep varies the number of sensors); with the first entry off, the next
// one fills the slots, and the resolved configuration lists what ran.
TEST_F(ConfigTest, ASensorSwitchedOffIsLeftOutAndTheNextFillsTheSlots) {
  PluginLoader loader;
  const std::string three =
      Replace(kSensors, "    flow: {plugin: fixture_flow}\n",
              "    flow: {plugin: fixture_flow}\n  - name: side\n    plugin: fixture_camera\n"
              "    resolution_px: 24\n    enabled: false\n    flow: {plugin: fixture_flow}\n");
  const fs::path p = dir_.Write("three.yaml", three);
  RunConfig c = LoadRunConfig(p, {}, loader);
  EXPECT_EQ(c.first_sensor_name, "front");
  ASSERT_EQ(c.extra_sensors.size(), 1u);
  EXPECT_EQ(c.extra_sensors[0].name, "down");
  EXPECT_THAT(ResolvedConfigYaml(c), Not(HasSubstr("side")));

  c = LoadRunConfig(
      p,
      {"sensors.side.enabled=true", "sensors.front.enabled=false", "sensors.down.frame_rate_hz=50"},
      loader);
  EXPECT_EQ(c.first_sensor_name, "down");
  // The slots hold down's own sections now (it has no resolution_px: the default).
  EXPECT_NE(c.slots.at("sensor").params.GetInt("resolution_px"), 16);
  ASSERT_EQ(c.extra_sensors.size(), 1u);
  EXPECT_EQ(c.extra_sensors[0].name, "side");
  EXPECT_EQ(c.extra_sensors[0].sensor.params.GetInt("resolution_px"), 24);
  const std::string resolved = ResolvedConfigYaml(c);
  EXPECT_THAT(resolved, HasSubstr("\nsensors:\n  - name: down\n"));
  EXPECT_THAT(resolved, Not(HasSubstr("name: front")));
  RunConfig again = LoadRunConfig(dir_.Write("resolved.yaml", resolved), {}, loader);
  EXPECT_EQ(again.first_sensor_name, "down");
  const std::string again_text = ResolvedConfigYaml(again);
  EXPECT_EQ(again_text.substr(again_text.find("\nrun:")), resolved.substr(resolved.find("\nrun:")));

  // The first sensor must run at the loop rate: down's 25 Hz is refused there.
  EXPECT_THAT(ErrorOf(p, {"sensors.front.enabled=false"}),
              HasSubstr("the first sensor runs at the loop rate"));
  EXPECT_THAT(ErrorOf(p, {"sensors.front.enabled=false", "sensors.down.enabled=false"}),
              HasSubstr("at least one sensor must run"));
  EXPECT_THAT(
      ErrorOf(dir_.Write("maybe.yaml", Replace(three, "enabled: false", "enabled: maybe"))),
      AllOf(HasSubstr("maybe.yaml:19:"), HasSubstr("side: enabled: expected true or false")));
  // An entry switched off is still checked.
  EXPECT_THAT(
      ErrorOf(dir_.Write("typo.yaml", Replace(three, "resolution_px: 24", "resolutio: 24"))),
      AllOf(HasSubstr("typo.yaml:18:"), HasSubstr("sensors.side: unknown key 'resolutio'")));
}

TEST_F(ConfigTest, ASensorListsMistakesAreNamedWithTheirLine) {
  const std::string both = std::string(kSensors) + "sensor: {plugin: fixture_camera}\n";
  EXPECT_THAT(ErrorOf(dir_.Write("both.yaml", both)),
              AllOf(HasSubstr("both.yaml:7:"), HasSubstr("not both")));
  EXPECT_THAT(ErrorOf(dir_.Write("dup.yaml", Replace(kSensors, "name: down", "name: front"))),
              AllOf(HasSubstr("dup.yaml:12:"), HasSubstr("'front' is given twice")));
  EXPECT_THAT(ErrorOf(dir_.Write("noname.yaml", Replace(kSensors, "  - name: down\n", "  -\n"))),
              HasSubstr("no 'name: NAME'"));
  EXPECT_THAT(ErrorOf(dir_.Write("upper.yaml", Replace(kSensors, "name: down", "name: Down"))),
              HasSubstr("lower-case"));
  EXPECT_THAT(ErrorOf(dir_.Write("noflow.yaml",
                                 Replace(kSensors, "    flow: {plugin: fixture_flow}\n", ""))),
              AllOf(HasSubstr("noflow.yaml:12:"), HasSubstr("down: expected 'flow:")));
  EXPECT_THAT(
      ErrorOf(dir_.Write("rate.yaml", Replace(kSensors, "frame_rate_hz: 25", "frame_rate_hz: 20"))),
      AllOf(HasSubstr("rate.yaml:14:"), HasSubstr("divided by a whole number"),
            HasSubstr("found 20")));
  EXPECT_THAT(ErrorOf(dir_.Write("first.yaml", Replace(kSensors, "    resolution_px: 16\n",
                                                       "    frame_rate_hz: 25\n"))),
              HasSubstr("the first sensor runs at the loop rate"));
  EXPECT_THAT(
      ErrorOf(dir_.Write("badkey.yaml", Replace(kSensors, "frame_rate_hz: 25", "resolution: 8"))),
      AllOf(HasSubstr("badkey.yaml:14:"), HasSubstr("sensors.down"),
            HasSubstr("did you mean 'resolution_px'")));
  const fs::path p = dir_.Write("sensors.yaml", kSensors);
  EXPECT_THAT(ErrorOf(p, {"sensors.side.resolution_px=8"}),
              AllOf(HasSubstr("no sensor named 'side'"), HasSubstr("front, down")));
  EXPECT_THAT(ErrorOf(p, {"sensors.down.flow.plugin=no_such_flow"}),
              HasSubstr("sensors.down.flow.plugin"));
  EXPECT_THAT(ErrorOf(dir_.Write("ok.yaml", kValid), {"sensors.front.resolution_px=8"}),
              HasSubstr("has no `sensors:` list"));
  // One flow section given to both by an anchor: an override of one would change both.
  const std::string shared = Replace(Replace(kSensors, "    flow:\n      plugin: fixture_flow\n",
                                             "    flow: &lk\n      plugin: fixture_flow\n"),
                                     "    flow: {plugin: fixture_flow}\n", "    flow: *lk\n");
  const fs::path anchored = dir_.Write("anchored.yaml", shared);
  EXPECT_EQ(ErrorOf(anchored), "no error");
  EXPECT_THAT(ErrorOf(anchored, {"sensors.down.flow.fail_at_s=1"}),
              AllOf(HasSubstr("sensors down and front share this section through an anchor"),
                    HasSubstr("write it out in each")));
  EXPECT_THAT(
      ErrorOf(dir_.Write("twice.yaml",
                         Replace(kSensors, "    frame_rate_hz: 25\n",
                                 "    frame_rate_hz: 25\n    fov_deg: 60\n    fov_deg: 70\n"))),
      HasSubstr("key 'fov_deg' appears twice"));
}

// Each element of a list is checked against the key's range, and the error
// points at that element, not at the list or the key.
TEST_F(ConfigTest, AListElementOutOfRangeIsNamedWithItsLineAndColumn) {
  const std::string text =
      Replace(kValid, "  plugin: fixture_camera\n  resolution_px: 16\n",
              "  plugin: virtual_firefly\n  mount_position_mm: [0, -2000, 0]\n");
  EXPECT_THAT(ErrorOf(dir_.Write("mount.yaml", text)),
              AllOf(HasSubstr("mount.yaml:8:26"), HasSubstr("sensor.mount_position_mm"),
                    HasSubstr("found '-2000' (out of range)")));
}

// A parameter declared `group.key` is written under its sub-section, set
// with --set SECTION.group.key=VALUE, checked key by key with the file's line,
// and resolved back under the sub-section.
TEST_F(ConfigTest, SubSectionsHoldTheirKeysAndSayWhereTheyAreWrong) {
  PluginLoader loader;
  const std::string with_dark = Replace(kValid, "  resolution_px: 16\n",
                                        "  resolution_px: 16\n  dark:\n    offset_codes: 7\n");
  const fs::path p = dir_.Write("dark.yaml", with_dark);
  RunConfig c = LoadRunConfig(p, {"sensor.dark.enabled=true"}, loader);
  const ParameterSet& sensor = c.slots.at("sensor").params;
  EXPECT_EQ(sensor.GetInt("dark.offset_codes"), 7);
  EXPECT_TRUE(sensor.GetBool("dark.enabled"));
  EXPECT_EQ(sensor.Origin("dark.offset_codes"), p.string() + ":10:19");
  const std::string resolved = ResolvedConfigYaml(c);
  EXPECT_THAT(resolved, HasSubstr("  dark:\n    enabled: true\n    offset_codes: 7\n"));
  RunConfig again = LoadRunConfig(dir_.Write("again.yaml", resolved), {}, loader);
  const std::string again_text = ResolvedConfigYaml(again);
  EXPECT_EQ(again_text.substr(again_text.find("\nrun:")), resolved.substr(resolved.find("\nrun:")));

  EXPECT_THAT(
      ErrorOf(dir_.Write("typo.yaml", Replace(with_dark, "offset_codes", "offset_code"))),
      AllOf(HasSubstr("typo.yaml:10:5"), HasSubstr("sensor.dark: unknown key 'offset_code'"),
            HasSubstr("did you mean 'offset_codes'")));
  EXPECT_THAT(
      ErrorOf(dir_.Write("range.yaml", Replace(with_dark, "offset_codes: 7", "offset_codes: 300"))),
      AllOf(HasSubstr("range.yaml:10:19"), HasSubstr("sensor.dark.offset_codes")));
  EXPECT_THAT(ErrorOf(dir_.Write("scalar.yaml", Replace(kValid, "  resolution_px: 16\n",
                                                        "  resolution_px: 16\n  dark: 3\n"))),
              AllOf(HasSubstr("scalar.yaml:9:9"),
                    HasSubstr("sensor.dark: expected a mapping of keys (a sub-section)")));
  EXPECT_THAT(ErrorOf(p, {"sensor.dark.gain=2"}),
              AllOf(HasSubstr("from --set"), HasSubstr("sensor.dark: unknown key 'gain'")));
  // The sub-section's name alone is not a key of the section.
  EXPECT_THAT(ErrorOf(p, {"sensor.dark=1"}), HasSubstr("expected a mapping of keys"));
}

struct BadCase {
  const char* name;
  std::string text;
  const char* location;  // regex the message must contain
  const char* what;      // substring the message must contain
};

TEST_F(ConfigTest, MalformedConfigsGiveLocatedErrorsAndExitCodeTwo) {
  const std::string v = kValid;
  std::string deep = "run:\n  duration_s: ";
  for (int i = 0; i < 5000; ++i) deep += "[";
  std::string garbage =
      "\x7f"
      "ELF\x02\x01\x01\x00\x00\x00garbage";
  garbage.push_back('\0');
  const std::vector<BadCase> cases = {
      {"unknown_key", Replace(v, "  loop_rate_hz: 50\n", "  loop_rate_hz: 50\n  lopo_rate: 3\n"),
       ":4:3", "unknown key 'lopo_rate'"},
      {"misspelt_plugin", Replace(v, "plugin: fixture_flow", "plugin: fixture_flwo"), ":10:11",
       "did you mean 'fixture_flow'"},
      {"wrong_type", Replace(v, "resolution_px: 16", "resolution_px: sixteen"), ":8:18",
       "expected int"},
      // A number with more after it is not an int, and neither is a fraction.
      {"int_with_unit", Replace(v, "resolution_px: 16", "resolution_px: 16px"), ":8:18",
       "expected int"},
      {"int_with_fraction", Replace(v, "resolution_px: 16", "resolution_px: 32.5"), ":8:18",
       "expected int"},
      {"negative_rate", Replace(v, "loop_rate_hz: 50", "loop_rate_hz: -50"), ":3:17",
       "out of range"},
      {"missing_slot", Replace(v, "flow:\n  plugin: fixture_flow\n", ""), ":1:1",
       "missing required section 'flow'"},
      {"missing_plugin_key", Replace(v, "flow:\n  plugin: fixture_flow\n", "flow:\n  name: x\n"),
       ":10:3", "missing 'plugin: NAME'"},
      {"bad_yaml_syntax", Replace(v, "  duration_s: 1.0\n", "  duration_s: [1.0\n"),
       ":[0-9]+:[0-9]+", "YAML syntax error"},
      {"deep_nesting", deep, ":2:[0-9]+", "expected nesting at most 64 levels deep"},
      {"empty_file", "", ":1:1", "empty"},
      {"only_comment", "# nothing here\n", ":1:1", "no YAML document"},
      {"binary_garbage", garbage, ":1:5", "binary byte"},
      {"top_level_list", "- run\n- sensor\n", ":1:1", "expected a mapping of sections"},
      {"unknown_section", v + "sensor_list:\n  plugin: x\n", ":15:1",
       "unknown section 'sensor_list'"},
      {"bad_choice", Replace(v, "  loop_rate_hz: 50\n", "  loop_rate_hz: 50\n  clock: wall\n"),
       ":4:10", "one of auto, virtual, real_time"},
      {"slot_not_mapping",
       Replace(v, "plant:\n  plugin: fixture_plant\n", "plant: fixture_plant\n"), ":13:8",
       "expected a mapping"},
      {"duplicate_key",
       Replace(v, "  resolution_px: 16\n", "  resolution_px: 16\n  resolution_px: 32\n"), ":9:3",
       "appears twice"},
      {"duplicate_section", v + "flow:\n  plugin: fixture_flow\n", ":15:1",
       "section 'flow' appears twice"},
      {"too_short", Replace(v, "duration_s: 1.0", "duration_s: 0.001"), ":2:15", "one loop period"},
      {"plugin_in_wrong_slot", Replace(v, "plugin: fixture_flow", "plugin: fixture_plant"),
       ":10:11", "is a plant plugin"},
      // What yaml-cpp alone would drop without a word.
      {"unknown_tag", Replace(v, "resolution_px: 16", "resolution_px: !foo 16"), ":8:18",
       "found the tag '!foo'"},
      {"second_document", v + "---\nrun: {duration_s: 5}\n", ":15:1",
       "expected one YAML document, found a second one"},
      {"huge_value", Replace(v, "resolution_px: 16", "resolution_px: " + std::string(1000000, 'x')),
       ":8:18", "xxx... (1000000 bytes)"},
  };
  for (const auto& c : cases) {
    SCOPED_TRACE(c.name);
    const fs::path p = dir_.Write(std::string(c.name) + ".yaml", c.text);
    const std::string message = ErrorOf(p);
    EXPECT_THAT(message, HasSubstr(p.string())) << message;
    EXPECT_THAT(message, ::testing::ContainsRegex(c.location)) << message;
    EXPECT_THAT(message, HasSubstr(c.what)) << message;
    auto [code, err] = Cli(p);
    EXPECT_EQ(code, 2) << err;
    EXPECT_THAT(err, HasSubstr(c.what));
    // Short, whatever the file held (the huge value is not echoed in full).
    EXPECT_LT(message.size(), 1000u) << message;
  }
}

// Aliases can make a node its own child, or expand a few lines into
// billions of nodes: both are refused before anything walks the document,
// in the file and in --set values (a crash and a hang before).
TEST_F(ConfigTest, SelfReferencingAndExplodingAliasesAreRefused) {
  const fs::path ok = dir_.Write("ok.yaml", kValid);
  EXPECT_THAT(ErrorOf(ok, {"run.duration_s=&a [*a]"}),
              AllOf(HasSubstr("--set 'run.duration_s=&a [*a]'"),
                    HasSubstr("nesting at most 64 levels"), HasSubstr("self-referencing alias")));
  // Eight levels of ten aliases each: 10^8 nodes from nine lines.
  std::string bomb = "a: &a [1, 1, 1, 1, 1, 1, 1, 1, 1, 1]\n";
  for (char c = 'b'; c <= 'i'; ++c) {
    const std::string p(1, static_cast<char>(c - 1));
    bomb += std::string(1, c) + ": &" + c + " [";
    for (int i = 0; i < 10; ++i) bomb += (i ? ", *" : "*") + p;
    bomb += "]\n";
  }
  EXPECT_THAT(ErrorOf(dir_.Write("bomb.yaml", bomb)),
              AllOf(HasSubstr("bomb.yaml"), HasSubstr("nodes with aliases expanded")));
  EXPECT_THAT(ErrorOf(dir_.Write("cyclic.yaml", "run: &l\n  - *l\n")),
              AllOf(HasSubstr("cyclic.yaml"), HasSubstr("self-referencing")));
}

TEST_F(ConfigTest, MissingFileIsAClearError) {
  EXPECT_THAT(ErrorOf(dir_ / "nope.yaml"), HasSubstr("no such file"));
  fs::create_directory(dir_ / "folder.yaml");
  EXPECT_THAT(ErrorOf(dir_ / "folder.yaml"),
              AllOf(HasSubstr("folder.yaml: is a directory"), HasSubstr("expected a YAML file")));
  auto [code, err] = Cli(dir_ / "folder.yaml");
  EXPECT_EQ(code, 2) << err;
  EXPECT_THAT(err, HasSubstr("is a directory"));
}

// On the command line, `key=` is a value lost (an unset shell variable), not
// a request for the default: empty and null values are refused, and the
// message says how to give an empty string.
TEST_F(ConfigTest, EmptyOrNullOverrideValuesAreErrors) {
  const fs::path ok = dir_.Write("ok.yaml", kValid);
  for (const char* value : {"", "~", "null", "Null", "NULL", "# only a comment", "  "}) {
    const std::string o = std::string("run.duration_s=") + value;
    SCOPED_TRACE(o);
    EXPECT_THAT(ErrorOf(ok, {o}),
                AllOf(HasSubstr("expected a value after '='"),
                      HasSubstr("write --set 'run.duration_s=\"\"' for an empty string")));
  }
  // An explicit empty string is a value: valid for a string, wrong for a number.
  PluginLoader loader;
  EXPECT_EQ(LoadRunConfig(ok, {"run.output_dir=\"\""}, loader).run.GetString("output_dir"), "");
  EXPECT_EQ(LoadRunConfig(ok, {"run.output_dir=''"}, loader).run.GetString("output_dir"), "");
  EXPECT_THAT(ErrorOf(ok, {"sensor.resolution_px=\"\""}), HasSubstr("expected int"));
  // The same rule for KEY=VALUE plugin options.
  const ClassInfo& camera = loader.Find("sensor", "fixture_camera");
  try {
    (void)ValidateKeyValueParameters({"fov_deg="}, "--param", camera);
    ADD_FAILURE() << "an empty --param value was accepted";
  } catch (const ConfigError& e) {
    EXPECT_THAT(e.what(),
                AllOf(HasSubstr("--param 'fov_deg='"), HasSubstr("expected a value after '='")));
  }
  // Through the CLI: exit 2.
  auto [code, err] = testing::RunCommand(
      BEELOOP_CLI,
      "validate '" + ok.string() + "' --set run.duration_s=", testing::Capture::kStderr);
  EXPECT_EQ(code, 2) << err;
  EXPECT_THAT(err, HasSubstr("expected a value after '='"));
}

// --set values are one YAML document with no unknown tag, as files are; a
// long value is echoed cut short.
TEST_F(ConfigTest, OverrideValuesFollowTheFileRules) {
  const fs::path ok = dir_.Write("ok.yaml", kValid);
  EXPECT_THAT(ErrorOf(ok, {"run.seed=1\n---\n2"}), HasSubstr("found a second one"));
  EXPECT_THAT(ErrorOf(ok, {"run.seed=!foo 1"}), HasSubstr("found the tag '!foo'"));
  EXPECT_THAT(ErrorOf(ok, {"run.seed=!!int 1"}), HasSubstr("no error"));
  const std::string message = ErrorOf(ok, {"run.clock=" + std::string(100000, 'y')});
  EXPECT_THAT(message, HasSubstr("yyy... ("));
  EXPECT_LT(message.size(), 400u) << message;
  // A line break in an echoed value is shown escaped: the message stays one line.
  EXPECT_THAT(ErrorOf(ok, {"run.clock=\"a\\nb\""}), HasSubstr("found 'a\\nb'"));
}

// A collection that must not be empty says so (not "expected a mapping,
// found a mapping").
TEST_F(ConfigTest, EmptyCollectionsAreNamedAsSuch) {
  const std::string message = ErrorOf(
      dir_.Write("e.yaml", Replace(kValid, "plant:\n  plugin: fixture_plant\n", "plant: []\n")));
  EXPECT_THAT(message, HasSubstr("found an empty sequence"));
}

// run.plugin_path: folders relative to the config file, written absolute
// into the resolved config, so that a run folder finds its plugins by itself.
TEST_F(ConfigTest, PluginPathInTheConfigFindsPluginsAndTravelsWithTheRun) {
  ::unsetenv("BEELOOP_PLUGIN_PATH");
  const fs::path plugins = dir_ / "my_plugins";
  fs::create_directories(plugins);
  fs::copy_file(fs::path(BEELOOP_FIXTURE_DIR) / "beeloop_fixtures.so",
                plugins / "beeloop_fixtures.so");
  fs::create_directories(dir_ / "study");
  const fs::path config = dir_.Write(
      "study/run.yaml", Replace(kValid, "run:\n", "run:\n  plugin_path: [../my_plugins]\n"));
  std::string resolved;
  {
    PluginLoader loader;
    const RunConfig c = LoadRunConfig(config, {}, loader);
    ASSERT_EQ(c.plugin_path.size(), 1u);
    EXPECT_EQ(c.plugin_path[0], plugins);
    EXPECT_EQ(c.slots.at("flow").info->library_path, plugins / "beeloop_fixtures.so");
    resolved = ResolvedConfigYaml(c);
  }
  EXPECT_THAT(resolved, HasSubstr("plugin_path: [\"" + plugins.string() + "\"]"));
  // The resolved file, elsewhere and with no environment, finds the same library.
  fs::create_directories(dir_ / "elsewhere");
  const fs::path again = dir_.Write("elsewhere/config.yaml", resolved);
  PluginLoader loader;
  const RunConfig c = LoadRunConfig(again, {}, loader);
  EXPECT_EQ(c.slots.at("plant").info->library_path, plugins / "beeloop_fixtures.so");
  const std::string settings_again = ResolvedConfigYaml(c);
  EXPECT_EQ(settings_again.substr(settings_again.find("\nrun:\n")),
            resolved.substr(resolved.find("\nrun:\n")));  // all but the comments

  // A folder that is not there is a warning naming it; a wrong shape is an error.
  {
    PluginLoader warned;
    const fs::path missing =
        dir_.Write("missing.yaml",
                   Replace(kValid, "run:\n", "run:\n  plugin_path: [nowhere, ../my_plugins]\n"));
    try {
      (void)LoadRunConfig(missing, {}, warned);
    } catch (const ConfigError&) {
      // fixture plugins are not found without the environment: fine here
    }
    ASSERT_FALSE(warned.Warnings().empty());
    EXPECT_THAT(warned.Warnings().front(),
                AllOf(HasSubstr((dir_ / "nowhere").string()), HasSubstr("run.plugin_path"),
                      HasSubstr("does not exist")));
  }
  EXPECT_THAT(
      ErrorOf(dir_.Write("shape.yaml", Replace(kValid, "run:\n", "run:\n  plugin_path: {a: 1}\n"))),
      AllOf(HasSubstr("shape.yaml:2:"), HasSubstr("run.plugin_path: expected a folder")));
  ::setenv("BEELOOP_PLUGIN_PATH", BEELOOP_FIXTURE_DIR, 1);
}

// A class whose parameters depend on its string ones (abi::ClassParamsHook:
// a Python class's PARAMETERS) gets the checks and messages of any plugin's.
TEST_F(ConfigTest, AClassThatDeclaresParametersFromItsStringsIsCheckedAsAnyOther) {
  const std::string text = Replace(kValid, "  plugin: fixture_controller\n",
                                   "  plugin: fixture_declared\n  names: gain_a|gain_b\n"
                                   "  gain_a: 2.5\n");
  const fs::path p = dir_.Write("declared.yaml", text);
  PluginLoader loader;
  const RunConfig c = LoadRunConfig(p, {}, loader);
  const SlotConfig& slot = c.slots.at("controller");
  EXPECT_DOUBLE_EQ(slot.params.GetDouble("gain_a"), 2.5);
  EXPECT_DOUBLE_EQ(slot.params.GetDouble("gain_b"), 1);  // its declared default
  EXPECT_EQ(slot.params.Origin("gain_a"), p.string() + ":14:11");
  ASSERT_NE(slot.info, nullptr);
  EXPECT_NE(slot.info->FindParam("gain_b"), nullptr);
  // The loader's own entry keeps only the static parameters.
  EXPECT_EQ(loader.Find("controller", "fixture_declared").FindParam("gain_b"), nullptr);
  // Overrides reach the declared parameters; the resolved config lists them.
  const RunConfig o = LoadRunConfig(p, {"controller.gain_b=4"}, loader);
  EXPECT_DOUBLE_EQ(o.slots.at("controller").params.GetDouble("gain_b"), 4);
  EXPECT_THAT(ResolvedConfigYaml(o), HasSubstr("gain_b: 4"));

  EXPECT_THAT(
      ErrorOf(p, {"controller.gain_a=11"}),
      HasSubstr("controller.gain_a: expected double in [0, 10], found '11' (out of range)"));
  EXPECT_THAT(ErrorOf(dir_.Write("typo.yaml", Replace(text, "gain_a: 2.5", "gain_c: 2.5"))),
              AllOf(HasSubstr("typo.yaml:14:3: controller: unknown key 'gain_c'"),
                    HasSubstr("names, thrust_N, gain_a, gain_b")));
  EXPECT_THAT(ErrorOf(dir_.Write("wrong.yaml", Replace(text, "gain_a: 2.5", "gain_a: high"))),
              HasSubstr("wrong.yaml:14:11: controller.gain_a: expected double"));
  // The hook's "KEY: why" is reported at KEY's line.
  EXPECT_THAT(ErrorOf(dir_.Write("hook.yaml", Replace(text, "gain_a|gain_b", "gain_a|!"))),
              HasSubstr("hook.yaml:13:10: controller.names: cannot declare 'gain_a|!'"));
  // A declaration that repeats a name is the plugin's bug, named as such.
  EXPECT_THAT(ErrorOf(dir_.Write("twice.yaml", Replace(text, "gain_a|gain_b", "gain_a|gain_a"))),
              HasSubstr("plugin bug: fixture_declared declared the parameter 'gain_a' twice"));
  EXPECT_THAT(ErrorOf(dir_.Write("clash.yaml", Replace(text, "gain_a|gain_b", "gain_a|thrust_N"))),
              HasSubstr("declared the parameter 'thrust_N', which it has already"));
}

TEST_F(ConfigTest, ReferenceListsRunSettingsAndPluginParameters) {
  PluginLoader loader;
  const std::string md = ConfigurationReferenceMarkdown(loader);
  EXPECT_THAT(md, HasSubstr("`loop_rate_hz`"));
  EXPECT_THAT(md, HasSubstr("### `fixture_camera`"));
  EXPECT_THAT(md, HasSubstr("`resolution_px` | int | px | `32`"));
}

}  // namespace
}  // namespace beeloop
