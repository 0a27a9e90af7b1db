// Every bundled plugin against its own declared schema: a string parameter
// declared with choices must refuse a value outside them when a parameter set
// is made by hand (an SDK test, a tool) -- never fall back to a default.

#include <fmt/format.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cstdlib>

#include "beeloop/core/config.hpp"
#include "beeloop/core/controller.hpp"
#include "beeloop/core/environment.hpp"
#include "beeloop/core/flow.hpp"
#include "beeloop/core/plant.hpp"
#include "beeloop/core/plugin_loader.hpp"
#include "beeloop/core/sensor.hpp"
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

}  // namespace
