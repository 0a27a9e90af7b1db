#include "beeloop/core/plugin_loader.hpp"

#include <fmt/format.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <sys/stat.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>

#include "beeloop/core/environment.hpp"
#include "beeloop/core/flow.hpp"
#include "beeloop/core/sensor.hpp"

namespace beeloop {
namespace {

using ::testing::AllOf;
using ::testing::HasSubstr;
using ::testing::ThrowsMessage;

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

TEST(PluginLoaderTest, APluginBuiltAgainst0xIsToldWhatChangedAndHowToPort) {
  std::string message;
  EXPECT_EQ(LoadKind(Bad("bad_planar_framework"), &message), PluginError::Kind::kAbiMismatch);
  EXPECT_THAT(message,
              AllOf(HasSubstr("bad_planar_framework.so"), HasSubstr("found 0.4.0"),
                    HasSubstr("planar"), HasSubstr("torque_body_Nm"),
                    HasSubstr("state.Planar().psi_rad"), HasSubstr("docs/writing-plugins.md")));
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

// A frame whose pixels stayed on its device (a bridge board computing the
// flow of what it reads) holds the last image sent: a plugin that computes
// flow from pixels would read it as no motion. Step refuses it, naming why.
TEST(PluginLoaderTest, AFrameKeptOnItsDeviceIsRefusedToAFlowThatReadsPixels) {
  ::setenv("BEELOOP_PLUGIN_PATH", BEELOOP_FIXTURE_DIR, 1);
  PluginLoader loader;
  auto flow = loader.Create<IFlow>("fixture_flow");
  flow->Configure(ParameterSet{});
  flow->Start(RunContext{});
  EXPECT_FALSE(flow->TakesFramesOnDevice());
  SensorFrame frame{0.25, Image(8, 8, 1)};
  (void)flow->Step(frame);
  frame.image_on_device = true;
  EXPECT_THAT([&] { (void)flow->Step(frame); },
              ThrowsMessage<Error>(AllOf(HasSubstr("fixture_flow flow at t = 0.25 s"),
                                         HasSubstr("stayed on its device"))));
  // A lost frame is held by the scheduler, never stepped: no refusal to make.
  frame.fresh = false;
  EXPECT_NO_THROW((void)flow->Step(frame));
}

/// True when a library whose file name contains `name` is mapped into this process.
bool Mapped(const std::string& name) {
  std::ifstream maps("/proc/self/maps");
  std::string line;
  while (std::getline(maps, line)) {
    if (line.find(name) != std::string::npos) return true;
  }
  return false;
}

bool AnyContains(const std::vector<std::string>& lines, const std::string& a,
                 const std::string& b) {
  for (const auto& l : lines) {
    if (l.find(a) != std::string::npos && l.find(b) != std::string::npos) return true;
  }
  return false;
}

/// In a fresh process (what is mapped is per process, and other tests open
/// every library): which libraries Find opens. Exit status 0 when as expected.
int OnlyTheNamedLibrariesAreOpened() {
  // The class index is read from the files: the bundled plugins (which the
  // fixtures do not need) are never mapped into this process.
  ::setenv("BEELOOP_PLUGIN_PATH", BEELOOP_FIXTURE_DIR, 1);
  if (Mapped("planar_body.so")) return 1;
  PluginLoader loader;
  const ClassInfo& flow = loader.Find("flow", "fixture_flow");
  if (flow.library_path.string().find("fixture_plugins") == std::string::npos) return 2;
  if (!Mapped("beeloop_fixtures.so")) return 3;
  if (Mapped("planar_body.so") || Mapped("meadow.so")) return 4;
  // A bundled class is then found (and only its library opened) by name.
  (void)loader.Find("plant", "planar_body");
  if (!Mapped("planar_body.so")) return 5;
  if (Mapped("meadow.so")) return 6;
  return 0;
}

TEST(PluginLoaderTest, FindOpensOnlyTheLibraryThatHoldsTheClass) {
  // Re-executed, not forked: a forked child inherits what this process mapped.
  GTEST_FLAG_SET(death_test_style, "threadsafe");
  EXPECT_EXIT(std::exit(OnlyTheNamedLibrariesAreOpened()), ::testing::ExitedWithCode(0), "");
}

TEST(PluginLoaderTest, CrashingLibrariesHarmNoCommandThatDoesNotNameThem) {
  // The hostile folder comes first: one library crashes in its ELF
  // constructor, one hands out a wild descriptor pointer (and has no class
  // index, so it is probed in a child process).
  ::setenv("BEELOOP_PLUGIN_PATH",
           (std::string(BEELOOP_HOSTILE_FIXTURE_DIR) + ":" + BEELOOP_FIXTURE_DIR).c_str(), 1);
  PluginLoader loader;
  auto flow = loader.Create<IFlow>("fixture_flow");
  EXPECT_EQ(flow->name(), "fixture_flow");
  EXPECT_FALSE(Mapped("bad_crashing_constructor.so"));
  EXPECT_FALSE(Mapped("bad_wild_descriptor.so"));
  EXPECT_TRUE(AnyContains(loader.Warnings(), "bad_wild_descriptor.so", "probe process"));
}

TEST(PluginLoaderTest, ListingProbesEveryLibraryAndSkipsTheOnesThatCrash) {
  ::setenv("BEELOOP_PLUGIN_PATH",
           (std::string(BEELOOP_HOSTILE_FIXTURE_DIR) + ":" + BEELOOP_FIXTURE_DIR).c_str(), 1);
  PluginLoader loader;
  std::set<std::string> names;
  for (const auto& c : loader.Classes()) names.insert(c.slot + "/" + c.name);
  EXPECT_TRUE(names.count("flow/fixture_flow"));
  EXPECT_TRUE(names.count("plant/planar_body"));
  EXPECT_FALSE(names.count("flow/crashing_flow"));
  EXPECT_TRUE(AnyContains(loader.ScanErrors(), "bad_crashing_constructor.so", "probe process"));
  EXPECT_TRUE(AnyContains(loader.ScanErrors(), "bad_wild_descriptor.so", "probe process"));
  // The command line's listing says the same and exits 0.
  const std::string out = ::testing::TempDir() + "/plugins_listing.txt";
  const std::string cmd =
      fmt::format("BEELOOP_PLUGIN_PATH={}:{} {} plugins >{} 2>&1", BEELOOP_HOSTILE_FIXTURE_DIR,
                  BEELOOP_FIXTURE_DIR, BEELOOP_CLI, out);
  EXPECT_EQ(std::system(cmd.c_str()), 0);
  std::ifstream in(out);
  std::stringstream text;
  text << in.rdbuf();
  EXPECT_THAT(text.str(), AllOf(HasSubstr("fixture_flow"), HasSubstr("skipped"),
                                HasSubstr("bad_crashing_constructor.so")));
}

TEST(PluginLoaderTest, FolderPolicyNamesEverySkippedEntry) {
  namespace fs = std::filesystem;
  const fs::path root = fs::path(::testing::TempDir()) / "plugin_folder_policy";
  fs::remove_all(root);
  fs::create_directories(root / "open");
  ::chmod((root / "open").c_str(), 0777);
  std::ofstream(root / "lib.so") << "not a folder";
  ::setenv("BEELOOP_PLUGIN_PATH",
           fmt::format("relative/plugins:{}:{}:{}:{}", (root / "missing").string(),
                       (root / "lib.so").string(), (root / "open").string(), BEELOOP_FIXTURE_DIR)
               .c_str(),
           1);
  ::unsetenv("BEELOOP_ALLOW_WORLD_WRITABLE_PLUGINS");
  {
    PluginLoader loader;
    const auto& w = loader.Warnings();
    EXPECT_TRUE(AnyContains(w, "relative/plugins", "relative path"));
    EXPECT_TRUE(AnyContains(w, (root / "missing").string(), "does not exist"));
    EXPECT_TRUE(AnyContains(w, (root / "lib.so").string(), "is a file, not a folder"));
    EXPECT_TRUE(AnyContains(w, (root / "open").string(), "world-writable"));
    ASSERT_EQ(loader.search_path().front(), fs::path(BEELOOP_FIXTURE_DIR));
    (void)loader.Find("flow", "fixture_flow");
  }
  ::setenv("BEELOOP_ALLOW_WORLD_WRITABLE_PLUGINS", "1", 1);
  {
    PluginLoader loader;
    EXPECT_FALSE(AnyContains(loader.Warnings(), (root / "open").string(), "world-writable"));
    EXPECT_EQ(loader.search_path().front(), root / "open");
  }
  ::unsetenv("BEELOOP_ALLOW_WORLD_WRITABLE_PLUGINS");
}

TEST(PluginLoaderTest, ClassIndexOfEveryBundledLibraryMatchesItsDescriptor) {
  // Second implementation: what dlopen + the descriptor say, against what the
  // index section says, for every bundled plugin (Find uses the index alone).
  ::unsetenv("BEELOOP_PLUGIN_PATH");
  PluginLoader listing;
  std::set<std::string> from_descriptors;
  for (const auto& c : listing.Classes()) from_descriptors.insert(c.slot + "/" + c.name);
  ASSERT_GE(from_descriptors.size(), 8u);
  for (const std::string& entry : from_descriptors) {
    PluginLoader lazy;
    const auto slash = entry.find('/');
    const ClassInfo& info = lazy.Find(entry.substr(0, slash), entry.substr(slash + 1));
    EXPECT_EQ(info.slot + "/" + info.name, entry);
  }
}

/// A world that renders the wrong size and a sensor that returns no image:
/// each breaks its interface's output contract.
class WrongSizeWorld final : public IEnvironment {
  void DoConfigure(const ParameterSet&) override {}
  Wind DoWindAt(double, const BodyState&) override { return {}; }
  void DoRender(const CameraSpec&, const Pose&, Image* rgb) override { *rgb = Image(2, 2, 3); }
};
class EmptySensor final : public ISensor {
  void DoConfigure(const ParameterSet&) override {}
  CameraSpec DoCamera() const override { return {}; }
  void DoCapture(double, const Pose&, IEnvironment&, SensorFrame*) override {}
};

TEST(ComponentTest, BrokenOutputContractsPutTheComponentInItsErrorState) {
  RunContext ctx;
  ctx.loop_period_s = 0.01;
  ctx.plant_step_s = 0.001;
  WrongSizeWorld world;
  world.Configure(ParameterSet{});
  world.Start(ctx);
  EmptySensor sensor;
  sensor.Configure(ParameterSet{});
  sensor.Start(ctx);
  CameraSpec camera;
  camera.width_px = 8;
  camera.height_px = 8;
  camera.fov_deg = 90;
  Image rgb;
  EXPECT_THROW(world.Render(camera, Pose{}, &rgb), Error);
  EXPECT_EQ(world.state(), LifecycleState::kError);
  SensorFrame frame;
  EXPECT_THROW(sensor.Capture(0, Pose{}, world, &frame), Error);
  EXPECT_EQ(sensor.state(), LifecycleState::kError);
}

/// Renders a grey image of the asked size: a world that keeps its contract.
class GreyWorld final : public IEnvironment {
  void DoConfigure(const ParameterSet&) override {}
  Wind DoWindAt(double, const BodyState&) override { return {}; }
  void DoRender(const CameraSpec& c, const Pose&, Image* rgb) override {
    *rgb = Image(c.width_px, c.height_px, 3);
  }
};

// IEnvironment::Render takes exactly the camera limits of types.hpp (the
// sensors' schemas and the renderer share them); before, it took any field of
// view in (0, 180) and any supersample >= 1, which no renderer drew.
TEST(ComponentTest, RenderTakesExactlyTheCameraLimits) {
  RunContext ctx;
  ctx.loop_period_s = 0.01;
  ctx.plant_step_s = 0.001;
  Image rgb;
  auto render = [&](double fov_deg, int supersample) {
    GreyWorld world;
    world.Configure(ParameterSet{});
    world.Start(ctx);
    CameraSpec camera;
    camera.width_px = camera.height_px = 8;
    camera.fov_deg = fov_deg;
    camera.supersample = supersample;
    world.Render(camera, Pose{}, &rgb);
  };
  EXPECT_NO_THROW(render(kMinFovDeg, 1));
  EXPECT_NO_THROW(render(kMaxFovDeg, kMaxSupersample));
  EXPECT_THAT([&] { render(175, 1); },
              ThrowsMessage<std::invalid_argument>(
                  AllOf(HasSubstr("fov in [1, 170] deg"), HasSubstr("fov 175 deg"))));
  EXPECT_THAT([&] { render(0.5, 1); }, ThrowsMessage<std::invalid_argument>(HasSubstr("fov 0.5")));
  EXPECT_THAT([&] { render(90, kMaxSupersample + 1); },
              ThrowsMessage<std::invalid_argument>(HasSubstr("supersample in [1, 8]")));
  EXPECT_EQ(CameraSpec{}.supersample, kDefaultSupersample);
  EXPECT_EQ(CameraSpec{}.fov_deg, kDefaultFovDeg);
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
