// libFuzzer target: the run configuration parser (LoadRunConfig, core/src/config.cpp)
// against the real plugins of the build tree.
//
// The input is the YAML file. A line `#--set SECTION.KEY=VALUE` (a comment to
// YAML) is also passed as an override, so the `--set` path is fuzzed with the
// file it applies to. Documented outcome: beeloop::Error (ConfigError names
// file:line:column; a plugin lookup fails as PluginError inside it).
// Findings: any other exception, a crash or sanitizer report, and a
// configuration that loads but whose ResolvedConfigYaml() does not load
// again (the round trip config.hpp promises).

#include <cstdint>
#include <cstdlib>
#include <sstream>
#include <string>
#include <vector>

#include "beeloop/core/config.hpp"
#include "beeloop/core/errors.hpp"
#include "beeloop/core/plugin_loader.hpp"
#include "fuzz_support.hpp"

namespace {

beeloop::PluginLoader* g_loader = nullptr;
beeloop::fuzz::ScratchDir* g_scratch = nullptr;

constexpr std::string_view kSetMarker = "#--set ";

std::vector<std::string> Overrides(const std::string& text) {
  std::vector<std::string> out;
  std::istringstream lines(text);
  std::string line;
  while (std::getline(lines, line)) {
    if (line.starts_with(kSetMarker)) out.push_back(line.substr(kSetMarker.size()));
  }
  return out;
}

}  // namespace

extern "C" int LLVMFuzzerInitialize(int* /*argc*/, char*** /*argv*/) {
  // Only the plugins next to this build's libbeeloop_core: a stray
  // BEELOOP_PLUGIN_PATH would make runs differ between machines.
  ::unsetenv("BEELOOP_PLUGIN_PATH");
  g_loader = new beeloop::PluginLoader();
  g_scratch = new beeloop::fuzz::ScratchDir();
  // Scan once here, not in the first input: a slow first input would look like a hang.
  std::vector<std::string> missing;
  for (const auto& slot : beeloop::SlotNames()) {
    bool found = false;
    for (const auto& c : g_loader->Classes()) found = found || c.slot == slot;
    if (!found) missing.push_back(slot);
  }
  if (!missing.empty()) {
    std::string slots;
    for (const auto& s : missing) slots += " " + s;
    for (const auto& e : g_loader->ScanErrors()) std::fprintf(stderr, "  %s\n", e.c_str());
    beeloop::fuzz::Finding("no plugin for slot(s)" + slots + " in " +
                           beeloop::BundledPluginDirectory().string() +
                           ": build the plugins first (docs/fuzzing.md)");
  }
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text = beeloop::fuzz::Text(data, size);
  const auto path = g_scratch->Write("fuzz.yaml", text);
  beeloop::RunConfig config;
  try {
    config = beeloop::LoadRunConfig(path, Overrides(text), *g_loader);
  } catch (const beeloop::Error&) {
    return 0;
  } catch (const std::exception& e) {
    beeloop::fuzz::UndocumentedException(e);
  }
  // Loaded: the resolved form must load again (a run folder's config.yaml is rerunnable).
  std::string resolved;
  try {
    resolved = beeloop::ResolvedConfigYaml(config);
    const auto again = g_scratch->Write("resolved.yaml", resolved);
    (void)beeloop::LoadRunConfig(again, {}, *g_loader);
  } catch (const std::exception& e) {
    beeloop::fuzz::Finding(std::string("the resolved configuration does not load again: ") +
                           e.what() + "\n--- resolved ---\n" + resolved);
  }
  return 0;
}
