// The plugin's settings compiled as a build without the X11 stimulus display
// compiles them (BEELOOP_HAVE_X11_DISPLAY=0, as -DBEELOOP_WITH_X11=OFF does):
// display: x11 is refused naming the build option, and the other displays
// read as in every build.

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "beeloop/core/sensor.hpp"
#include "beeloop/testing/parameter_error.hpp"
#include "beeloop/testing/plugin_harness.hpp"
#include "centeye_firefly_settings.hpp"

static_assert(BEELOOP_HAVE_X11_DISPLAY == 0, "this test is the build without X11");

namespace {

using ::testing::AllOf;
using ::testing::HasSubstr;

beeloop::ParameterSet Params(const std::string& display) {
  return beeloop::testing::LoadPlugin<beeloop::ISensor>(BEELOOP_PLUGIN_DIR, "centeye_firefly",
                                                        {"display=" + display})
      .params;
}

TEST(SettingsWithoutX11Test, DisplayX11IsRefusedNamingTheBuildOption) {
  const beeloop::ParameterSet x11 = Params("x11");
  EXPECT_THAT([&] { (void)beeloop::centeye_firefly::ReadSettings(x11); },
              beeloop::testing::ThrowsParameterError(
                  "display", AllOf(HasSubstr("found x11"), HasSubstr("-DBEELOOP_WITH_X11=OFF"),
                                   HasSubstr("-DBEELOOP_WITH_X11=ON"))));
}

TEST(SettingsWithoutX11Test, TheOtherDisplaysReadAsInEveryBuild) {
  using Display = beeloop::centeye_firefly::Settings::Display;
  EXPECT_EQ(beeloop::centeye_firefly::ReadSettings(Params("offscreen")).display,
            Display::kOffscreen);
  beeloop::centeye_firefly::Settings s =
      beeloop::centeye_firefly::ReadSettings(Params("offscreen"));
  const beeloop::centeye_firefly::StimulusParts parts = beeloop::centeye_firefly::OpenStimulus(&s);
  EXPECT_NE(parts.display, nullptr);
  EXPECT_NE(parts.source, nullptr);
}

}  // namespace
