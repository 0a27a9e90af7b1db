#include "beeloop/environment/meadow_assets.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <fstream>
#include <numbers>
#include <opencv2/core.hpp>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "beeloop/core/atomic_file.hpp"
#include "beeloop/environment/scene.hpp"
#include "image_io.hpp"

namespace beeloop::environment {
namespace {

// Ground placement, shared by the height map and meadow.yaml.
constexpr double kGroundSizeX = 60.0;
constexpr double kGroundSizeY = 36.0;
constexpr double kGroundCenterY = 15.0;
constexpr double kHeightBase = -0.5;
constexpr double kHeightScale = 32.0;
constexpr int kHeightMapSize = 129;
// Ground mesh vertices in X and Y: 7.5 m x 6 m cells, 96 triangles. llvmpipe pays
// for every triangle a fragment block touches (docs/environment.md), so the
// terrain is coarse and the detail is in the texture. The hill and the side
// slopes start on grid lines, so the mesh is exactly flat where the flowers stand.
constexpr int kGridX = 9;
constexpr int kGridY = 7;
constexpr double kCellX = kGroundSizeX / (kGridX - 1);
constexpr double kCellY = kGroundSizeY / (kGridY - 1);
constexpr double kGroundMinY = kGroundCenterY - kGroundSizeY / 2;
constexpr double kHillStartY = kGroundMinY + kCellY;  // second grid row: Y = 3 m
constexpr double kHillEndY = kHillStartY + 2 * kCellY;
constexpr double kSideStartX = kCellX;  // first column off the centre: 7.5 m
constexpr double kSideEndX = kSideStartX + 2 * kCellX;
constexpr int kTextureSize = 512;
constexpr int kSkySize = 128;

/// Integer hash to [0, 1): deterministic on every platform (no std random engines).
double Hash(std::uint32_t x, std::uint32_t y, std::uint32_t z, std::uint32_t seed) {
  std::uint32_t h = seed * 0x9E3779B9u ^ x * 0x85EBCA6Bu ^ y * 0xC2B2AE35u ^ z * 0x27D4EB2Fu;
  h ^= h >> 16;
  h *= 0x7FEB352Du;
  h ^= h >> 15;
  h *= 0x846CA68Bu;
  h ^= h >> 16;
  return static_cast<double>(h) / 4294967296.0;
}

double Fade(double t) { return t * t * t * (t * (t * 6.0 - 15.0) + 10.0); }

/// Value noise with a lattice that wraps every `period` cells (tileable), 0..1.
double TileNoise(double x, double y, int period, std::uint32_t seed) {
  const double fx = std::floor(x), fy = std::floor(y);
  const double tx = Fade(x - fx), ty = Fade(y - fy);
  auto at = [&](double ix, double iy) {
    const auto wx =
        static_cast<std::uint32_t>(((static_cast<long>(ix) % period) + period) % period);
    const auto wy =
        static_cast<std::uint32_t>(((static_cast<long>(iy) % period) + period) % period);
    return Hash(wx, wy, 0, seed);
  };
  const double a = at(fx, fy), b = at(fx + 1, fy), c = at(fx, fy + 1), d = at(fx + 1, fy + 1);
  return (a + (b - a) * tx) * (1 - ty) + (c + (d - c) * tx) * ty;
}

/// 3D value noise (not tiled), 0..1.
double Noise3(double x, double y, double z, std::uint32_t seed) {
  const double fx = std::floor(x), fy = std::floor(y), fz = std::floor(z);
  const double tx = Fade(x - fx), ty = Fade(y - fy), tz = Fade(z - fz);
  auto at = [&](double dx, double dy, double dz) {
    return Hash(static_cast<std::uint32_t>(static_cast<std::int32_t>(fx + dx)),
                static_cast<std::uint32_t>(static_cast<std::int32_t>(fy + dy)),
                static_cast<std::uint32_t>(static_cast<std::int32_t>(fz + dz)), seed);
  };
  auto lerp = [](double a, double b, double t) { return a + (b - a) * t; };
  const double x00 = lerp(at(0, 0, 0), at(1, 0, 0), tx), x10 = lerp(at(0, 1, 0), at(1, 1, 0), tx);
  const double x01 = lerp(at(0, 0, 1), at(1, 0, 1), tx), x11 = lerp(at(0, 1, 1), at(1, 1, 1), tx);
  return lerp(lerp(x00, x10, ty), lerp(x01, x11, ty), tz);
}

double SmoothStep(double e0, double e1, double x) {
  const double t = std::clamp((x - e0) / (e1 - e0), 0.0, 1.0);
  return t * t * (3.0 - 2.0 * t);
}

cv::Vec3b Mix(const cv::Vec3d& a, const cv::Vec3d& b, double t) {
  const cv::Vec3d c = a * (1.0 - t) + b * t;
  // Stored as BGR for OpenCV.
  return {cv::saturate_cast<std::uint8_t>(c[2]), cv::saturate_cast<std::uint8_t>(c[1]),
          cv::saturate_cast<std::uint8_t>(c[0])};
}

void WritePng(const std::filesystem::path& file, const cv::Mat& image) {
  const std::vector<std::uint8_t> png = beeloop::image_io::EncodePng(image);
  beeloop::WriteFileAtomically(
      file, std::string_view(reinterpret_cast<const char*>(png.data()), png.size()));
}

/// Grass with mid-frequency structure: periods from 1/4 of the tile down to about
/// 8 texels (6 cm at 4 m per tile); nothing finer, so mip-mapping has little to remove.
cv::Mat MakeGroundTexture() {
  cv::Mat img(kTextureSize, kTextureSize, CV_8UC3);
  const cv::Vec3d dark(35, 80, 25), light(120, 170, 55), straw(190, 180, 90), soil(115, 85, 55);
  for (int r = 0; r < kTextureSize; ++r) {
    for (int c = 0; c < kTextureSize; ++c) {
      double n = 0.0, amp_sum = 0.0, amp = 1.0;
      for (int period = 4; period <= 64; period *= 2) {
        const double s = static_cast<double>(period) / kTextureSize;
        n += amp * TileNoise(c * s, r * s, period, 1u + static_cast<std::uint32_t>(period));
        amp_sum += amp;
        amp *= 0.75;
      }
      n /= amp_sum;
      const double patches = TileNoise(c * 8.0 / kTextureSize, r * 8.0 / kTextureSize, 8, 99u);
      const double specks = TileNoise(c * 48.0 / kTextureSize, r * 48.0 / kTextureSize, 48, 7u);
      cv::Vec3b px = Mix(dark, light, SmoothStep(0.3, 0.7, n));
      if (patches > 0.72) px = Mix(soil, dark, SmoothStep(0.3, 0.6, n));
      if (specks > 0.8) px = Mix(straw, light, 0.3 * n);
      img.at<cv::Vec3b>(r, c) = px;
    }
  }
  return img;
}

cv::Mat MakeHeightMap() {
  cv::Mat img(kHeightMapSize, kHeightMapSize, CV_16UC1);
  for (int r = 0; r < kHeightMapSize; ++r) {
    for (int c = 0; c < kHeightMapSize; ++c) {
      const double x = -kGroundSizeX / 2 + kGroundSizeX * c / (kHeightMapSize - 1);
      const double y = kGroundCenterY + kGroundSizeY / 2 - kGroundSizeY * r / (kHeightMapSize - 1);
      const double p = (MeadowHeightM(x, y) - kHeightBase) / kHeightScale;
      img.at<std::uint16_t>(r, c) = cv::saturate_cast<std::uint16_t>(std::lround(p * 65535.0));
    }
  }
  return img;
}

/// Sky colour for a world direction: gradient with soft clouds (at infinity it
/// only carries rotational flow, so it need not be detailed).
cv::Vec3b SkyColour(const Eigen::Vector3d& d) {
  const double elev = std::asin(std::clamp(d.z(), -1.0, 1.0));
  const cv::Vec3d horizon(205, 225, 245), zenith(90, 140, 225), below(110, 120, 95);
  if (elev < 0.0) return Mix(horizon, below, SmoothStep(0.0, 0.15, -elev));
  cv::Vec3b sky = Mix(horizon, zenith, SmoothStep(0.0, 1.2, elev));
  const double n = 0.6 * Noise3(d.x() * 3, d.y() * 3, d.z() * 3, 5u) +
                   0.4 * Noise3(d.x() * 7, d.y() * 7, d.z() * 7, 6u);
  const double cloud = SmoothStep(0.55, 0.75, n) * SmoothStep(0.02, 0.2, elev);
  const cv::Vec3d s(sky[2], sky[1], sky[0]);
  return Mix(s, cv::Vec3d(250, 250, 250), 0.8 * cloud);
}

void WriteSky(const std::filesystem::path& dir) {
  // Faces in the renderer's convention (scene.hpp: SkyFaceAxis, SkyFaceUp).
  const std::array<const char*, 6> names{"pos_x", "neg_x", "pos_y", "neg_y", "pos_z", "neg_z"};
  for (std::size_t i = 0; i < names.size(); ++i) {
    cv::Mat img(kSkySize, kSkySize, CV_8UC3);
    for (int r = 0; r < kSkySize; ++r) {
      for (int c = 0; c < kSkySize; ++c) {
        img.at<cv::Vec3b>(r, c) = SkyColour(SkyFaceDirection(i, c, r, kSkySize));
      }
    }
    WritePng(dir / (std::string("sky_") + names[i] + ".png"), img);
  }
}

struct Placement {
  double x, y, scale, yaw_deg;
  const char* file;
};

std::vector<Placement> FlowerPlacements() {
  // Spread 0.6 .. 2.9 m in front and +-3.5 m to the sides, where the ground mesh
  // is flat (Y < kHillStartY); a fixed hash keeps it reproducible without a
  // random engine.
  std::vector<Placement> out;
  for (std::uint32_t i = 0; i < 12; ++i) {
    const double x = -3.5 + 7.0 * Hash(i, 1, 0, 42u);
    const double y = 0.6 + 2.3 * Hash(i, 2, 0, 42u);
    const double scale = 0.35 + 0.45 * Hash(i, 3, 0, 42u);
    const double yaw = -30.0 + 60.0 * Hash(i, 4, 0, 42u);
    out.push_back({x, y, scale, yaw, (i % 2 == 0) ? "flower_yellow.3ds" : "flower_violet.3ds"});
  }
  return out;
}

void WriteSceneYaml(const std::filesystem::path& file) {
  std::ofstream out(file, std::ios::trunc);
  char buf[256];
  out << "# Default beeloop scene, written by beeloop_make_meadow (environment/tools).\n"
         "# World frame: X right, Y away from the camera at hover, Z up; metres.\n"
         "ambient: 0.5\n"
         "sun_direction: [0.3, -0.5, 0.8]\n"
         "sky:\n"
         "  faces:\n";
  for (const char* n : {"pos_x", "neg_x", "pos_y", "neg_y", "pos_z", "neg_z"}) {
    out << "    " << n << ": sky_" << n << ".png\n";
  }
  std::snprintf(buf, sizeof buf,
                "ground:\n"
                "  height_map: ground_height.png\n"
                "  texture: ground_texture.png\n"
                "  size_m: [%.1f, %.1f]\n"
                "  center_m: [0.0, %.1f]\n"
                "  height_scale_m: %.1f\n"
                "  base_m: %.1f\n"
                "  grid: [%d, %d]\n"
                "  texture_tile_m: 4.0\n"
                "models:\n",
                kGroundSizeX, kGroundSizeY, kGroundCenterY, kHeightScale, kHeightBase, kGridX,
                kGridY);
  out << buf;
  for (const Placement& p : FlowerPlacements()) {
    std::snprintf(buf, sizeof buf,
                  "  - file: %s\n"
                  "    position_m: [%.3f, %.3f, %.3f]\n"
                  "    rpy_deg: [0, 0, %.1f]\n"
                  "    scale: %.3f\n",
                  p.file, p.x, p.y, MeadowHeightM(p.x, p.y) - 0.02, p.yaw_deg, p.scale);
    out << buf;
  }
  if (!out) throw std::runtime_error("cannot write scene file '" + file.string() + "'");
}

}  // namespace

double MeadowHeightM(double x_m, double y_m) {
  // Hillside in +Y: flat near the camera, 22 m higher from Y = 15 m on.
  const double hill = 22.0 * SmoothStep(kHillStartY, kHillEndY, y_m);
  // Side slopes so that a bee drifting several metres in X still sees terrain.
  // No finer relief: the 9 x 7 mesh could not carry it (see kGridX).
  const double sides = 8.0 * SmoothStep(kSideStartX, kSideEndX, std::abs(x_m));
  return hill + sides;
}

ThreeDsModel MakeFlowerModel(const FlowerStyle& style) {
  if (style.petal_count < 3 || style.petal_count > 12) {
    throw std::invalid_argument("MakeFlowerModel: expected petal_count in [3, 12], found " +
                                std::to_string(style.petal_count));
  }
  ThreeDsModel m;
  m.materials = {{"stem", {60, 120, 40}},
                 {"leaf", {80, 150, 50}},
                 {"petal_a", style.petal_a_rgb},
                 {"petal_b", style.petal_b_rgb},
                 {"centre", style.centre_rgb}};
  const float head_z = 1.0f;
  using V = Eigen::Vector3f;

  // Few, large triangles: llvmpipe's cost grows with every triangle a fragment
  // block touches (docs/environment.md), so each part is the fewest faces that
  // keep its outline: 14 triangles with 6 petals.
  using I = std::uint16_t;
  // Stem: a ribbon in the X-Z plane, facing the camera.
  ThreeDsObject stem{"stem", {}, {}, "stem"};
  stem.vertices = {V(-0.015f, 0.0f, 0.0f), V(0.015f, 0.0f, 0.0f), V(0.015f, 0.0f, head_z - 0.03f),
                   V(-0.015f, 0.0f, head_z - 0.03f)};
  stem.faces = {{0, 1, 2}, {0, 2, 3}};

  // Two leaves: triangles leaning out to -X and +X.
  ThreeDsObject leaves{"leaves", {}, {}, "leaf"};
  for (int side : {-1, 1}) {
    const float s = static_cast<float>(side), z = side < 0 ? 0.35f : 0.5f;
    const auto b = static_cast<I>(leaves.vertices.size());
    leaves.vertices.push_back(V(0.0f, 0.0f, z));
    leaves.vertices.push_back(V(s * 0.25f, -0.02f, z + 0.22f));
    leaves.vertices.push_back(V(s * 0.14f, 0.03f, z + 0.01f));
    leaves.faces.push_back({b, static_cast<I>(b + 1), static_cast<I>(b + 2)});
  }

  // Petals: triangles in the X-Z plane around the head, alternating colours.
  ThreeDsObject petals[2] = {{"petals_a", {}, {}, "petal_a"}, {"petals_b", {}, {}, "petal_b"}};
  for (int k = 0; k < style.petal_count; ++k) {
    const float a = 2.0f * std::numbers::pi_v<float> * static_cast<float>(k) /
                    static_cast<float>(style.petal_count);
    const V dir(std::cos(a), 0.0f, std::sin(a)), perp(-std::sin(a), 0.0f, std::cos(a));
    const V c(0.0f, -0.01f, head_z);
    ThreeDsObject& o = petals[k % 2];
    const auto b = static_cast<I>(o.vertices.size());
    o.vertices.push_back(c + 0.05f * dir - 0.07f * perp);
    o.vertices.push_back(c + 0.26f * dir + V(0.0f, -0.02f, 0.0f));
    o.vertices.push_back(c + 0.05f * dir + 0.07f * perp);
    o.faces.push_back({b, static_cast<I>(b + 1), static_cast<I>(b + 2)});
  }

  // Centre: a hexagonal disc in front of the petals (a fan of 4 triangles).
  ThreeDsObject centre{"centre", {}, {}, "centre"};
  constexpr int kRim = 6;
  for (int k = 0; k < kRim; ++k) {
    const float a = 2.0f * std::numbers::pi_v<float> * static_cast<float>(k) / kRim;
    centre.vertices.push_back(V(0.06f * std::cos(a), -0.02f, head_z + 0.06f * std::sin(a)));
  }
  for (int k = 1; k + 1 < kRim; ++k) {
    centre.faces.push_back({0, static_cast<I>(k + 1), static_cast<I>(k)});
  }

  m.objects = {stem, leaves, petals[0], petals[1], centre};
  return m;
}

void WriteMeadowAssets(const std::filesystem::path& out_dir) {
  std::filesystem::create_directories(out_dir);
  WritePng(out_dir / "ground_texture.png", MakeGroundTexture());
  WritePng(out_dir / "ground_height.png", MakeHeightMap());
  WriteSky(out_dir);
  WriteThreeDsFile(MakeFlowerModel(FlowerStyle{}), out_dir / "flower_yellow.3ds");
  FlowerStyle violet;
  violet.petal_a_rgb = {150, 60, 200};
  violet.petal_b_rgb = {200, 130, 235};
  violet.centre_rgb = {240, 210, 60};
  violet.petal_count = 5;
  WriteThreeDsFile(MakeFlowerModel(violet), out_dir / "flower_violet.3ds");
  WriteSceneYaml(out_dir / "meadow.yaml");
}

}  // namespace beeloop::environment
