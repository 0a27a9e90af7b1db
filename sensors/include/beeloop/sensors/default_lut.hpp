#pragma once
/// Where the default (synthetic) LUT lives in the build and install trees.

#include <filesystem>
#include <memory>
#include <vector>

#include "beeloop/sensors/intensity_lut.hpp"

namespace beeloop::sensors {

/// File name of the LUT the build makes from the synthetic model.
inline constexpr const char* kDefaultLutFileName = "firefly_synthetic.lut";

/// Folders searched for LUTs, in order: $BEELOOP_DATA_DIR/luts if set (the
/// data folder beeloop::DataDirectory() names);
/// <dir of libbeeloop_sensors>/../share/beeloop/luts (build tree and a
/// lib/ install); <dir>/../../share/beeloop/luts (a lib/<multiarch>/ install);
/// the configured install prefix's share/beeloop/luts. Throws
/// std::runtime_error, naming BEELOOP_DATA_DIR, when the retired
/// BEELOOP_LUT_DIR is set.
[[nodiscard]] std::vector<std::filesystem::path> LutSearchPaths();

/// The first `file_name` found in LutSearchPaths(). Throws std::runtime_error
/// listing every path searched when none has it, or as LutSearchPaths does.
[[nodiscard]] std::filesystem::path FindLut(
    const std::filesystem::path& file_name = kDefaultLutFileName);

/// The default LUT, loaded once per process on first use and shared (tests,
/// benchmarks and tools that want the default without paying 32 MiB each time).
/// Throws as FindLut and IntensityLut::Load do.
[[nodiscard]] std::shared_ptr<const IntensityLut> SharedDefaultLut();

}  // namespace beeloop::sensors
