#pragma once
/// Scene description: what the renderer draws, read from a strict YAML file.
///
/// World frame per docs/frames.md: X right (wind direction), Y away from the
/// camera at hover, Z up; metres. Every path in a SceneDescription is absolute
/// (LoadSceneFile resolves paths relative to the scene file).

#include <Eigen/Core>
#include <array>
#include <filesystem>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

namespace beeloop::environment {

/// A scene file that cannot be read or does not follow the schema. what() names
/// file:line:column, the key, what was expected and what was found.
class SceneError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Sky at infinity, drawn behind everything.
///
/// Face images follow one convention (also used by the asset generator): a face
/// is seen from the centre looking along its axis `f` with image up `w`, image
/// right `f x w`; `w` = +Z for the four side faces, +Y for the +Z and -Z faces.
struct SkySpec {
  /// Face images in the order +X, -X, +Y, -Y, +Z, -Z; all square and equal-sized.
  std::array<std::filesystem::path, 6> face_files;
};

/// The sky-face convention, shared by the renderer and the scene generators:
/// face k (order +X, -X, +Y, -Y, +Z, -Z) is seen from the centre looking along
/// SkyFaceAxis(k) with image up SkyFaceUp(k) (+Z for the four side faces, +Y
/// for +Z and -Z) and image right SkyFaceAxis(k) x SkyFaceUp(k).
[[nodiscard]] Eigen::Vector3d SkyFaceAxis(std::size_t k);
[[nodiscard]] Eigen::Vector3d SkyFaceUp(std::size_t k);
/// The unit direction through the centre of pixel (col, row) of a `size` x
/// `size` face k (row 0 at the top).
[[nodiscard]] Eigen::Vector3d SkyFaceDirection(std::size_t k, int col, int row, int size);

/// A procedurally generated sky (vertical gradient), used when no faces are given.
struct GeneratedSkySpec {
  Eigen::Vector3d zenith_rgb{0.35, 0.55, 0.90};   ///< linear 0..1
  Eigen::Vector3d horizon_rgb{0.80, 0.88, 0.97};  ///< linear 0..1
};

/// Ground from a grey height map, a texture draped on it.
///
/// Height map: image column grows along +X, row 0 is the +Y edge (a map seen from
/// above, north up). A pixel value p of maximum P (255 or 65535) gives
/// Z = base_m + height_scale_m * p / P.
struct GroundSpec {
  std::filesystem::path height_map_file;
  std::filesystem::path texture_file;
  Eigen::Vector2d size_m{40.0, 40.0};  ///< extent along X and Y
  Eigen::Vector2d center_m{0.0, 0.0};  ///< centre (X, Y)
  double height_scale_m = 1.0;
  double base_m = 0.0;
  std::array<int, 2> grid{33, 33};  ///< mesh vertices along X and Y (height map resampled)
  double texture_tile_m = 4.0;      ///< surface metres per texture repeat
};

/// One placed instance of a model file (3DS, OBJ, glTF... anything assimp reads).
struct ModelInstance {
  std::filesystem::path file;
  Eigen::Vector3d position_m = Eigen::Vector3d::Zero();
  /// Model-to-world rotation (from roll/pitch/yaw or axis-angle in the file).
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
  Eigen::Vector3d scale = Eigen::Vector3d::Ones();
};

/// Everything the renderer draws.
struct SceneDescription {
  std::filesystem::path source_file;  ///< empty when built in code
  /// Clear colour where nothing is drawn (linear 0..1); seen only without a sky.
  Eigen::Vector3d background_rgb = Eigen::Vector3d::Zero();
  std::optional<SkySpec> sky_faces;
  std::optional<GeneratedSkySpec> generated_sky;
  std::optional<GroundSpec> ground;
  std::vector<ModelInstance> models;
  /// Direction towards the sun (world); lighting is fixed in the world so that a
  /// moving camera sees constant brightness.
  Eigen::Vector3d sun_direction{0.3, -0.5, 0.8};
  double ambient = 0.5;  ///< 0..1; diffuse weight is 1 - ambient
};

/// Reads and validates a scene YAML file; throws SceneError.
[[nodiscard]] SceneDescription LoadSceneFile(const std::filesystem::path& file);
/// Same, from YAML text; relative paths resolve against `base_dir`, and
/// `display_name` is used in error messages.
[[nodiscard]] SceneDescription ParseScene(const std::string& yaml_text,
                                          const std::filesystem::path& base_dir,
                                          const std::string& display_name);

/// The default meadow scene below a data root, i.e.
/// `<data_root>/scenes/meadow/meadow.yaml`. `data_root` is `<build>/share/beeloop`
/// in the build tree and `<prefix>/share/beeloop` once installed. Throws
/// SceneError naming the path if the file does not exist.
[[nodiscard]] std::filesystem::path DefaultScenePath(const std::filesystem::path& data_root);

/// Euler angles in degrees to a rotation: R = Rz(yaw) Ry(pitch) Rx(roll).
[[nodiscard]] Eigen::Matrix3d RotationFromRollPitchYawDeg(double roll_deg, double pitch_deg,
                                                          double yaw_deg);

}  // namespace beeloop::environment
