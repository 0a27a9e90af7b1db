// Every bundled plugin against its own declared schema: a string parameter
// declared with choices must refuse a value outside them when a parameter set
// is made by hand (an SDK test, a tool) -- never fall back to a default. And
// the sensors' numeric ranges and defaults are the limits their model and the
// renderer check.

#include <fmt/format.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cstdlib>
#include <stdexcept>
#include <string>

#include "beeloop/core/config.hpp"
#include "beeloop/core/controller.hpp"
#include "beeloop/core/environment.hpp"
#include "beeloop/core/flow.hpp"
#include "beeloop/core/plant.hpp"
#include "beeloop/core/plugin_loader.hpp"
#include "beeloop/core/sensor.hpp"
#include "beeloop/core/types.hpp"
#include "beeloop/sensors/firefly_model.hpp"
#include "beeloop/testing/parameter_error.hpp"

namespace {

using ::testing::AllOf;
using ::testing::HasSubstr;

std::shared_ptr<beeloop::Component> Make(beeloop::PluginLoader& loader,
                                         const beeloop::ClassInfo& c) {
  if (c.slot == "environment") return loader.Create<beeloop::IEnvironment>(c.name);
  if (c.slot == "sensor") return loader.Create<beeloop::ISensor>(c.name);
  if (c.slot == "flow") return loader.Create<beeloop::IFlow>(c.name);
  if (c.slot == "controller") return loader.Create<beeloop::IController>(c.name);
  return loader.Create<beeloop::IPlant>(c.name);
}

TEST(PluginContractTest, AValueOutsideTheDeclaredChoicesIsRefusedNamingThem) {
  ::unsetenv("BEELOOP_PLUGIN_PATH");
  beeloop::PluginLoader loader;
  int checked = 0;
  for (const beeloop::ClassInfo& c : loader.Classes()) {
    for (const beeloop::ParamInfo& p : c.params) {
      if (p.choices.empty()) continue;
      SCOPED_TRACE(fmt::format("{} plugin '{}', parameter '{}'", c.slot, c.name, p.name));
      // Every default, as the framework fills them in; hardware classes on their emulator.
      std::vector<std::string> key_values;
      if (c.FindParam("transport") != nullptr) key_values.push_back("transport=emulated");
      beeloop::ParameterSet set = beeloop::ValidateKeyValueParameters(key_values, "--param", c);
      set.Set(p.name, std::string("not_a_choice"));
      auto component = Make(loader, c);
      EXPECT_THAT([&] { component->Configure(set); },
                  beeloop::testing::ThrowsParameterError(
                      p.name, AllOf(HasSubstr("not_a_choice"), HasSubstr(p.choices.front()))));
      ++checked;
    }
  }
  EXPECT_GE(checked, 7);
}

// The sensors' schemas are made of the limits the model and the renderer
// check (core/types.hpp, sensors/firefly_model.hpp), and their default texts
// are the defaults of the camera and model structs: one value per limit.
TEST(PluginContractTest, SensorSchemasAreTheCameraAndModelLimits) {
  ::unsetenv("BEELOOP_PLUGIN_PATH");
  beeloop::PluginLoader loader;
  namespace sensors = beeloop::sensors;
  int checked = 0;
  for (const beeloop::ClassInfo& c : loader.Classes()) {
    if (c.slot != "sensor") continue;
    SCOPED_TRACE(c.name);
    auto param = [&](const char* key) -> const beeloop::ParamInfo& {
      const beeloop::ParamInfo* p = c.FindParam(key);
      if (p == nullptr) throw std::runtime_error(std::string("no parameter ") + key);
      return *p;
    };
    const beeloop::ParamInfo& fov = param("fov_deg");
    EXPECT_EQ(fov.min, beeloop::kMinFovDeg);
    EXPECT_EQ(fov.max, beeloop::kMaxFovDeg);
    EXPECT_EQ(std::stod(fov.default_value), beeloop::kDefaultFovDeg);
    EXPECT_EQ(std::stod(fov.default_value), sensors::FireflyConfig{}.field_of_view_deg);
    const beeloop::ParamInfo& ss = param("supersample");
    EXPECT_EQ(ss.min, beeloop::kSupersampleBySize);
    EXPECT_EQ(ss.max, beeloop::kMaxSupersample);
    EXPECT_EQ(std::stoi(ss.default_value), beeloop::kSupersampleBySize);
    for (const char* key : {"bin_rows", "bin_cols"}) {
      EXPECT_EQ(param(key).min, sensors::kMinBinning) << key;
      EXPECT_EQ(param(key).max, sensors::kMaxBinning) << key;
    }
    const beeloop::ParamInfo& res = param("resolution_px");
    EXPECT_EQ(res.max,
              c.name == "centeye_firefly" ? sensors::kChipRows : sensors::kMaxSquareResolutionPx);
    if (c.name == "virtual_firefly") {
      EXPECT_EQ(res.min, sensors::kMinSquareResolutionPx);
    }
    ++checked;
  }
  EXPECT_GE(checked, 1);
}

}  // namespace
