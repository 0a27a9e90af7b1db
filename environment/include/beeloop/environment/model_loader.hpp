#pragma once
/// Model import through assimp (3DS, OBJ, glTF and the other formats it reads),
/// merged into one vertex/index buffer per file so the renderer issues one draw
/// call per placed object.

#include <Eigen/Core>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <vector>

namespace beeloop::environment {

/// Triangles of one model file in model coordinates, all meshes merged.
struct MeshData {
  std::vector<Eigen::Vector3f> positions;
  std::vector<Eigen::Vector3f> normals;
  /// Texture coordinates with (0, 0) at the top-left of the texture image.
  std::vector<Eigen::Vector2f> uvs;
  /// Material diffuse colour (0..1) and, in w, 1 where the texture applies, 0 elsewhere.
  std::vector<Eigen::Vector4f> colours;
  std::vector<std::uint32_t> indices;  ///< three per triangle
  /// The one diffuse texture the model uses (absolute path), empty if none.
  std::filesystem::path texture_file;

  [[nodiscard]] std::size_t TriangleCount() const { return indices.size() / 3; }
};

/// Imports `file` for rendering: triangulated, smooth normals, node transforms
/// applied. 3DS files keep their own Z-up axes (assimp's Y-up root rotation is
/// undone), so a 3DS model's +Z is world up; other formats come as assimp gives
/// them (rotate them in the scene file). Throws std::runtime_error with assimp's message when the
/// file cannot be read, and when meshes use more than one distinct texture.
[[nodiscard]] MeshData LoadModelMesh(const std::filesystem::path& file);

/// Counts as assimp imports a file with identical vertices joined and nothing
/// else changed: used to check that a written file reads back as written.
struct ModelCounts {
  std::size_t meshes = 0;
  std::size_t vertices = 0;
  std::size_t faces = 0;
};
[[nodiscard]] ModelCounts CountModelFile(const std::filesystem::path& file);

}  // namespace beeloop::environment
