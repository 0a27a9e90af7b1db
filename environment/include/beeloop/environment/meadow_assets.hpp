#pragma once
/// The default "meadow" scene, generated procedurally at build time (nothing is
/// downloaded): a ground texture and a 16-bit height map that rises into a
/// hillside in +Y and into side slopes at large |X|, six sky faces, two flower
/// models written as binary 3DS, and meadow.yaml that ties them together.
/// Everything is a pure function of the code: the same bytes on every run.

#include <array>
#include <cstdint>
#include <filesystem>

#include "beeloop/environment/three_ds.hpp"

namespace beeloop::environment {

/// Colours of one flower variety (8-bit sRGB-ish, as the 3DS materials store them).
struct FlowerStyle {
  std::array<std::uint8_t, 3> petal_a_rgb{235, 200, 40};
  std::array<std::uint8_t, 3> petal_b_rgb{250, 235, 120};
  std::array<std::uint8_t, 3> centre_rgb{120, 70, 20};
  int petal_count = 6;  ///< 3..12
};

/// A flower 1 m tall (stem along +Z from the origin) with its head facing -Y,
/// i.e. towards a camera at hover. One 3DS object per material: stem, leaves,
/// petals_a, petals_b, centre.
[[nodiscard]] ThreeDsModel MakeFlowerModel(const FlowerStyle& style);

/// Terrain height of the meadow at world (X, Y), metres (the height map samples it).
[[nodiscard]] double MeadowHeightM(double x_m, double y_m);

/// Writes every meadow file into `out_dir` (created if missing): meadow.yaml,
/// ground_texture.png, ground_height.png, sky_{pos,neg}_{x,y,z}.png,
/// flower_yellow.3ds, flower_violet.3ds. Throws std::runtime_error on I/O failure.
void WriteMeadowAssets(const std::filesystem::path& out_dir);

}  // namespace beeloop::environment
