// Hostile model and image files: each defect class (a crash in the parser, a
// header that claims more than the file holds, limits, non-finite vertices, an
// image that declares too many pixels) ends in a SceneError naming the file,
// while good models load exactly as they did.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <sys/stat.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <string>

#include "beeloop/environment/meadow_assets.hpp"
#include "beeloop/environment/model_loader.hpp"
#include "beeloop/environment/renderer.hpp"
#include "beeloop/environment/three_ds.hpp"
#include "beeloop/testing/temp_dir.hpp"

namespace beeloop::environment {
namespace {

using ::testing::AllOf;
using ::testing::HasSubstr;
using ::testing::ThrowsMessage;

const std::filesystem::path& TempDir() {
  static const testing::TempDir dir("model_hardening_test");
  return dir.path();
}

std::filesystem::path Write(const std::string& name, const std::string& bytes) {
  const auto path = TempDir() / name;
  std::ofstream(path, std::ios::binary) << bytes;
  return path;
}

std::string F32(float v) {
  std::string s(4, '\0');
  std::memcpy(s.data(), &v, 4);  // little-endian host (as the 3DS writer asserts)
  return s;
}

/// A binary little-endian PLY of the given vertices and triangles.
std::string BinaryPly(const std::vector<Eigen::Vector3f>& vertices,
                      const std::vector<std::array<int, 3>>& faces) {
  std::string s =
      "ply\nformat binary_little_endian 1.0\nelement vertex " + std::to_string(vertices.size()) +
      "\nproperty float x\nproperty float y\nproperty float z\nelement face " +
      std::to_string(faces.size()) + "\nproperty list uchar int vertex_indices\nend_header\n";
  for (const auto& v : vertices) s += F32(v.x()) + F32(v.y()) + F32(v.z());
  for (const auto& f : faces) {
    s += '\3';
    for (int i : f) s.append(reinterpret_cast<const char*>(&i), 4);
  }
  return s;
}

const std::vector<Eigen::Vector3f> kSquare = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}};
const std::vector<std::array<int, 3>> kSquareFaces = {{0, 1, 2}, {0, 2, 3}};

// Before: the PLY importer handed out-of-range indices to post-processing,
// which crashed the whole process (SIGSEGV). Now assimp's validation refuses
// them, and a crash anywhere in the parser would stay in the child process.
TEST(ModelHardeningTest, OutOfRangeFaceIndicesAreAnError) {
  const auto ply = Write("bad_index.ply", BinaryPly(kSquare, {{0, 1, 2}, {0, 1, 1000000}}));
  EXPECT_THAT([&] { (void)LoadModelMesh(ply); },
              ThrowsMessage<SceneError>(HasSubstr("bad_index.ply")));
  EXPECT_THAT([&] { (void)CountModelFile(ply); },
              ThrowsMessage<SceneError>(HasSubstr("bad_index.ply")));
  const auto obj = Write("bad_index.obj", "v 0 0 0\nv 1 0 0\nv 1 1 0\nf 1 2 3\nf 1 2 99\n");
  EXPECT_THAT([&] { (void)LoadModelMesh(obj); },
              ThrowsMessage<SceneError>(HasSubstr("bad_index.obj")));
  // The process is intact: a good model still loads afterwards.
  EXPECT_EQ(LoadModelMesh(Write("square.ply", BinaryPly(kSquare, kSquareFaces))).TriangleCount(),
            2u);
}

// Before: a 187-byte ASCII PLY that claims 10 million faces parsed for minutes
// with memory growing. The declared counts are checked against the caps and
// the file's length before parsing.
TEST(ModelHardeningTest, HeaderClaimingMoreThanTheFileHoldsIsRefused) {
  const std::string header =
      "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
      "property float z\nelement face 10000000\nproperty list uchar int vertex_indices\n"
      "end_header\n0 0 0\n1 0 0\n1 1 0\n3 0 1 2\n";
  ASSERT_EQ(header.size(), 187u);
  const auto ply = Write("claims_10m.ply", header);
  EXPECT_THAT(
      [&] { (void)LoadModelMesh(ply); },
      ThrowsMessage<SceneError>(AllOf(HasSubstr("claims_10m.ply"), HasSubstr("10000000 faces"),
                                      HasSubstr("at most 4000000"))));
  // Under the caps but still more than 187 bytes can hold.
  ModelLimits roomy;
  roomy.max_triangles = 20'000'000;
  EXPECT_THAT(
      [&] { (void)LoadModelMesh(ply, roomy); },
      ThrowsMessage<SceneError>(AllOf(HasSubstr("need at least"), HasSubstr("the file has 187"))));
  const auto off = Write("claims_10m.off", "OFF\n10000000 1 0\n0 0 0\n1 0 0\n1 1 0\n3 0 1 2\n");
  EXPECT_THAT([&] { (void)LoadModelMesh(off); },
              ThrowsMessage<SceneError>(
                  AllOf(HasSubstr("claims_10m.off"), HasSubstr("10000000 vertices"))));
}

// The limits themselves: file size, vertex and triangle counts after parsing,
// and the parse's memory (the child process is stopped, not the caller).
TEST(ModelHardeningTest, LimitsAreEnforcedWithTheLimitNamed) {
  const auto square = Write("limits.ply", BinaryPly(kSquare, kSquareFaces));
  ModelLimits small_file;
  small_file.max_file_bytes = 100;
  EXPECT_THAT([&] { (void)LoadModelMesh(square, small_file); },
              ThrowsMessage<SceneError>(
                  AllOf(HasSubstr("limits.ply"), HasSubstr("expected at most 100 bytes"))));
  ModelLimits three_vertices;
  three_vertices.max_vertices = 3;
  EXPECT_THAT([&] { (void)LoadModelMesh(square, three_vertices); },
              ThrowsMessage<SceneError>(HasSubstr("at most 3 vertices")));
  ModelLimits one_triangle;
  one_triangle.max_triangles = 1;
  EXPECT_THAT([&] { (void)CountModelFile(square, one_triangle); },
              ThrowsMessage<SceneError>(HasSubstr("1 faces")));

  // A genuine mesh of 200000 triangles in a parse allowed 1 MiB more memory.
  std::vector<Eigen::Vector3f> vertices;
  std::vector<std::array<int, 3>> faces;
  for (int i = 0; i < 100000; ++i) {
    const auto base = static_cast<int>(vertices.size());
    vertices.insert(vertices.end(), {{float(i), 0, 0}, {float(i), 1, 0}, {float(i) + 1, 0, 1}});
    faces.push_back({base, base + 1, base + 2});
    faces.push_back({base, base + 2, base + 1});
  }
  const auto big = Write("big.ply", BinaryPly(vertices, faces));
  EXPECT_EQ(LoadModelMesh(big).TriangleCount(), 200000u);  // fine with the default limits
  if (!kModelMemoryLimitEnforced) {
    GTEST_SKIP() << "the parse's memory limit is not enforced under AddressSanitizer";
  }
  ModelLimits tight_memory;
  tight_memory.max_parse_memory_bytes = 1 << 20;
  EXPECT_THAT([&] { (void)LoadModelMesh(big, tight_memory); },
              ThrowsMessage<SceneError>(AllOf(HasSubstr("big.ply"), HasSubstr("memory limit"))));
}

TEST(ModelHardeningTest, NonFiniteVerticesAreRejected) {
  for (float bad : {std::numeric_limits<float>::quiet_NaN(), std::numeric_limits<float>::infinity(),
                    -std::numeric_limits<float>::infinity()}) {
    std::vector<Eigen::Vector3f> v = kSquare;
    v[2].y() = bad;
    const auto ply = Write("non_finite.ply", BinaryPly(v, kSquareFaces));
    EXPECT_THAT([&] { (void)LoadModelMesh(ply); },
                ThrowsMessage<SceneError>(
                    AllOf(HasSubstr("non_finite.ply"), HasSubstr("expected finite vertices"))));
  }
}

TEST(ModelHardeningTest, NonRegularFilesReturnAtOnce) {
  const auto fifo = TempDir() / "model.ply";
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  EXPECT_THAT([&] { (void)LoadModelMesh(fifo); }, ThrowsMessage<SceneError>(HasSubstr("FIFO")));
  EXPECT_THAT([&] { (void)LoadModelMesh(TempDir()); },
              ThrowsMessage<SceneError>(HasSubstr("directory")));
}

// Good models come back as the analytic mesh they describe: positions bit
// for bit, the face normal, the default material's colour, the OBJ material's
// colour and texture.
TEST(ModelHardeningTest, GoodModelsLoadExactly) {
  const MeshData square = LoadModelMesh(Write("good.ply", BinaryPly(kSquare, kSquareFaces)));
  ASSERT_EQ(square.positions.size(), 4u);
  for (std::size_t i = 0; i < 4; ++i) EXPECT_EQ(square.positions[i], kSquare[i]) << i;
  EXPECT_EQ(square.indices, (std::vector<std::uint32_t>{0, 1, 2, 0, 2, 3}));
  for (const auto& n : square.normals) EXPECT_TRUE(n.isApprox(Eigen::Vector3f(0, 0, 1))) << n;
  // One material (assimp's default for PLY), untextured: w = 0 everywhere.
  for (const auto& c : square.colours) EXPECT_EQ(c, Eigen::Vector4f(1, 1, 1, 0)) << c.transpose();
  EXPECT_TRUE(square.texture_file.empty());

  Write("tile.mtl", "newmtl m\nKd 0.25 0.5 0.75\nmap_Kd tile.png\n");
  const MeshData tile = LoadModelMesh(
      Write("tile.obj",
            "mtllib tile.mtl\nv 0 0 0\nv 2 0 0\nv 2 3 0\nvt 0 0\nvt 1 0\nvt 1 1\nusemtl m\n"
            "f 1/1 2/2 3/3\n"));
  EXPECT_EQ(tile.texture_file, TempDir() / "tile.png");
  ASSERT_EQ(tile.positions.size(), 3u);
  EXPECT_EQ(tile.positions[2], Eigen::Vector3f(2, 3, 0));
  EXPECT_EQ(tile.uvs[2], Eigen::Vector2f(1, 0));  // v flipped: (0, 0) is the image's top-left
  for (const auto& c : tile.colours) EXPECT_EQ(c, Eigen::Vector4f(0.25f, 0.5f, 0.75f, 1.0f));

  // The 3DS flowers the meadow uses: every vertex the writer stored comes back.
  const ThreeDsModel flower = MakeFlowerModel(FlowerStyle{});
  const auto file = Write("flower.3ds", "");
  WriteThreeDsFile(flower, file);
  const MeshData mesh = LoadModelMesh(file);
  EXPECT_EQ(mesh.TriangleCount(), flower.FaceCount());
  for (const auto& o : flower.objects) {
    for (const auto& v : o.vertices) {
      bool found = false;
      for (const auto& p : mesh.positions) found = found || (p - v).norm() < 1e-6f;
      EXPECT_TRUE(found) << v.transpose();
    }
  }
}

/// A PNG whose IHDR declares width x height and whose data is a few bytes: the
/// shape of a decompression bomb (CRCs are not checked before decoding starts).
std::string BombPng(std::uint32_t width, std::uint32_t height) {
  const auto be32 = [](std::uint32_t v) {
    return std::string{static_cast<char>(v >> 24), static_cast<char>(v >> 16),
                       static_cast<char>(v >> 8), static_cast<char>(v)};
  };
  return std::string("\x89PNG\r\n\x1a\n", 8) + be32(13) + "IHDR" + be32(width) + be32(height) +
         std::string("\x08\x00\x00\x00\x00", 5) + be32(0) + be32(0) + "IEND" + be32(0xAE426082u);
}

// Images a scene names are refused from their header: a texture or height
// map over the pixel cap never reaches the decoder, and a mismatched sky face
// is found before any face is decoded.
TEST(ModelHardeningTest, SceneImagesAreCheckedBeforeDecoding) {
  std::unique_ptr<Renderer> renderer;
  try {
    renderer = Renderer::Create();
  } catch (const std::exception& e) {
    GTEST_SKIP() << "no OpenGL context: " << e.what();
  }
  const auto bomb = Write("bomb.png", BombPng(20000, 20000));
  SceneDescription ground;
  ground.ground = GroundSpec{};
  ground.ground->height_map_file = bomb;
  EXPECT_THAT(
      [&] { renderer->LoadScene(ground); },
      ThrowsMessage<SceneError>(AllOf(HasSubstr("height map"), HasSubstr("bomb.png"),
                                      HasSubstr("20000x20000"), HasSubstr("before decoding"))));
  const auto dir = std::filesystem::path(BEELOOP_TEST_DATA_ROOT) / "scenes/meadow";
  ground.ground->height_map_file = dir / "ground_height.png";
  ground.ground->texture_file = bomb;
  EXPECT_THAT(
      [&] { renderer->LoadScene(ground); },
      ThrowsMessage<SceneError>(AllOf(HasSubstr("ground texture"), HasSubstr("before decoding"))));
  SceneDescription sky;
  sky.sky_faces = SkySpec{};
  for (std::size_t k = 0; k < 6; ++k) sky.sky_faces->face_files[k] = dir / "sky_pos_x.png";
  sky.sky_faces->face_files[4] = Write("face.png", BombPng(16, 16));  // undecodable if decoded
  EXPECT_THAT([&] { renderer->LoadScene(sky); },
              ThrowsMessage<SceneError>(AllOf(HasSubstr("face 4"), HasSubstr("declares 16x16"))));
  // A model's bad file is a SceneError from LoadScene too.
  SceneDescription model;
  model.models.push_back({Write("scene_bad.ply", BinaryPly(kSquare, {{0, 1, 7}})),
                          {},
                          Eigen::Matrix3d::Identity(),
                          Eigen::Vector3d::Ones()});
  EXPECT_THAT([&] { renderer->LoadScene(model); },
              ThrowsMessage<SceneError>(HasSubstr("scene_bad.ply")));
}

}  // namespace
}  // namespace beeloop::environment
