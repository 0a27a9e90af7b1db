#include "beeloop/environment/three_ds.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cstring>
#include <filesystem>

#include "beeloop/environment/meadow_assets.hpp"
#include "beeloop/environment/model_loader.hpp"
#include "beeloop/testing/temp_dir.hpp"

namespace beeloop::environment {
namespace {

using ::testing::HasSubstr;
using ::testing::ThrowsMessage;

/// The folder for the files these tests write, removed when the process ends.
const std::filesystem::path& TempDir() {
  static const testing::TempDir dir("three_ds_test");
  return dir.path();
}

TEST(ThreeDsTest, ChunkHeaderAndLength) {
  const std::vector<std::uint8_t> bytes = EncodeThreeDs(MakeFlowerModel(FlowerStyle{}));
  ASSERT_GT(bytes.size(), 6u);
  EXPECT_EQ(bytes[0], 0x4D);
  EXPECT_EQ(bytes[1], 0x4D);
  std::uint32_t length = 0;
  std::memcpy(&length, bytes.data() + 2, 4);
  EXPECT_EQ(length, bytes.size());
}

TEST(ThreeDsTest, AssimpReadsBackWhatWasWritten) {
  for (int petals : {3, 6, 12}) {
    FlowerStyle style;
    style.petal_count = petals;
    const ThreeDsModel model = MakeFlowerModel(style);
    const auto file = TempDir() / ("flower_" + std::to_string(petals) + ".3ds");
    WriteThreeDsFile(model, file);
    const ModelCounts counts = CountModelFile(file);
    EXPECT_EQ(counts.meshes, model.objects.size());
    EXPECT_EQ(counts.vertices, model.VertexCount());
    EXPECT_EQ(counts.faces, model.FaceCount());
  }
}

TEST(ThreeDsTest, GeneratedMeadowFlowerRoundTrips) {
  const auto file =
      std::filesystem::path(BEELOOP_TEST_DATA_ROOT) / "scenes/meadow/flower_yellow.3ds";
  const ThreeDsModel model = MakeFlowerModel(FlowerStyle{});
  const ModelCounts counts = CountModelFile(file);
  EXPECT_EQ(counts.vertices, model.VertexCount());
  EXPECT_EQ(counts.faces, model.FaceCount());

  // Positions keep the file's Z-up axes and values (float exact).
  const MeshData mesh = LoadModelMesh(file);
  EXPECT_EQ(mesh.TriangleCount(), model.FaceCount());
  Eigen::Vector3f lo_w = Eigen::Vector3f::Constant(1e9f), hi_w = -lo_w, lo_r = lo_w, hi_r = hi_w;
  for (const auto& o : model.objects) {
    for (const auto& v : o.vertices) {
      lo_w = lo_w.cwiseMin(v);
      hi_w = hi_w.cwiseMax(v);
    }
  }
  for (const auto& v : mesh.positions) {
    lo_r = lo_r.cwiseMin(v);
    hi_r = hi_r.cwiseMax(v);
  }
  EXPECT_TRUE(lo_r.isApprox(lo_w, 1e-6f)) << lo_r.transpose() << " vs " << lo_w.transpose();
  EXPECT_TRUE(hi_r.isApprox(hi_w, 1e-6f)) << hi_r.transpose() << " vs " << hi_w.transpose();
  EXPECT_GT(hi_r.z(), 1.0f);  // the head is up at +Z
  // Material colours come through: some vertex carries the petal colour.
  bool found_petal = false;
  for (const auto& c : mesh.colours) {
    found_petal = found_petal || (std::abs(c.x() - 235.0f / 255.0f) < 1e-3f &&
                                  std::abs(c.y() - 200.0f / 255.0f) < 1e-3f);
  }
  EXPECT_TRUE(found_petal);
}

TEST(ThreeDsTest, InvalidModelsAreRejected) {
  ThreeDsModel m;
  m.materials = {{"a", {1, 2, 3}}};
  m.objects = {{"o", {Eigen::Vector3f::Zero()}, {{0, 0, 1}}, "a"}};
  EXPECT_THAT([&] { (void)EncodeThreeDs(m); },
              ThrowsMessage<std::invalid_argument>(HasSubstr("face index 1 >= vertex count 1")));
  m.objects = {{"o", {Eigen::Vector3f::Zero()}, {{0, 0, 0}}, "b"}};
  EXPECT_THAT([&] { (void)EncodeThreeDs(m); },
              ThrowsMessage<std::invalid_argument>(HasSubstr("unknown material 'b'")));
  EXPECT_THAT([] { (void)LoadModelMesh("/nonexistent/x.3ds"); },
              ThrowsMessage<std::runtime_error>(HasSubstr("/nonexistent/x.3ds")));
}

}  // namespace
}  // namespace beeloop::environment
