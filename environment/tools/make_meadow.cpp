// Writes the default meadow scene (textures, height map, sky, 3DS flowers, YAML)
// into the folder given as the only argument. Run by the build.
#include <exception>
#include <iostream>

#include "beeloop/environment/meadow_assets.hpp"

int main(int argc, char** argv) {
  if (argc != 2) {
    std::cerr << "usage: " << argv[0] << " <output folder>\n";
    return 2;
  }
  try {
    beeloop::environment::WriteMeadowAssets(argv[1]);
  } catch (const std::exception& e) {
    std::cerr << argv[0] << ": " << e.what() << "\n";
    return 1;
  }
  return 0;
}
