#include "beeloop/environment/renderer.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <Eigen/LU>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <numeric>
#include <optional>
#include <thread>
#include <tuple>

#include "beeloop/testing/temp_dir.hpp"

namespace beeloop::environment {
namespace {

using ::testing::HasSubstr;
using ::testing::ThrowsMessage;

constexpr double kDeg = std::numbers::pi / 180.0;

Renderer& SharedRenderer() {
  static std::unique_ptr<Renderer> r = Renderer::Create();
  return *r;
}

/// One renderer per averaging path (GPU and CPU downsampling), both with `scene` loaded.
struct AveragingPaths {
  std::unique_ptr<Renderer> gpu;
  std::unique_ptr<Renderer> cpu;
};
AveragingPaths BothAveragingPaths(const SceneDescription& scene) {
  RendererOptions gpu_options;
  gpu_options.downsample = Downsample::kGpu;
  RendererOptions cpu_options;
  cpu_options.downsample = Downsample::kCpu;
  AveragingPaths paths{Renderer::Create(gpu_options), Renderer::Create(cpu_options)};
  paths.gpu->LoadScene(scene);
  paths.cpu->LoadScene(scene);
  return paths;
}

/// The camera these tests' bounds were set with: 4 x 4 samples per pixel
/// (CameraSpec's default is the sensors' 2 x 2).
CameraSpec Camera4() {
  CameraSpec c;
  c.supersample = 4;
  return c;
}

/// The folder for the scene files these tests write; it lives as long as the
/// test process, since a loaded scene names its files.
const std::filesystem::path& TempDir() {
  static const testing::TempDir dir("renderer_test");
  return dir.path();
}

struct Rect {
  double x0, x1, z0, z1;  // world X and Z extents in the plane Y = y
  double y;
};

/// A scene of white rectangles facing the camera (in planes Y = const) on black,
/// lit by ambient light only so white is exactly 255.
SceneDescription RectScene(const std::string& name, const std::vector<Rect>& rects) {
  const auto dir = TempDir();
  {
    std::ofstream mtl(dir / (name + ".mtl"));
    mtl << "newmtl white\nKd 1 1 1\nKa 0 0 0\n";
    std::ofstream obj(dir / (name + ".obj"));
    obj << "mtllib " << name << ".mtl\nusemtl white\n";
    obj.precision(10);
    for (const Rect& r : rects) {
      obj << "v " << r.x0 << " " << r.y << " " << r.z0 << "\n"
          << "v " << r.x1 << " " << r.y << " " << r.z0 << "\n"
          << "v " << r.x1 << " " << r.y << " " << r.z1 << "\n"
          << "v " << r.x0 << " " << r.y << " " << r.z1 << "\n";
    }
    for (std::size_t i = 0; i < rects.size(); ++i) {
      const std::size_t b = 4 * i + 1;
      obj << "f " << b << " " << b + 1 << " " << b + 2 << "\nf " << b << " " << b + 2 << " "
          << b + 3 << "\n";
    }
  }
  std::ofstream yaml(dir / (name + ".yaml"));
  yaml << "ambient: 1.0\nbackground_rgb: [0, 0, 0]\nmodels:\n  - file: " << name << ".obj\n";
  yaml.close();
  return LoadSceneFile(dir / (name + ".yaml"));
}

struct Centroid {
  double u = 0, v = 0, mass = 0;
};

/// Intensity-weighted centroid of channel 0 in continuous pixel coordinates
/// (pixel (0, 0) spans [0, 1) x [0, 1)).
Centroid CentroidOf(const Image& img) {
  Centroid c;
  for (int y = 0; y < img.height(); ++y) {
    for (int x = 0; x < img.width(); ++x) {
      const double w = img.at(x, y, 0);
      c.u += w * (x + 0.5);
      c.v += w * (y + 0.5);
      c.mass += w;
    }
  }
  c.u /= c.mass;
  c.v /= c.mass;
  return c;
}

/// Pinhole projection written from docs/frames.md, independent of the renderer.
Eigen::Vector2d Project(const CameraSpec& spec, const CameraPose& pose, const Eigen::Vector3d& p) {
  const double f = spec.resolution_px / (2.0 * std::tan(spec.fov_deg * kDeg / 2.0));
  const Eigen::Vector3d rel = p - pose.position_world_m;
  const Eigen::Vector3d xb = pose.rotation_world_body.col(0), yb = pose.rotation_world_body.col(1),
                        zb = pose.rotation_world_body.col(2);
  const double depth = rel.dot(zb);
  return {spec.resolution_px / 2.0 + f * rel.dot(yb) / depth,
          spec.resolution_px / 2.0 - f * rel.dot(xb) / depth};
}

TEST(RendererTest, ReportsWhichRendererIsUsed) {
  Renderer& r = SharedRenderer();
  EXPECT_THAT(r.Description(), HasSubstr("GL_RENDERER " + r.GlRenderer()));
  EXPECT_FALSE(r.GlVendor().empty());
  EXPECT_TRUE(r.BackendName() == "device" || r.BackendName() == "surfaceless");
}

// A library leaves the process environment to its program: Create no longer
// sets LP_NUM_THREADS (beeloop's programs do, docs/environment.md).
TEST(RendererTest, CreateLeavesTheEnvironmentAlone) {
  const char* before = std::getenv("LP_NUM_THREADS");
  const std::optional<std::string> saved =
      before != nullptr ? std::optional<std::string>(before) : std::nullopt;
  ::unsetenv("LP_NUM_THREADS");
  const auto r = Renderer::Create();
  EXPECT_EQ(std::getenv("LP_NUM_THREADS"), nullptr);
  if (saved) ::setenv("LP_NUM_THREADS", saved->c_str(), 1);
}

TEST(RendererTest, SquareCoversTheExpectedPixels) {
  Renderer& r = SharedRenderer();
  const double side = 0.4, dist = 1.5;
  r.LoadScene(RectScene("square", {{-side / 2, side / 2, -side / 2, side / 2, dist}}));
  // Multisampling at supersample 2 has 4 sample columns (and rows) per pixel
  // like supersample 4, so the same bounds apply.
  for (const auto& [fov, res, integration] : std::vector<std::tuple<double, int, PixelIntegration>>{
           {60, 64, PixelIntegration::kSupersample},
           {90, 64, PixelIntegration::kSupersample},
           {90, 50, PixelIntegration::kSupersample},
           {110, 128, PixelIntegration::kSupersample},
           {70, 33, PixelIntegration::kSupersample},
           {60, 64, PixelIntegration::kMultisample},
           {90, 50, PixelIntegration::kMultisample},
           {70, 33, PixelIntegration::kMultisample}}) {
    CameraSpec spec = Camera4();
    spec.fov_deg = fov;
    spec.resolution_px = res;
    spec.integration = integration;
    if (integration == PixelIntegration::kMultisample) spec.supersample = 2;
    const Image img = r.Render(spec, CameraPose::Planar(Eigen::Vector3d::Zero(), 0.0));
    ASSERT_EQ(img.width(), res);
    ASSERT_EQ(img.channels(), 3);
    int min_x = res, max_x = -1, min_y = res, max_y = -1;
    for (int y = 0; y < res; ++y) {
      for (int x = 0; x < res; ++x) {
        if (img.at(x, y, 0) > 127) {
          min_x = std::min(min_x, x);
          max_x = std::max(max_x, x);
          min_y = std::min(min_y, y);
          max_y = std::max(max_y, y);
        }
      }
    }
    const double expected = side / (2.0 * dist * std::tan(fov * kDeg / 2.0)) * res;
    const double lo = res / 2.0 - expected / 2.0, hi = res / 2.0 + expected / 2.0;
    // Each side within one pixel of the analytic edge.
    EXPECT_NEAR(min_x, lo, 1.0) << "fov " << fov << " res " << res;
    EXPECT_NEAR(max_x + 1, hi, 1.0) << "fov " << fov << " res " << res;
    EXPECT_NEAR(min_y, lo, 1.0) << "fov " << fov << " res " << res;
    EXPECT_NEAR(max_y + 1, hi, 1.0) << "fov " << fov << " res " << res;
    // Pixel integration measures the width to a fraction of a pixel: the summed
    // intensity of the centre row is the covered length (4x4 sub-samples quantise
    // each edge to 1/4 px).
    double row_sum = 0.0, col_sum = 0.0;
    for (int i = 0; i < res; ++i) {
      row_sum += img.at(i, res / 2, 0) / 255.0;
      col_sum += img.at(res / 2, i, 0) / 255.0;
    }
    EXPECT_NEAR(row_sum, expected, 0.3) << "fov " << fov << " res " << res;
    EXPECT_NEAR(col_sum, expected, 0.3) << "fov " << fov << " res " << res;
    const Centroid c = CentroidOf(img);
    EXPECT_NEAR(c.u, res / 2.0, 0.05);
    EXPECT_NEAR(c.v, res / 2.0, 0.05);
  }
}

/// Where the rectangle {x0, x1, z0, z1} at depth `dist` in front of the planar
/// pose at the origin (psi = 0) lands in a width x height image: each axis
/// through its own pinhole, the vertical focal length from the vertical field
/// of view that square pixels give (docs/frames.md, docs/sensor.md).
struct Footprint {
  double u0, u1, v0, v1;
};
Footprint ExpectedFootprint(int width, int height, double fov_deg, const Rect& r) {
  const double fx = width / (2.0 * std::tan(fov_deg * kDeg / 2.0));
  const double fov_y_rad = 2.0 * std::atan(std::tan(fov_deg * kDeg / 2.0) * height / width);
  const double fy = height / (2.0 * std::tan(fov_y_rad / 2.0));
  // u right = +X, v down = -Z at psi = 0.
  return {width / 2.0 + fx * r.x0 / r.y, width / 2.0 + fx * r.x1 / r.y,
          height / 2.0 - fy * r.z1 / r.y, height / 2.0 - fy * r.z0 / r.y};
}

// The chip's 256 x 128 array and other non-square images: an off-centre
// rectangle lands where each axis' pinhole puts it. Before, the renderer drew
// square images only.
TEST(RendererTest, NonSquareImagesProjectEachAxisThroughItsPinhole) {
  Renderer& r = SharedRenderer();
  const Rect rect{0.1, 0.5, -0.3, 0.05, 2.0};
  r.LoadScene(RectScene("off_centre", {rect}));
  for (const auto& [width, height] :
       std::vector<std::pair<int, int>>{{256, 128}, {128, 256}, {64, 32}, {50, 30}, {48, 48}}) {
    for (const double fov : {60.0, 90.0}) {
      for (const PixelIntegration integration :
           {PixelIntegration::kSupersample, PixelIntegration::kMultisample}) {
        CameraSpec spec = Camera4();
        spec.resolution_px = width;
        spec.height_px = height;
        spec.fov_deg = fov;
        spec.integration = integration;
        if (integration == PixelIntegration::kMultisample) spec.supersample = 2;
        const Image img = r.Render(spec, CameraPose::Planar(Eigen::Vector3d::Zero(), 0.0));
        const std::string what = std::to_string(width) + "x" + std::to_string(height) + " fov " +
                                 std::to_string(fov) + " integration " +
                                 std::to_string(static_cast<int>(integration));
        ASSERT_EQ(img.width(), width) << what;
        ASSERT_EQ(img.height(), height) << what;
        ASSERT_EQ(img.channels(), 3) << what;
        const Footprint e = ExpectedFootprint(width, height, fov, rect);
        // Covered length along the rectangle's middle row and column (4 x 4
        // sub-samples quantise each edge to 1/4 px).
        const int mid_row = static_cast<int>((e.v0 + e.v1) / 2.0);
        const int mid_col = static_cast<int>((e.u0 + e.u1) / 2.0);
        double row_sum = 0.0, col_sum = 0.0;
        for (int x = 0; x < width; ++x) row_sum += img.at(x, mid_row, 0) / 255.0;
        for (int y = 0; y < height; ++y) col_sum += img.at(mid_col, y, 0) / 255.0;
        EXPECT_NEAR(row_sum, e.u1 - e.u0, 0.3) << what;
        EXPECT_NEAR(col_sum, e.v1 - e.v0, 0.3) << what;
        const Centroid c = CentroidOf(img);
        EXPECT_NEAR(c.u, (e.u0 + e.u1) / 2.0, 0.15) << what;
        EXPECT_NEAR(c.v, (e.v0 + e.v1) / 2.0, 0.15) << what;
      }
    }
  }
}

// height_px = 0 is the square image it always was, byte for byte; and the GPU
// and CPU averaging paths agree on a non-square image.
TEST(RendererTest, HeightDefaultsToSquareAndBothAveragingPathsAgreeOnNonSquare) {
  const SceneDescription scene = RectScene("non_square_paths", {{-0.3, 0.2, -0.25, 0.1, 1.5}});
  auto [gpu, cpu] = BothAveragingPaths(scene);
  const CameraPose pose = CameraPose::Planar(Eigen::Vector3d::Zero(), 0.2);
  CameraSpec square = Camera4();
  square.resolution_px = 40;
  CameraSpec explicit_square = square;
  explicit_square.height_px = 40;
  const Image a = cpu->Render(square, pose), b = cpu->Render(explicit_square, pose);
  ASSERT_EQ(a.height(), 40);
  ASSERT_EQ(a.size_bytes(), b.size_bytes());
  EXPECT_EQ(0, std::memcmp(a.data(), b.data(), a.size_bytes()));
  CameraSpec wide = Camera4();
  wide.resolution_px = 64;
  wide.height_px = 32;
  const Image g = gpu->Render(wide, pose), c = cpu->Render(wide, pose);
  ASSERT_EQ(g.width(), 64);
  ASSERT_EQ(g.height(), 32);
  ASSERT_EQ(g.size_bytes(), c.size_bytes());
  EXPECT_EQ(0, std::memcmp(g.data(), c.data(), g.size_bytes()));
  EXPECT_GT(CentroidOf(c).mass, 0.0);
}

TEST(RendererTest, MotionMovesTheImageTheDocumentedWay) {
  Renderer& r = SharedRenderer();
  const double dist = 2.0;
  r.LoadScene(RectScene("feature", {{-0.1, 0.1, -0.1, 0.1, dist}}));
  CameraSpec spec = Camera4();
  spec.resolution_px = 64;
  spec.fov_deg = 90.0;
  const double f = 64 / 2.0;  // px, tan(45 deg) = 1
  const Centroid c0 = CentroidOf(r.Render(spec, CameraPose::Planar({0, 0, 0}, 0)));
  // Bee up (+Z): the scene moves down (v grows) by f dz / d.
  const Centroid up = CentroidOf(r.Render(spec, CameraPose::Planar({0, 0, 0.2}, 0)));
  EXPECT_NEAR(up.v - c0.v, f * 0.2 / dist, 0.1);
  EXPECT_NEAR(up.u - c0.u, 0.0, 0.05);
  // Bee along +X: the scene moves left (u shrinks).
  const Centroid right = CentroidOf(r.Render(spec, CameraPose::Planar({0.3, 0, 0}, 0)));
  EXPECT_NEAR(right.u - c0.u, -f * 0.3 / dist, 0.1);
  EXPECT_NEAR(right.v - c0.v, 0.0, 0.05);
}

TEST(RendererTest, PsiRotatesAboutTheOpticalAxis) {
  Renderer& r = SharedRenderer();
  const Eigen::Vector3d feature(0.0, 2.0, 0.6);  // above the optical axis
  r.LoadScene(RectScene("offaxis", {{-0.08, 0.08, 0.52, 0.68, 2.0}}));
  CameraSpec spec = Camera4();
  spec.resolution_px = 96;
  spec.fov_deg = 90.0;
  for (double psi_deg : {0.0, 15.0, 30.0, -20.0}) {
    const CameraPose pose = CameraPose::Planar(Eigen::Vector3d::Zero(), psi_deg * kDeg);
    const Centroid c = CentroidOf(r.Render(spec, pose));
    const Eigen::Vector2d expected = Project(spec, pose, feature);
    EXPECT_NEAR(c.u, expected.x(), 0.2) << "psi " << psi_deg;
    EXPECT_NEAR(c.v, expected.y(), 0.2) << "psi " << psi_deg;
    // Image angle of the feature from "up", counter-clockwise as seen on screen.
    const double angle = std::atan2(-(c.u - 48.0), -(c.v - 48.0)) / kDeg;
    if (psi_deg == 0.0) {
      EXPECT_LT(c.v, 48.0);  // row 0 is the top: above the axis is the upper half
    }
    // x_b tilts towards +X, so world "up" appears turned by +psi (counter-clockwise).
    EXPECT_NEAR(angle, psi_deg, 0.5) << "psi " << psi_deg;
  }
}

TEST(RendererTest, SupersamplingIntegratesWhatPointSamplingAliases) {
  Renderer& r = SharedRenderer();
  // Vertical white stripes half a pixel wide, one per pixel, at distance 1 m with
  // fov 90 deg and 16 px: a pixel is 0.125 m. Stripe k covers
  // [k + 1/16, k + 9/16) of pixel k, so 2 of 4 sub-sample columns are white
  // (exactly 128 after rounding) but the pixel centre always is (255).
  // Multisampling at supersample 2 has its 4 coverage samples at x = 1/8, 3/8,
  // 5/8, 7/8 of the pixel (GL's standard pattern, the same columns); at
  // supersample 4 it renders 2 x 2 pixels of 2 x 2 samples each.
  const int res = 16;
  const double px = 2.0 / res;
  std::vector<Rect> stripes;
  for (int k = 0; k < res; ++k) {
    const double x0 = -1.0 + (k + 1.0 / 16.0) * px;
    stripes.push_back({x0, x0 + px / 2.0, -1.5, 1.5, 1.0});
  }
  r.LoadScene(RectScene("stripes", stripes));
  for (const auto& [integration, supersample] :
       std::vector<std::pair<PixelIntegration, int>>{{PixelIntegration::kSupersample, 4},
                                                     {PixelIntegration::kSupersample, 2},
                                                     {PixelIntegration::kMultisample, 2},
                                                     {PixelIntegration::kMultisample, 4}}) {
    CameraSpec spec = Camera4();
    spec.resolution_px = res;
    spec.fov_deg = 90.0;
    spec.integration = integration;
    spec.supersample = supersample;
    const Image integrated = r.Render(spec, CameraPose::Planar(Eigen::Vector3d::Zero(), 0.0));
    spec.supersample = 1;
    const Image point = r.Render(spec, CameraPose::Planar(Eigen::Vector3d::Zero(), 0.0));
    const bool msaa = integration == PixelIntegration::kMultisample;
    for (int y = 0; y < res; ++y) {
      for (int x = 0; x < res; ++x) {
        ASSERT_EQ(integrated.at(x, y, 0), 128)
            << x << "," << y << (msaa ? " multisample " : " supersample ") << supersample;
        ASSERT_EQ(point.at(x, y, 0), 255) << x << "," << y;
      }
    }
  }
}

/// A square of side `side_m` at distance `dist_m` on the optical axis (facing the
/// camera) textured with `texels` x `texels` vertical black/white stripes, one
/// texel wide, lit by ambient light only.
SceneDescription StripedSquareScene(double side_m, double dist_m, int texels) {
  const auto dir = TempDir();
  {
    std::ofstream ppm(dir / "stripes.ppm", std::ios::binary);
    ppm << "P6\n" << texels << " " << texels << "\n255\n";
    for (int y = 0; y < texels; ++y) {
      for (int x = 0; x < texels; ++x) {
        const char v = static_cast<char>(x % 2 == 0 ? 255 : 0);
        ppm.write(&v, 1).write(&v, 1).write(&v, 1);
      }
    }
    std::ofstream mtl(dir / "striped.mtl");
    mtl << "newmtl striped\nKd 1 1 1\nKa 0 0 0\nmap_Kd stripes.ppm\n";
    std::ofstream obj(dir / "striped.obj");
    const double h = side_m / 2;
    obj << "mtllib striped.mtl\nusemtl striped\n"
        << "v " << -h << " " << dist_m << " " << -h << "\nv " << h << " " << dist_m << " " << -h
        << "\nv " << h << " " << dist_m << " " << h << "\nv " << -h << " " << dist_m << " " << h
        << "\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nf 1/1 2/2 3/3\nf 1/1 3/3 4/4\n";
  }
  std::ofstream yaml(dir / "striped.yaml");
  yaml << "ambient: 1.0\nbackground_rgb: [0, 0, 0]\nmodels:\n  - file: striped.obj\n";
  yaml.close();
  return LoadSceneFile(dir / "striped.yaml");
}

/// A square 2 m wide, 2 m ahead (it fills the central half of a 90 deg view),
/// with a 1 x 1 texture of colour `texel` and material colour `kd`, lit by
/// ambient light only.
SceneDescription TintedSquareScene(const std::string& name, std::array<int, 3> texel,
                                   std::array<double, 3> kd) {
  const auto dir = TempDir();
  {
    std::ofstream ppm(dir / (name + ".ppm"), std::ios::binary);
    ppm << "P6\n1 1\n255\n";
    for (int c : texel) ppm.put(static_cast<char>(c));
    std::ofstream mtl(dir / (name + ".mtl"));
    mtl << "newmtl tinted\nKd " << kd[0] << " " << kd[1] << " " << kd[2] << "\nKa 0 0 0\nmap_Kd "
        << name << ".ppm\n";
    std::ofstream obj(dir / (name + ".obj"));
    obj << "mtllib " << name << ".mtl\nusemtl tinted\n"
        << "v -1 2 -1\nv 1 2 -1\nv 1 2 1\nv -1 2 1\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\n"
        << "f 1/1 2/2 3/3\nf 1/1 3/3 4/4\n";
  }
  std::ofstream yaml(dir / (name + ".yaml"));
  yaml << "ambient: 1.0\nbackground_rgb: [0, 0, 0]\nmodels:\n  - file: " << name << ".obj\n";
  yaml.close();
  return LoadSceneFile(dir / (name + ".yaml"));
}

// A textured model's colour is material colour x texture, whichever program the
// renderer picks for it (grey vertex colours take a one-float path, coloured
// ones the general one, untextured ones a path without a fetch).
TEST(RendererTest, TexturedColourIsMaterialTimesTexture) {
  struct Case {
    const char* name;
    std::array<int, 3> texel;
    std::array<double, 3> kd;
  };
  for (const Case& c : {Case{"tinted_colour", {200, 100, 50}, {1.0, 0.6, 0.2}},
                        Case{"tinted_grey", {200, 100, 50}, {0.5, 0.5, 0.5}}}) {
    Renderer& r = SharedRenderer();
    r.LoadScene(TintedSquareScene(c.name, c.texel, c.kd));
    CameraSpec spec = Camera4();
    spec.resolution_px = 32;
    spec.supersample = 2;
    const Image img = r.Render(spec, CameraPose::Planar({0.0, 0.0, 0.0}, 0.0));
    for (int ch = 0; ch < 3; ++ch) {
      const double expected =
          c.texel[static_cast<std::size_t>(ch)] * c.kd[static_cast<std::size_t>(ch)];
      EXPECT_NEAR(img.at(16, 16, ch), expected, 1.0) << c.name << " channel " << ch;
      EXPECT_EQ(img.at(1, 1, ch), 0) << c.name << " background";
    }
  }
  Renderer& r = SharedRenderer();
  r.LoadScene(RectScene("tinted_untextured", {{-1, 1, -1, 1, 2}}));
  CameraSpec spec = Camera4();
  spec.resolution_px = 32;
  const Image img = r.Render(spec, CameraPose::Planar({0.0, 0.0, 0.0}, 0.0));
  EXPECT_EQ(img.at(16, 16, 0), 255);
  EXPECT_EQ(img.at(16, 16, 1), 255);
}

double Sum(const Image& img) {
  double s = 0.0;
  for (int y = 0; y < img.height(); ++y) {
    for (int x = 0; x < img.width(); ++x) s += img.at(x, y, 0);
  }
  return s;
}

TEST(RendererTest, SubpixelMotionChangesIntegratedIntensitySmoothly) {
  // A square 8.5 px wide textured with one-texel black/white stripes (one texel
  // per pixel: the hardest case) moves sideways in steps of 1/16 px over two
  // pixels. Its exact integral is its area times the texture mean, whatever the
  // position. Integrating pixels err only at its two vertical edges: coverage is
  // quantised to the n sample columns of a pixel (1/(2n) px per edge, at a texel
  // value of up to twice the mean), and multisampling shades an edge pixel once
  // at its centre. Bound: 2/n columns of the square (n = 4: supersample 2,
  // multisample 2, supersample 4; n = 8: multisample 4, whose 2 x 2 rendered
  // pixels per output pixel have 4 distinct columns each), and no step between
  // neighbouring positions above 1/2 column. Point sampling jumps by almost a
  // whole column when an edge crosses a pixel centre (8 vs 9 columns covered).
  Renderer& r = SharedRenderer();
  const int res = 32, texels = 8;
  const double side_px = 8.5;
  const double dist = 1.0, px_m = 2.0 * dist / res;  // fov 90 deg
  r.LoadScene(StripedSquareScene(side_px * px_m, dist, texels));
  const double column = side_px * 127.5;  // one pixel column of the square at the mean
  auto sums_for = [&](PixelIntegration integration, int supersample) {
    CameraSpec spec = Camera4();
    spec.resolution_px = res;
    spec.fov_deg = 90.0;
    spec.integration = integration;
    spec.supersample = supersample;
    std::vector<double> sums;
    for (int step = 0; step <= 32; ++step) {
      const double shift_px = step / 16.0;
      sums.push_back(Sum(r.Render(spec, CameraPose::Planar({shift_px * px_m, 0, 0}, 0.0))) /
                     column);
    }
    return sums;
  };
  auto max_step = [](const std::vector<double>& v) {
    double m = 0.0;
    for (std::size_t i = 1; i < v.size(); ++i) m = std::max(m, std::abs(v[i] - v[i - 1]));
    return m;
  };
  struct Case {
    PixelIntegration integration;
    int supersample;
    int columns_per_pixel;
  };
  for (const Case& c :
       {Case{PixelIntegration::kMultisample, 2, 4}, Case{PixelIntegration::kMultisample, 4, 8},
        Case{PixelIntegration::kSupersample, 2, 4}, Case{PixelIntegration::kSupersample, 4, 4}}) {
    const bool msaa = c.integration == PixelIntegration::kMultisample;
    const std::vector<double> sums = sums_for(c.integration, c.supersample);
    for (std::size_t i = 0; i < sums.size(); ++i) {
      EXPECT_NEAR(sums[i], side_px, 2.0 / c.columns_per_pixel)
          << "step " << i << (msaa ? " multisample " : " supersample ") << c.supersample;
    }
    EXPECT_LT(max_step(sums), 0.5) << (msaa ? "multisample " : "supersample ") << c.supersample;
  }
  // The comparisons can fail: point sampling jumps.
  EXPECT_GT(max_step(sums_for(PixelIntegration::kSupersample, 1)), 0.75);
  EXPECT_GT(max_step(sums_for(PixelIntegration::kMultisample, 1)), 0.75);
}

class DefaultSceneTest : public ::testing::Test {
 protected:
  static SceneDescription Meadow() {
    return LoadSceneFile(DefaultScenePath(BEELOOP_TEST_DATA_ROOT));
  }
};

TEST_F(DefaultSceneTest, RendersAreDeterministic) {
  Renderer& r = SharedRenderer();
  r.LoadScene(Meadow());
  CameraSpec spec = Camera4();
  const CameraPose pose = CameraPose::Planar({0.1, 0.0, 0.5}, 3.0 * kDeg);
  const Image a = r.Render(spec, pose);
  (void)r.Render(spec, CameraPose::Planar({1.0, 0.0, 2.0}, 0.0));
  const Image b = r.Render(spec, pose);
  ASSERT_EQ(a.size_bytes(), b.size_bytes());
  EXPECT_EQ(0, std::memcmp(a.data(), b.data(), a.size_bytes()));
  CameraSpec msaa = spec;
  msaa.integration = PixelIntegration::kMultisample;
  msaa.supersample = 2;
  const Image m1 = r.Render(msaa, pose);
  (void)r.Render(spec, pose);
  const Image m2 = r.Render(msaa, pose);
  EXPECT_EQ(0, std::memcmp(m1.data(), m2.data(), m1.size_bytes()));
  // A different pose gives a different image (the comparison can fail).
  const Image c = r.Render(spec, CameraPose::Planar({0.12, 0.0, 0.5}, 3.0 * kDeg));
  EXPECT_NE(0, std::memcmp(a.data(), c.data(), a.size_bytes()));
}

int CountMismatchedBytes(const Image& a, const Image& b) {
  int n = 0;
  for (std::size_t i = 0; i < a.size_bytes(); ++i) n += a.data()[i] != b.data()[i];
  return n;
}

class SkyPoseTest : public DefaultSceneTest, public ::testing::WithParamInterface<double> {};

// The CPU-averaging path draws the sky only when the read-back shows an
// uncovered sample; the GPU-averaging path always draws it in line. Both must
// agree, with each other and with a box filter written here, at a pose where
// the default scene hides the sky (hover) and where it shows (high above the
// hill, where the upper half of the view is sky).
TEST_P(SkyPoseTest, GpuAndCpuAveragingAgreeWithAnIndependentBoxFilter) {
  const SceneDescription meadow = Meadow();
  const CameraPose pose = CameraPose::Planar({0.0, 0.0, GetParam()}, 0.0);
  auto [gpu, cpu] = BothAveragingPaths(meadow);
  CameraSpec spec = Camera4();
  spec.resolution_px = 32;
  spec.supersample = 4;
  const Image a = gpu->Render(spec, pose);
  const Image b = cpu->Render(spec, pose);
  EXPECT_EQ(0, std::memcmp(a.data(), b.data(), a.size_bytes()));
  // Point-sample the same frustum at 4x the resolution and average here.
  CameraSpec fine = spec;
  fine.resolution_px = 128;
  fine.supersample = 1;
  const Image big = cpu->Render(fine, pose);
  int mismatches = 0;
  for (int y = 0; y < 32; ++y) {
    for (int x = 0; x < 32; ++x) {
      for (int ch = 0; ch < 3; ++ch) {
        int sum = 0;
        for (int j = 0; j < 4; ++j) {
          for (int i = 0; i < 4; ++i) sum += big.at(4 * x + i, 4 * y + j, ch);
        }
        mismatches += (sum + 8) / 16 != a.at(x, y, ch);
      }
    }
  }
  EXPECT_EQ(mismatches, 0);
  // Whether the sky is in view here, checked against the same scene without it.
  SceneDescription no_sky = meadow;
  no_sky.sky_faces.reset();
  cpu->LoadScene(no_sky);
  const Image without = cpu->Render(spec, pose);
  if (GetParam() < 1.0) {
    EXPECT_EQ(CountMismatchedBytes(b, without), 0) << "the hover view should hide the sky";
  } else {
    EXPECT_GT(CountMismatchedBytes(b, without), 32 * 32 * 3 / 4) << "the sky should fill the top";
  }
}

INSTANTIATE_TEST_SUITE_P(HoverAndHigh, SkyPoseTest, ::testing::Values(0.5, 30.0));

TEST_F(DefaultSceneTest, GroundIsOneSidedSeenFromAbove) {
  // The ground's back faces are culled (llvmpipe then skips them): from above a
  // flat ground fills the lower half of the view, from below it is not drawn.
  SceneDescription flat = Meadow();
  flat.models.clear();
  flat.sky_faces.reset();
  flat.background_rgb = {1.0, 0.0, 1.0};
  flat.ground->height_scale_m = 0.0;
  flat.ground->base_m = 0.0;
  Renderer& r = SharedRenderer();
  r.LoadScene(flat);
  CameraSpec spec = Camera4();
  spec.resolution_px = 32;
  spec.supersample = 1;
  auto background_rows = [&](double z) {
    const Image img = r.Render(spec, CameraPose::Planar({0.0, 0.0, z}, 0.0));
    // Background pixels above the horizon and below it; the rows next to the
    // horizon can see past the ground's far edge (33 m away), so they are left out.
    std::array<int, 2> halves{0, 0};
    for (int y = 0; y < 32; ++y) {
      if (y >= 16 && y < 18) continue;
      for (int x = 0; x < 32; ++x) {
        halves[y < 16 ? 0 : 1] +=
            img.at(x, y, 0) == 255 && img.at(x, y, 1) == 0 && img.at(x, y, 2) == 255;
      }
    }
    return halves;
  };
  const auto above = background_rows(1.0);
  EXPECT_EQ(above[1], 0) << "from above, the ground fills the lower rows";
  EXPECT_GT(above[0], 15 * 32) << "and the sky-less upper half is background";
  const auto below = background_rows(-1.0);
  EXPECT_EQ(below[0] + below[1], 30 * 32) << "from below, nothing is drawn";
}

TEST_F(DefaultSceneTest, TerrainFillsTheViewAcrossTheFlightEnvelope) {
  // The sky is at infinity and carries no translational flow: the default scene
  // must show geometry at finite distance over most of the image.
  SceneDescription meadow = Meadow();
  meadow.sky_faces.reset();
  meadow.background_rgb = {1.0, 0.0, 1.0};
  Renderer& r = SharedRenderer();
  r.LoadScene(meadow);
  CameraSpec spec = Camera4();
  spec.resolution_px = 32;
  spec.supersample = 1;
  for (double fov : {70.0, 90.0, 110.0}) {
    spec.fov_deg = fov;
    for (const Eigen::Vector3d& p : {Eigen::Vector3d(0, 0, 0.5), Eigen::Vector3d(-4, 0, 0.1),
                                     Eigen::Vector3d(4, 0, 3.0), Eigen::Vector3d(0, 0, 3.0)}) {
      const Image img = r.Render(spec, CameraPose::Planar(p, 0.0));
      int background = 0;
      for (int y = 0; y < 32; ++y) {
        for (int x = 0; x < 32; ++x) {
          background += img.at(x, y, 0) == 255 && img.at(x, y, 1) == 0 && img.at(x, y, 2) == 255;
        }
      }
      EXPECT_LT(background, 32 * 32 / 10) << "fov " << fov << " at " << p.transpose();
    }
  }
}

TEST(RendererTest, BackendsCanBeForced) {
  RendererOptions o;
  o.backend = Backend::kSurfaceless;
  auto surfaceless = Renderer::Create(o);
  EXPECT_EQ(surfaceless->BackendName(), "surfaceless");
  o.backend = Backend::kDevice;
  std::unique_ptr<Renderer> device;
  try {
    device = Renderer::Create(o);
  } catch (const std::runtime_error& e) {
    EXPECT_THAT(e.what(), HasSubstr("device"));
    GTEST_SKIP() << "no EGL device here: " << e.what();
  }
  EXPECT_EQ(device->BackendName(), "device");
  if (device->GlRenderer() == surfaceless->GlRenderer()) {
    // Same driver through two platforms: same bytes.
    const SceneDescription meadow = LoadSceneFile(DefaultScenePath(BEELOOP_TEST_DATA_ROOT));
    surfaceless->LoadScene(meadow);
    device->LoadScene(meadow);
    CameraSpec spec = Camera4();
    spec.resolution_px = 32;
    const Image a = surfaceless->Render(spec, CameraPose::Planar({0, 0, 0.5}, 0));
    const Image b = device->Render(spec, CameraPose::Planar({0, 0, 0.5}, 0));
    EXPECT_EQ(0, std::memcmp(a.data(), b.data(), a.size_bytes()));
  }
}

TEST(RendererTest, RendersFromAnotherThreadAfterRelease) {
  auto r = Renderer::Create();
  r->LoadScene(RectScene("thread", {{-0.2, 0.2, -0.2, 0.2, 1.0}}));
  CameraSpec spec = Camera4();
  spec.resolution_px = 16;
  const Image here = r->Render(spec, CameraPose{});
  r->ReleaseContext();
  Image there;
  std::thread t([&] {
    there = r->Render(spec, CameraPose{});
    r->ReleaseContext();
  });
  t.join();
  ASSERT_EQ(there.size_bytes(), here.size_bytes());
  EXPECT_EQ(0, std::memcmp(here.data(), there.data(), here.size_bytes()));
  EXPECT_GT(here.at(8, 8, 0), 200);
}

TEST(RendererTest, BadArgumentsAreRejected) {
  Renderer& r = SharedRenderer();
  CameraSpec spec = Camera4();
  spec.resolution_px = 0;
  EXPECT_THAT([&] { (void)r.Render(spec, CameraPose{}); },
              ThrowsMessage<std::invalid_argument>(HasSubstr("resolution_px")));
  spec = CameraSpec{};
  spec.fov_deg = 180.0;
  EXPECT_THAT([&] { (void)r.Render(spec, CameraPose{}); },
              ThrowsMessage<std::invalid_argument>(HasSubstr("fov_deg in [1, 170]")));
  spec.fov_deg = 0.5;
  EXPECT_THAT([&] { (void)r.Render(spec, CameraPose{}); },
              ThrowsMessage<std::invalid_argument>(HasSubstr("fov_deg")));
  spec = CameraSpec{};
  spec.height_px = -1;
  EXPECT_THAT([&] { (void)r.Render(spec, CameraPose{}); },
              ThrowsMessage<std::invalid_argument>(HasSubstr("height_px")));
  spec.height_px = kMaxResolutionPx + 1;
  EXPECT_THAT([&] { (void)r.Render(spec, CameraPose{}); },
              ThrowsMessage<std::invalid_argument>(HasSubstr("height_px")));
  spec.height_px = kMaxResolutionPx;  // the taller side sets the framebuffer's limit
  spec.supersample = 4;
  EXPECT_THAT([&] { (void)r.Render(spec, CameraPose{}); },
              ThrowsMessage<std::invalid_argument>(HasSubstr("supersample")));
  spec = CameraSpec{};
  spec.supersample = beeloop::kMaxSupersample + 1;
  EXPECT_THAT([&] { (void)r.Render(spec, CameraPose{}); },
              ThrowsMessage<std::invalid_argument>(HasSubstr("supersample in [1, 8]")));
  CameraPose bad;
  bad.rotation_world_body = 2.0 * Eigen::Matrix3d::Identity();
  EXPECT_THAT([&] { (void)r.Render(CameraSpec{}, bad); },
              ThrowsMessage<std::invalid_argument>(HasSubstr("rotation")));
  SceneDescription missing;
  missing.models.push_back(
      {"/nonexistent/model.3ds", {}, Eigen::Matrix3d::Identity(), Eigen::Vector3d::Ones()});
  EXPECT_THAT([&] { r.LoadScene(missing); },
              ThrowsMessage<SceneError>(HasSubstr("/nonexistent/model.3ds")));
}

// What a sensor's schema accepts the renderer draws: the camera limits of
// core/types.hpp at both ends (170 deg was refused before, 1 deg never
// tried), and the defaults are the sensors' (beeloop::CameraSpec).
TEST(RendererTest, RendersAtTheCameraLimits) {
  Renderer& r = SharedRenderer();
  // 4 m square at 1 m: it fills a 1 deg view; at 170 deg (f = 8 / tan 85 deg
  // = 0.7 px) it spans the centre 2.8 px.
  r.LoadScene(RectScene("limits", {{-2.0, 2.0, -2.0, 2.0, 1.0}}));
  for (const double fov : {beeloop::kMinFovDeg, beeloop::kMaxFovDeg}) {
    CameraSpec spec;
    spec.resolution_px = 16;
    spec.fov_deg = fov;
    spec.supersample = beeloop::kMaxSupersample;
    const Image img = r.Render(spec, CameraPose::Planar(Eigen::Vector3d::Zero(), 0.0));
    ASSERT_EQ(img.width(), 16) << "fov " << fov;
    EXPECT_GT(img.at(8, 8, 0), 127) << "fov " << fov;
    EXPECT_EQ(img.at(0, 0, 0) > 127, fov == beeloop::kMinFovDeg) << "fov " << fov;
  }
  EXPECT_EQ(CameraSpec{}.supersample, beeloop::CameraSpec{}.supersample);
  EXPECT_EQ(CameraSpec{}.fov_deg, beeloop::CameraSpec{}.fov_deg);
}

TEST(RendererTest, HoverRotationMatchesFrames) {
  const CameraPose p = CameraPose::Planar(Eigen::Vector3d::Zero(), 0.0);
  EXPECT_TRUE(p.rotation_world_body.isApprox(CameraPose::HoverRotation()));
  const CameraPose tilted = CameraPose::Planar(Eigen::Vector3d::Zero(), 0.3);
  EXPECT_NEAR(tilted.rotation_world_body.determinant(), 1.0, 1e-12);
  EXPECT_NEAR(tilted.rotation_world_body(0, 0), std::sin(0.3), 1e-12);  // x_b.X = sin psi
}

}  // namespace
}  // namespace beeloop::environment
