#include "beeloop/core/plugin_loader.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cstdlib>

#include "beeloop/core/flow.hpp"
#include "beeloop/core/sensor.hpp"

namespace beeloop {
namespace {

using ::testing::AllOf;
using ::testing::HasSubstr;

std::string Bad(const char* name) {
  return std::string(BEELOOP_BAD_FIXTURE_DIR) + "/" + name + ".so";
}

PluginError::Kind LoadKind(const std::string& path, std::string* message) {
  PluginLoader loader;
  try {
    loader.LoadLibrary(path);
  } catch (const PluginError& e) {
    *message = e.what();
    return e.kind();
  }
  *message = "loaded";
  return PluginError::Kind::kNotFound;
}

TEST(PluginLoaderTest, RejectsWrongAbiVersionSayingExpectedAndFound) {
  std::string message;
  EXPECT_EQ(LoadKind(Bad("bad_abi_version"), &message), PluginError::Kind::kAbiMismatch);
  EXPECT_THAT(message,
              AllOf(HasSubstr("ABI version"), HasSubstr("expected 1"), HasSubstr("found 999")));
}

TEST(PluginLoaderTest, RejectsWrongDescriptorSize) {
  std::string message;
  EXPECT_EQ(LoadKind(Bad("bad_descriptor_size"), &message), PluginError::Kind::kAbiMismatch);
  EXPECT_THAT(message, HasSubstr("descriptor layout"));
}

TEST(PluginLoaderTest, RejectsLibraryWithoutHook) {
  std::string message;
  EXPECT_EQ(LoadKind(Bad("bad_missing_hook"), &message), PluginError::Kind::kMissingHook);
  EXPECT_THAT(message, HasSubstr("beeloop_plugin_descriptor"));
}

TEST(PluginLoaderTest, ReportsThrowingConstructorWithPluginName) {
  PluginLoader loader;
  loader.LoadLibrary(Bad("bad_throwing_constructor"));
  try {
    (void)loader.Create<IFlow>("throwing_flow");
    FAIL() << "expected PluginError";
  } catch (const PluginError& e) {
    EXPECT_EQ(e.kind(), PluginError::Kind::kCreateFailed);
    EXPECT_THAT(e.what(), AllOf(HasSubstr("throwing_flow"), HasSubstr("/dev/firefly0")));
  }
}

TEST(PluginLoaderTest, RejectsClassClaimingTheWrongSlot) {
  PluginLoader loader;
  loader.LoadLibrary(Bad("bad_wrong_slot"));
  try {
    (void)loader.Create<IFlow>("not_a_flow");
    FAIL() << "expected PluginError";
  } catch (const PluginError& e) {
    EXPECT_EQ(e.kind(), PluginError::Kind::kWrongSlot);
    EXPECT_THAT(e.what(), AllOf(HasSubstr("not_a_flow"), HasSubstr("flow slot")));
  }
}

TEST(PluginLoaderTest, RejectsFileThatIsNotASharedObject) {
  std::string message;
  EXPECT_EQ(LoadKind("/etc/hostname", &message), PluginError::Kind::kLoadFailed);
  EXPECT_THAT(message, HasSubstr("/etc/hostname"));
}

TEST(PluginLoaderTest, NotFoundListsSearchPathAndPluginsFound) {
  ::setenv("BEELOOP_PLUGIN_PATH", BEELOOP_FIXTURE_DIR, 1);
  PluginLoader loader;
  try {
    (void)loader.Find("flow", "lucas_kanda");
    FAIL() << "expected PluginError";
  } catch (const PluginError& e) {
    EXPECT_EQ(e.kind(), PluginError::Kind::kNotFound);
    EXPECT_THAT(e.what(), AllOf(HasSubstr("lucas_kanda"), HasSubstr("fixture_flow"),
                                HasSubstr(BEELOOP_FIXTURE_DIR)));
  }
}

TEST(PluginLoaderTest, ScansFixturesAndCreatesEverySlot) {
  ::setenv("BEELOOP_PLUGIN_PATH", BEELOOP_FIXTURE_DIR, 1);
  PluginLoader loader;
  std::set<std::string> names;
  for (const auto& c : loader.Classes()) names.insert(c.slot + "/" + c.name);
  EXPECT_TRUE(names.count("environment/fixture_world"));
  EXPECT_TRUE(names.count("sensor/fixture_camera"));
  EXPECT_TRUE(names.count("flow/fixture_flow"));
  EXPECT_TRUE(names.count("controller/fixture_controller"));
  EXPECT_TRUE(names.count("plant/fixture_plant"));
  const ClassInfo& hw = loader.Find("sensor", "fixture_camera_hw");
  EXPECT_TRUE(hw.requires_real_time);
  const ClassInfo& cam = loader.Find("sensor", "fixture_camera");
  ASSERT_NE(cam.FindParam("fov_deg"), nullptr);
  EXPECT_EQ(cam.FindParam("fov_deg")->unit, "deg");
  auto sensor = loader.Create<ISensor>("fixture_camera");
  EXPECT_EQ(sensor->state(), LifecycleState::kUnconfigured);
  EXPECT_EQ(sensor->name(), "fixture_camera");
}

TEST(PluginLoaderTest, InstancesOutliveTheLoader) {
  ::setenv("BEELOOP_PLUGIN_PATH", BEELOOP_FIXTURE_DIR, 1);
  std::shared_ptr<IFlow> flow;
  {
    PluginLoader loader;
    flow = loader.Create<IFlow>("fixture_flow");
  }
  // The library is still mapped: calling into the plugin must work.
  flow->Configure(ParameterSet{});
  flow->Start(RunContext{});
  SensorFrame frame{0, Image(8, 8, 1)};
  EXPECT_EQ(flow->Step(frame).confidence, 0.0);
}

TEST(ComponentTest, LifecycleOrderIsEnforced) {
  ::setenv("BEELOOP_PLUGIN_PATH", BEELOOP_FIXTURE_DIR, 1);
  PluginLoader loader;
  auto flow = loader.Create<IFlow>("fixture_flow");
  SensorFrame frame{0, Image(8, 8, 1)};
  EXPECT_THROW((void)flow->Step(frame), LifecycleError);
  EXPECT_THROW(flow->Start(RunContext{}), LifecycleError);
  flow->Configure(ParameterSet{});
  flow->Start(RunContext{});
  EXPECT_EQ(flow->state(), LifecycleState::kRunning);
  EXPECT_THROW(flow->Configure(ParameterSet{}), LifecycleError);
  flow->Stop();
  EXPECT_EQ(flow->state(), LifecycleState::kStopped);
}

}  // namespace
}  // namespace beeloop
