#include "beeloop/environment/scene.hpp"

#include <yaml-cpp/yaml.h>

#include <Eigen/Geometry>
#include <cmath>
#include <fstream>
#include <initializer_list>
#include <numbers>
#include <sstream>

#include "beeloop/core/regular_file.hpp"
#include "beeloop/core/yaml_bounds.hpp"

namespace beeloop::environment {
namespace {

/// Reads YAML values with errors that point at file:line:column.
class Reader {
 public:
  Reader(std::string display_name, std::filesystem::path base_dir)
      : name_(std::move(display_name)), base_(std::move(base_dir)) {}

  [[nodiscard]] std::string Where(const YAML::Node& node) const {
    const YAML::Mark m = node.Mark();
    if (m.is_null()) return name_;
    // yaml-cpp marks are 0-based.
    return name_ + ":" + std::to_string(m.line + 1) + ":" + std::to_string(m.column + 1);
  }

  [[noreturn]] void Fail(const YAML::Node& node, const std::string& key,
                         const std::string& expected, const std::string& found) const {
    throw SceneError(Where(node) + ": key '" + key + "': expected " + expected + ", found " +
                     found);
  }

  static std::string Describe(const YAML::Node& node) {
    switch (node.Type()) {
      case YAML::NodeType::Null:
        return "null";
      case YAML::NodeType::Scalar:
        return "'" + node.Scalar() + "'";
      case YAML::NodeType::Sequence:
        return "a sequence of " + std::to_string(node.size());
      case YAML::NodeType::Map:
        return "a map";
      default:
        return "nothing";
    }
  }

  void RequireMap(const YAML::Node& node, const std::string& key) const {
    if (!node.IsMap()) Fail(node, key, "a map", Describe(node));
  }

  /// Rejects keys outside `allowed`.
  void CheckKeys(const YAML::Node& map, const std::string& context,
                 std::initializer_list<const char*> allowed) const {
    for (const auto& kv : map) {
      if (!kv.first.IsScalar()) {
        throw SceneError(Where(kv.first) + ": expected a plain key in " + context + ", found " +
                         Describe(kv.first));
      }
      const std::string k = kv.first.Scalar();
      bool ok = false;
      std::string list;
      for (const char* a : allowed) {
        ok = ok || k == a;
        list += (list.empty() ? "" : ", ") + std::string(a);
      }
      if (!ok) {
        throw SceneError(Where(kv.first) + ": unknown key '" + k + "' in " + context +
                         "; expected one of: " + list);
      }
    }
  }

  [[nodiscard]] double Double(const YAML::Node& node, const std::string& key) const {
    if (!node.IsScalar()) Fail(node, key, "a number", Describe(node));
    try {
      const double v = node.as<double>();
      if (!std::isfinite(v)) Fail(node, key, "a finite number", Describe(node));
      return v;
    } catch (const YAML::BadConversion&) {
      Fail(node, key, "a number", Describe(node));
    }
  }

  [[nodiscard]] int Int(const YAML::Node& node, const std::string& key) const {
    if (!node.IsScalar()) Fail(node, key, "an integer", Describe(node));
    try {
      return node.as<int>();
    } catch (const YAML::BadConversion&) {
      Fail(node, key, "an integer", Describe(node));
    }
  }

  [[nodiscard]] std::string String(const YAML::Node& node, const std::string& key) const {
    if (!node.IsScalar()) Fail(node, key, "a string", Describe(node));
    return node.Scalar();
  }

  [[nodiscard]] std::filesystem::path Path(const YAML::Node& node, const std::string& key) const {
    const std::filesystem::path p(String(node, key));
    return (p.is_absolute() ? p : base_ / p).lexically_normal();
  }

  template <int N>
  [[nodiscard]] Eigen::Matrix<double, N, 1> Vector(const YAML::Node& node,
                                                   const std::string& key) const {
    const std::string expected = "a sequence of " + std::to_string(N) + " numbers";
    if (!node.IsSequence() || node.size() != static_cast<std::size_t>(N)) {
      Fail(node, key, expected, Describe(node));
    }
    Eigen::Matrix<double, N, 1> v;
    for (int i = 0; i < N; ++i) v[i] = Double(node[static_cast<std::size_t>(i)], key);
    return v;
  }

  [[nodiscard]] double Positive(const YAML::Node& node, const std::string& key) const {
    const double v = Double(node, key);
    if (!(v > 0.0)) Fail(node, key, "a number > 0", Describe(node));
    return v;
  }

  [[nodiscard]] Eigen::Vector3d Colour(const YAML::Node& node, const std::string& key) const {
    const Eigen::Vector3d c = Vector<3>(node, key);
    if (c.minCoeff() < 0.0 || c.maxCoeff() > 1.0) {
      Fail(node, key, "three numbers in [0, 1]", Describe(node));
    }
    return c;
  }

  [[nodiscard]] const std::string& name() const { return name_; }

 private:
  std::string name_;
  std::filesystem::path base_;
};

SkySpec ParseFaces(const Reader& r, const YAML::Node& node) {
  r.RequireMap(node, "sky.faces");
  r.CheckKeys(node, "sky.faces", {"pos_x", "neg_x", "pos_y", "neg_y", "pos_z", "neg_z"});
  static constexpr std::array<const char*, 6> kNames{"pos_x", "neg_x", "pos_y",
                                                     "neg_y", "pos_z", "neg_z"};
  SkySpec sky;
  for (std::size_t i = 0; i < kNames.size(); ++i) {
    const YAML::Node f = node[kNames[i]];
    if (!f) {
      throw SceneError(r.Where(node) + ": key 'sky.faces': missing required key '" +
                       std::string(kNames[i]) + "'");
    }
    sky.face_files[i] = r.Path(f, std::string("sky.faces.") + kNames[i]);
  }
  return sky;
}

void ParseSky(const Reader& r, const YAML::Node& node, SceneDescription& scene) {
  r.RequireMap(node, "sky");
  r.CheckKeys(node, "sky", {"faces", "generated"});
  if (node["faces"] && node["generated"]) {
    r.Fail(node, "sky", "either 'faces' or 'generated'", "both");
  }
  if (node["faces"]) {
    scene.sky_faces = ParseFaces(r, node["faces"]);
  } else if (node["generated"]) {
    const YAML::Node g = node["generated"];
    GeneratedSkySpec spec;
    if (!g.IsNull()) {
      r.RequireMap(g, "sky.generated");
      r.CheckKeys(g, "sky.generated", {"zenith_rgb", "horizon_rgb"});
      if (g["zenith_rgb"]) spec.zenith_rgb = r.Colour(g["zenith_rgb"], "sky.generated.zenith_rgb");
      if (g["horizon_rgb"]) {
        spec.horizon_rgb = r.Colour(g["horizon_rgb"], "sky.generated.horizon_rgb");
      }
    }
    scene.generated_sky = spec;
  } else {
    r.Fail(node, "sky", "'faces' or 'generated'", "neither");
  }
}

GroundSpec ParseGround(const Reader& r, const YAML::Node& node) {
  r.RequireMap(node, "ground");
  r.CheckKeys(node, "ground",
              {"height_map", "texture", "size_m", "center_m", "height_scale_m", "base_m", "grid",
               "texture_tile_m"});
  GroundSpec g;
  for (const char* required : {"height_map", "texture", "size_m"}) {
    if (!node[required]) {
      throw SceneError(r.Where(node) + ": key 'ground': missing required key '" +
                       std::string(required) + "'");
    }
  }
  g.height_map_file = r.Path(node["height_map"], "ground.height_map");
  g.texture_file = r.Path(node["texture"], "ground.texture");
  g.size_m = r.Vector<2>(node["size_m"], "ground.size_m");
  if (g.size_m.minCoeff() <= 0.0) {
    r.Fail(node["size_m"], "ground.size_m", "two numbers > 0", Reader::Describe(node["size_m"]));
  }
  if (node["center_m"]) g.center_m = r.Vector<2>(node["center_m"], "ground.center_m");
  if (node["height_scale_m"]) {
    g.height_scale_m = r.Double(node["height_scale_m"], "ground.height_scale_m");
  }
  if (node["base_m"]) g.base_m = r.Double(node["base_m"], "ground.base_m");
  if (node["texture_tile_m"]) {
    g.texture_tile_m = r.Positive(node["texture_tile_m"], "ground.texture_tile_m");
  }
  if (const YAML::Node grid = node["grid"]) {
    if (!grid.IsSequence() || grid.size() != 2) {
      r.Fail(grid, "ground.grid", "a sequence of 2 integers", Reader::Describe(grid));
    }
    for (std::size_t i = 0; i < 2; ++i) {
      g.grid[i] = r.Int(grid[i], "ground.grid");
      if (g.grid[i] < 2 || g.grid[i] > 1024) {
        r.Fail(grid[i], "ground.grid", "integers in [2, 1024]", Reader::Describe(grid[i]));
      }
    }
  }
  return g;
}

ModelInstance ParseModel(const Reader& r, const YAML::Node& node, std::size_t index) {
  const std::string ctx = "models[" + std::to_string(index) + "]";
  r.RequireMap(node, ctx);
  r.CheckKeys(node, ctx, {"file", "position_m", "rpy_deg", "axis_angle", "scale"});
  if (!node["file"]) {
    throw SceneError(r.Where(node) + ": key '" + ctx + "': missing required key 'file'");
  }
  ModelInstance m;
  m.file = r.Path(node["file"], ctx + ".file");
  if (node["position_m"]) m.position_m = r.Vector<3>(node["position_m"], ctx + ".position_m");
  if (node["rpy_deg"] && node["axis_angle"]) {
    r.Fail(node, ctx, "either 'rpy_deg' or 'axis_angle'", "both");
  }
  if (node["rpy_deg"]) {
    const Eigen::Vector3d rpy = r.Vector<3>(node["rpy_deg"], ctx + ".rpy_deg");
    m.rotation = RotationFromRollPitchYawDeg(rpy[0], rpy[1], rpy[2]);
  }
  if (const YAML::Node aa = node["axis_angle"]) {
    const std::string key = ctx + ".axis_angle";
    r.RequireMap(aa, key);
    r.CheckKeys(aa, key, {"axis", "angle_deg"});
    if (!aa["axis"] || !aa["angle_deg"]) r.Fail(aa, key, "keys 'axis' and 'angle_deg'", "a map");
    const Eigen::Vector3d axis = r.Vector<3>(aa["axis"], key + ".axis");
    if (axis.norm() == 0.0) r.Fail(aa["axis"], key + ".axis", "a non-zero vector", "zero");
    const double angle = r.Double(aa["angle_deg"], key + ".angle_deg") * std::numbers::pi / 180.0;
    m.rotation = Eigen::AngleAxisd(angle, axis.normalized()).toRotationMatrix();
  }
  if (const YAML::Node s = node["scale"]) {
    if (s.IsSequence()) {
      m.scale = r.Vector<3>(s, ctx + ".scale");
    } else {
      m.scale = Eigen::Vector3d::Constant(r.Double(s, ctx + ".scale"));
    }
    if (m.scale.minCoeff() <= 0.0) r.Fail(s, ctx + ".scale", "scale factors > 0", r.Describe(s));
  }
  return m;
}

}  // namespace

Eigen::Matrix3d RotationFromRollPitchYawDeg(double roll_deg, double pitch_deg, double yaw_deg) {
  constexpr double k = std::numbers::pi / 180.0;
  return (Eigen::AngleAxisd(yaw_deg * k, Eigen::Vector3d::UnitZ()) *
          Eigen::AngleAxisd(pitch_deg * k, Eigen::Vector3d::UnitY()) *
          Eigen::AngleAxisd(roll_deg * k, Eigen::Vector3d::UnitX()))
      .toRotationMatrix();
}

SceneDescription ParseScene(const std::string& yaml_text, const std::filesystem::path& base_dir,
                            const std::string& display_name) {
  const Reader r(display_name, base_dir);
  YAML::Node root;
  // The same rules as configuration files: one document, known tags only,
  // bounded nesting and aliases, each refusal with its line and column.
  if (const auto problem = beeloop::ParseOneYamlDocument(yaml_text, &root)) {
    const YAML::Mark& m = problem->mark;
    throw SceneError(m.is_null() ? display_name + ": " + problem->what
                                 : display_name + ":" + std::to_string(m.line + 1) + ":" +
                                       std::to_string(m.column + 1) + ": " + problem->what);
  }
  SceneDescription scene;
  if (!root.IsMap()) {
    throw SceneError(display_name + ": expected a map at the top level, found " +
                     Reader::Describe(root));
  }
  r.CheckKeys(root, "the scene",
              {"background_rgb", "sun_direction", "ambient", "sky", "ground", "models"});
  if (root["background_rgb"])
    scene.background_rgb = r.Colour(root["background_rgb"], "background_rgb");
  if (root["sun_direction"]) {
    scene.sun_direction = r.Vector<3>(root["sun_direction"], "sun_direction");
    if (scene.sun_direction.norm() == 0.0) {
      r.Fail(root["sun_direction"], "sun_direction", "a non-zero vector", "zero");
    }
  }
  if (root["ambient"]) {
    scene.ambient = r.Double(root["ambient"], "ambient");
    if (scene.ambient < 0.0 || scene.ambient > 1.0) {
      r.Fail(root["ambient"], "ambient", "a number in [0, 1]", Reader::Describe(root["ambient"]));
    }
  }
  if (root["sky"]) ParseSky(r, root["sky"], scene);
  if (root["ground"]) scene.ground = ParseGround(r, root["ground"]);
  if (const YAML::Node models = root["models"]) {
    if (!models.IsSequence()) r.Fail(models, "models", "a sequence", Reader::Describe(models));
    for (std::size_t i = 0; i < models.size(); ++i) {
      scene.models.push_back(ParseModel(r, models[i], i));
    }
  }
  return scene;
}

SceneDescription LoadSceneFile(const std::filesystem::path& file) {
  if (const auto why = beeloop::NotARegularFile(file)) {
    throw SceneError("scene file '" + file.string() + "': " + *why);
  }
  std::ifstream in(file, std::ios::binary);
  if (!in) throw SceneError("scene file '" + file.string() + "' cannot be opened");
  std::ostringstream text;
  text << in.rdbuf();
  SceneDescription scene = ParseScene(text.str(), file.parent_path(), file.string());
  scene.source_file = file;
  return scene;
}

std::filesystem::path DefaultScenePath(const std::filesystem::path& data_root) {
  const std::filesystem::path p = data_root / "scenes" / "meadow" / "meadow.yaml";
  if (!std::filesystem::exists(p)) {
    throw SceneError("default scene not found: expected '" + p.string() + "' (data root '" +
                     data_root.string() +
                     "'; the build writes it to <build>/share/beeloop, install to "
                     "<prefix>/share/beeloop)");
  }
  return p;
}

Eigen::Vector3d SkyFaceAxis(std::size_t k) {
  Eigen::Vector3d f = Eigen::Vector3d::Zero();
  f[static_cast<int>(k / 2)] = (k % 2 == 0) ? 1.0 : -1.0;
  return f;
}

Eigen::Vector3d SkyFaceUp(std::size_t k) {
  return k < 4 ? Eigen::Vector3d::UnitZ() : Eigen::Vector3d::UnitY();
}

Eigen::Vector3d SkyFaceDirection(std::size_t k, int col, int row, int size) {
  const Eigen::Vector3d f = SkyFaceAxis(k), w = SkyFaceUp(k), right = f.cross(w);
  const double a = 2.0 * (col + 0.5) / size - 1.0, b = 1.0 - 2.0 * (row + 0.5) / size;
  return (f + a * right + b * w).normalized();
}

}  // namespace beeloop::environment
