// libFuzzer target: the sweep file parser (LoadSweepFile, core/sweep/sweep.cpp),
// then the grid and the summary table of what it accepted.
//
// The input is written to <scratch>/sweeps/fuzz.yaml beside <scratch>/hover.yaml,
// so `base: ../hover.yaml` (as in configs/sweeps/) names a file that exists.
// Documented outcome: beeloop::ConfigError. Findings: any other exception, a
// crash or sanitizer report, a grid whose size disagrees with PointCount().

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "beeloop/core/errors.hpp"
#include "fuzz_support.hpp"
#include "sweep.hpp"

namespace {

beeloop::fuzz::ScratchDir* g_scratch = nullptr;

// Expanding is linear in the points (up to the parser's limit of a million):
// past this many the target only parses, so that no input looks like a hang.
constexpr std::size_t kMaxExpandedPoints = 4096;

}  // namespace

extern "C" int LLVMFuzzerInitialize(int* /*argc*/, char*** /*argv*/) {
  g_scratch = new beeloop::fuzz::ScratchDir();
  std::filesystem::create_directories(g_scratch->path() / "sweeps");
  // The sweep parser checks only that the base is a regular file.
  (void)g_scratch->Write("hover.yaml", "run: {duration_s: 1}\n");
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const auto path = g_scratch->Write("sweeps/fuzz.yaml", beeloop::fuzz::Text(data, size));
  beeloop::sweep::SweepSpec spec;
  try {
    spec = beeloop::sweep::LoadSweepFile(path);
  } catch (const beeloop::ConfigError&) {
    return 0;
  } catch (const std::exception& e) {
    beeloop::fuzz::UndocumentedException(e);
  }
  if (spec.PointCount() > kMaxExpandedPoints) return 0;
  try {
    const std::vector<beeloop::sweep::Point> points = beeloop::sweep::ExpandGrid(spec);
    if (points.size() != spec.PointCount()) {
      beeloop::fuzz::Finding("ExpandGrid gave " + std::to_string(points.size()) +
                             " points, PointCount() says " + std::to_string(spec.PointCount()));
    }
    const std::vector<std::optional<beeloop::sweep::PointResult>> results(points.size());
    const std::vector<std::string> no_result(points.size(), "not_run");
    (void)beeloop::sweep::SummaryCsv(spec, points, results, no_result);
  } catch (const std::exception& e) {
    beeloop::fuzz::UndocumentedException(e);  // an accepted sweep must expand
  }
  return 0;
}
