#include "beeloop/sensors/default_lut.hpp"

#include <dlfcn.h>

#include <cstdlib>
#include <stdexcept>
#include <string>

#ifndef BEELOOP_SENSORS_INSTALL_LUT_DIR
#error "BEELOOP_SENSORS_INSTALL_LUT_DIR must be defined by the build"
#endif

namespace beeloop::sensors {
namespace {
// Any object inside this library: dladdr() maps its address to our .so's path.
const int kLibraryAnchor = 0;
}  // namespace

std::vector<std::filesystem::path> LutSearchPaths() {
  // One variable names the data folder (scenes, LUTs, scripts); a user who
  // still sets the old LUT-only one is told, not silently ignored.
  if (const char* old = std::getenv("BEELOOP_LUT_DIR"); old != nullptr) {
    throw std::runtime_error(
        std::string("BEELOOP_LUT_DIR is no longer read: unset it and set BEELOOP_DATA_DIR to the "
                    "data folder that holds luts/ (BEELOOP_LUT_DIR was '") +
        old + "')");
  }
  std::vector<std::filesystem::path> paths;
  if (const char* env = std::getenv("BEELOOP_DATA_DIR"); env != nullptr && *env != '\0') {
    paths.push_back(std::filesystem::path(env) / "luts");
  }
  // Relative to this library, so the build tree and any relocated install work.
  Dl_info info{};
  if (dladdr(&kLibraryAnchor, &info) != 0 && info.dli_fname != nullptr) {
    const std::filesystem::path lib_dir = std::filesystem::absolute(info.dli_fname).parent_path();
    paths.push_back(lib_dir / ".." / "share" / "beeloop" / "luts");
    paths.push_back(lib_dir / ".." / ".." / "share" / "beeloop" / "luts");
  }
  paths.emplace_back(BEELOOP_SENSORS_INSTALL_LUT_DIR);
  for (auto& p : paths) p = p.lexically_normal();
  return paths;
}

std::filesystem::path FindLut(const std::filesystem::path& file_name) {
  const std::vector<std::filesystem::path> paths = LutSearchPaths();
  std::string searched;
  for (const auto& dir : paths) {
    const std::filesystem::path candidate = dir / file_name;
    std::error_code ec;
    if (std::filesystem::is_regular_file(candidate, ec)) return candidate;
    searched += "\n  " + candidate.string();
  }
  throw std::runtime_error(
      "FindLut: '" + file_name.string() + "' not found; searched:" + searched +
      "\n(build the beeloop_default_lut target, or set BEELOOP_DATA_DIR to a folder "
      "with luts/ in it)");
}

std::shared_ptr<const IntensityLut> SharedDefaultLut() {
  static const std::shared_ptr<const IntensityLut> lut =
      std::make_shared<const IntensityLut>(IntensityLut::Load(FindLut()));
  return lut;
}

}  // namespace beeloop::sensors
