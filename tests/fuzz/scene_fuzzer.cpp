// libFuzzer target: the scene file parser (ParseScene, environment/src/scene.cpp).
// Parse only: no file the scene names is opened and nothing is rendered (no EGL).
//
// Documented outcome: SceneError. Findings: any other exception, a crash or
// sanitizer report.

#include <cstdint>
#include <string>

#include "beeloop/environment/scene.hpp"
#include "fuzz_support.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  try {
    (void)beeloop::environment::ParseScene(beeloop::fuzz::Text(data, size), "/fuzz/scenes",
                                           "fuzz.yaml");
  } catch (const beeloop::environment::SceneError&) {
    return 0;
  } catch (const std::exception& e) {
    beeloop::fuzz::UndocumentedException(e);
  }
  return 0;
}
