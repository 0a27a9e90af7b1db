// `beeloop plugin new` through the command line: what it writes for each slot,
// and how it refuses bad input (exit 2, one line that says what was expected).
// Building and running what it writes against an installed package is
// tests/sdk_install_test.sh.

#include <fmt/format.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cctype>
#include <filesystem>
#include <string>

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

class PluginScaffoldTest : public ::testing::Test {
 protected:
  CommandResult New(const std::string& args) {
    return beeloop::testing::RunCommand(BEELOOP_CLI, fmt::format("plugin new {}", args));
  }
  std::string Quoted(const fs::path& p) const { return fmt::format("'{}'", p.string()); }
  const beeloop::testing::TempDir dir_{"plugin_scaffold"};
};

TEST_F(PluginScaffoldTest, WritesAProjectForEachSlotWithEveryPlaceholderFilled) {
  for (const std::string slot : {"environment", "sensor", "imu", "flow", "controller", "plant"}) {
    SCOPED_TRACE(slot);
    const std::string name = fmt::format("my_{}_2", slot);
    const fs::path out = dir_ / slot;
    const CommandResult r = New(fmt::format("--slot {} {} -o {}", slot, name, Quoted(out)));
    ASSERT_EQ(r.exit_code, 0) << r.output;
    EXPECT_THAT(r.output, HasSubstr("ctest --test-dir build"));
    for (const std::string& file : std::vector<std::string>{
             "CMakeLists.txt", name + ".cpp", name + "_test.cpp", name + ".yaml", ".gitignore"}) {
      const std::string text = ReadFile(out / file);
      EXPECT_THAT(text, Not(HasSubstr("@"))) << file << " has a placeholder left";
    }
    const std::string source = ReadFile(out / (name + ".cpp"));
    EXPECT_THAT(source, HasSubstr(fmt::format("class My{}2 final",
                                              char(std::toupper(slot[0])) + slot.substr(1))));
    EXPECT_THAT(source, HasSubstr(fmt::format("\"{}\"", name)));
    EXPECT_THAT(ReadFile(out / "CMakeLists.txt"),
                AllOf(HasSubstr(fmt::format("beeloop_add_plugin(NAME {}", name)),
                      HasSubstr("beeloop::testing")));
    // The config is the hover job with this plugin in its slot and the stock plugins in the others.
    const std::string config = ReadFile(out / (name + ".yaml"));
    EXPECT_THAT(config, HasSubstr(fmt::format("{}:\n  plugin: {}  #", slot, name)));
    EXPECT_THAT(config, HasSubstr("plugin_path: [build]"));
    for (const auto& [other, stock] :
         std::vector<std::pair<std::string, std::string>>{{"environment", "meadow"},
                                                          {"sensor", "virtual_firefly"},
                                                          {"imu", "ideal"},
                                                          {"flow", "lucas_kanade"},
                                                          {"controller", "hover_controller"},
                                                          {"plant", "planar_body"}}) {
      EXPECT_EQ(config.find(fmt::format("plugin: {}", stock)) != std::string::npos, other != slot)
          << other;
    }
  }
}

TEST_F(PluginScaffoldTest, TheSameRequestWritesTheSameBytes) {
  ASSERT_EQ(New(fmt::format("--slot flow twin -o {}", Quoted(dir_ / "a"))).exit_code, 0);
  ASSERT_EQ(New(fmt::format("--slot flow twin -o {}", Quoted(dir_ / "b"))).exit_code, 0);
  for (const std::string file : {"CMakeLists.txt", "twin.cpp", "twin_test.cpp", "twin.yaml"}) {
    EXPECT_EQ(ReadFile(dir_ / "a" / file), ReadFile(dir_ / "b" / file)) << file;
  }
}

TEST_F(PluginScaffoldTest, AnUnknownSlotIsRefusedListingTheSix) {
  const CommandResult r = New(fmt::format("--slot camera x -o {}", Quoted(dir_ / "x")));
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.output, AllOf(HasSubstr("unknown slot 'camera'"),
                              HasSubstr("environment, sensor, imu, flow, controller, plant")));
  EXPECT_FALSE(fs::exists(dir_ / "x"));
}

TEST_F(PluginScaffoldTest, ANameThatIsNotALowerCaseIdentifierIsRefused) {
  for (const auto& [name, why] : std::vector<std::pair<std::string, std::string>>{
           {"MyFlow", "must start with a lower-case letter"},
           {"my_Flow", "'F' is not a lower-case letter"},
           {"2flow", "must start with a lower-case letter"},
           {"my-flow", "'-' is not"},
           {"test", "CMake reserves it"},
           {std::string(65, 'a'), "at most 64"}}) {
    SCOPED_TRACE(name);
    const CommandResult r = New(fmt::format("--slot flow '{}' -o {}", name, Quoted(dir_ / "n")));
    EXPECT_EQ(r.exit_code, 2);
    EXPECT_THAT(r.output, AllOf(HasSubstr("is not a plugin name"), HasSubstr(why)));
  }
  EXPECT_FALSE(fs::exists(dir_ / "n"));
}

TEST_F(PluginScaffoldTest, AFolderThatIsNotEmptyIsRefusedUnlessForced) {
  const fs::path out = dir_ / "busy";
  fs::create_directories(out);
  beeloop::testing::WriteFile(out / "notes.txt", "mine");
  const CommandResult refused = New(fmt::format("--slot plant body -o {}", Quoted(out)));
  EXPECT_EQ(refused.exit_code, 2);
  EXPECT_THAT(refused.output, AllOf(HasSubstr("is not empty"), HasSubstr("--force")));
  EXPECT_FALSE(fs::exists(out / "body.cpp"));

  const CommandResult forced = New(fmt::format("--slot plant body --force -o {}", Quoted(out)));
  EXPECT_EQ(forced.exit_code, 0) << forced.output;
  EXPECT_TRUE(fs::exists(out / "body.cpp"));
  EXPECT_EQ(ReadFile(out / "notes.txt"), "mine") << "other files are left alone";

  beeloop::testing::WriteFile(dir_ / "file", "x");
  const CommandResult file =
      New(fmt::format("--slot plant body --force -o {}", Quoted(dir_ / "file")));
  EXPECT_EQ(file.exit_code, 2);
  EXPECT_THAT(file.output, HasSubstr("is not a folder"));
}

TEST_F(PluginScaffoldTest, MissingArgumentsAreBadInput) {
  EXPECT_EQ(New("my_flow").exit_code, 2);                                       // no --slot
  EXPECT_EQ(beeloop::testing::RunCommand(BEELOOP_CLI, "plugin").exit_code, 2);  // no `new`
}

}  // namespace
