#include "beeloop/environment/scene.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <numbers>

namespace beeloop::environment {
namespace {

using ::testing::AllOf;
using ::testing::HasSubstr;
using ::testing::ThrowsMessage;

SceneDescription Parse(const std::string& text) {
  return ParseScene(text, "/data/scenes", "t.yaml");
}

TEST(SceneTest, ParsesEverySection) {
  const SceneDescription s = Parse(R"(
background_rgb: [0.1, 0.2, 0.3]
ambient: 0.25
sun_direction: [0, 0, 2]
sky:
  generated: {zenith_rgb: [0, 0, 1]}
ground:
  height_map: h.png
  texture: ../tex/g.png
  size_m: [10, 20]
  center_m: [1, 2]
  height_scale_m: 3
  grid: [5, 7]
models:
  - file: flower.3ds
    position_m: [1, 2, 3]
    rpy_deg: [0, 0, 90]
    scale: 0.5
  - file: /abs/rock.obj
    axis_angle: {axis: [0, 0, 1], angle_deg: 90}
    scale: [1, 2, 3]
)");
  EXPECT_EQ(s.background_rgb, Eigen::Vector3d(0.1, 0.2, 0.3));
  EXPECT_EQ(s.ambient, 0.25);
  ASSERT_TRUE(s.generated_sky.has_value());
  EXPECT_EQ(s.generated_sky->zenith_rgb, Eigen::Vector3d(0, 0, 1));
  EXPECT_FALSE(s.sky_faces.has_value());
  ASSERT_TRUE(s.ground.has_value());
  EXPECT_EQ(s.ground->height_map_file, std::filesystem::path("/data/scenes/h.png"));
  EXPECT_EQ(s.ground->texture_file, std::filesystem::path("/data/tex/g.png"));
  EXPECT_EQ(s.ground->size_m, Eigen::Vector2d(10, 20));
  EXPECT_EQ(s.ground->grid[1], 7);
  ASSERT_EQ(s.models.size(), 2u);
  EXPECT_EQ(s.models[0].file, std::filesystem::path("/data/scenes/flower.3ds"));
  EXPECT_EQ(s.models[0].position_m, Eigen::Vector3d(1, 2, 3));
  EXPECT_EQ(s.models[0].scale, Eigen::Vector3d::Constant(0.5));
  EXPECT_EQ(s.models[1].file, std::filesystem::path("/abs/rock.obj"));
  // yaw 90 and a 90 degree turn about Z are the same rotation: X -> Y.
  EXPECT_TRUE(s.models[0].rotation.isApprox(s.models[1].rotation, 1e-12));
  EXPECT_TRUE(
      (s.models[0].rotation * Eigen::Vector3d::UnitX()).isApprox(Eigen::Vector3d::UnitY(), 1e-12));
}

TEST(SceneTest, RollPitchYawOrder) {
  // R = Rz(yaw) Ry(pitch) Rx(roll): roll first about X, then pitch, then yaw.
  const Eigen::Matrix3d r = RotationFromRollPitchYawDeg(90, 0, 90);
  EXPECT_TRUE((r * Eigen::Vector3d::UnitY()).isApprox(Eigen::Vector3d::UnitZ(), 1e-12));
  EXPECT_TRUE((r * Eigen::Vector3d::UnitX()).isApprox(Eigen::Vector3d::UnitY(), 1e-12));
}

// A scene file is YAML too: a self-referencing alias is refused before
// anything walks it (it used to recurse without end).
TEST(SceneTest, SelfReferencingAliasIsRefused) {
  EXPECT_THAT([] { (void)Parse("models: &m\n  - *m\n"); },
              ThrowsMessage<SceneError>(AllOf(HasSubstr("t.yaml"), HasSubstr("self-referencing"))));
}

// What yaml-cpp's Load drops without a word is refused with its line: a
// second document, a tag nothing reads; deep nesting says how deep and where.
TEST(SceneTest, SecondDocumentsUnknownTagsAndDeepNestingAreRefused) {
  EXPECT_THAT([] { (void)Parse("ambient: 0.5\n---\nambient: 0.7\n"); },
              ThrowsMessage<SceneError>(AllOf(HasSubstr("t.yaml:"), HasSubstr("document"))));
  EXPECT_THAT([] { (void)Parse("ambient: !bright 0.5\n"); },
              ThrowsMessage<SceneError>(AllOf(HasSubstr("t.yaml:1:"), HasSubstr("!bright"))));
  EXPECT_THAT(
      [] { (void)Parse("models: " + std::string(200, '[') + std::string(200, ']') + "\n"); },
      ThrowsMessage<SceneError>(AllOf(HasSubstr("t.yaml:1:"), HasSubstr("levels deep"))));
}

TEST(SceneTest, UnknownKeyNamesLineColumnAndKey) {
  EXPECT_THAT(
      [] { (void)Parse("ambient: 0.5\nground:\n  height_map: h.png\n  textur: t.png\n"); },
      ThrowsMessage<SceneError>(
          AllOf(HasSubstr("t.yaml:4:3"), HasSubstr("unknown key 'textur'"), HasSubstr("texture"))));
  EXPECT_THAT([] { (void)Parse("skybox: {}\n"); },
              ThrowsMessage<SceneError>(AllOf(HasSubstr("t.yaml:1:1"), HasSubstr("'skybox'"))));
}

TEST(SceneTest, WrongTypesNameExpectedAndFound) {
  EXPECT_THAT([] { (void)Parse("ambient: bright\n"); },
              ThrowsMessage<SceneError>(AllOf(HasSubstr("t.yaml:1:10"), HasSubstr("key 'ambient'"),
                                              HasSubstr("expected a number"),
                                              HasSubstr("found 'bright'"))));
  EXPECT_THAT(
      [] { (void)Parse("models:\n  - file: a.3ds\n    position_m: [1, 2]\n"); },
      ThrowsMessage<SceneError>(AllOf(HasSubstr("t.yaml:3:17"), HasSubstr("models[0].position_m"),
                                      HasSubstr("3 numbers"), HasSubstr("a sequence of 2"))));
  EXPECT_THAT([] { (void)Parse("ambient: 1.5\n"); },
              ThrowsMessage<SceneError>(HasSubstr("in [0, 1]")));
  EXPECT_THAT([] { (void)Parse("ground:\n  height_map: h.png\n  texture: t.png\n"); },
              ThrowsMessage<SceneError>(AllOf(HasSubstr("t.yaml:2:3"), HasSubstr("size_m"))));
  EXPECT_THAT([] { (void)Parse("models:\n  - position_m: [0, 0, 0]\n"); },
              ThrowsMessage<SceneError>(HasSubstr("missing required key 'file'")));
  EXPECT_THAT([] { (void)Parse("sky: {faces: {pos_x: a.png}}\n"); },
              ThrowsMessage<SceneError>(HasSubstr("missing required key 'neg_x'")));
  EXPECT_THAT([] { (void)Parse("ambient: [1\n"); }, ThrowsMessage<SceneError>(HasSubstr("syntax")));
}

TEST(SceneTest, DefaultSceneIsFoundAndValid) {
  const std::filesystem::path root = BEELOOP_TEST_DATA_ROOT;
  const std::filesystem::path p = DefaultScenePath(root);
  EXPECT_EQ(p, root / "scenes/meadow/meadow.yaml");
  const SceneDescription s = LoadSceneFile(p);
  EXPECT_TRUE(s.sky_faces.has_value());
  ASSERT_TRUE(s.ground.has_value());
  EXPECT_TRUE(std::filesystem::exists(s.ground->height_map_file));
  EXPECT_GE(s.models.size(), 8u);
  for (const auto& m : s.models) {
    EXPECT_TRUE(std::filesystem::exists(m.file)) << m.file;
    EXPECT_GE(m.position_m.y(), 0.5);
    EXPECT_LE(m.position_m.y(), 3.5);
  }
  EXPECT_THAT(
      [] { (void)DefaultScenePath("/nonexistent/share/beeloop"); },
      ThrowsMessage<SceneError>(HasSubstr("/nonexistent/share/beeloop/scenes/meadow/meadow.yaml")));
  EXPECT_THAT([] { (void)LoadSceneFile("/nonexistent.yaml"); },
              ThrowsMessage<SceneError>(HasSubstr("/nonexistent.yaml")));
}

}  // namespace
}  // namespace beeloop::environment
