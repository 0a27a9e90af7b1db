#pragma once
/// Model import through assimp (3DS, OBJ, glTF and the other formats it reads),
/// merged into one vertex/index buffer per file so the renderer issues one draw
/// call per placed object.

#include <Eigen/Core>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <vector>

#include "beeloop/environment/scene.hpp"

#if defined(__SANITIZE_ADDRESS__)
#define BEELOOP_MODEL_ASAN 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define BEELOOP_MODEL_ASAN 1
#endif
#endif

namespace beeloop::environment {

/// Whether ModelLimits::max_parse_memory_bytes is enforced (an RLIMIT_AS on
/// the parsing child): not under AddressSanitizer, whose allocator cannot
/// work under an address-space limit (see model_loader.cpp).
#if defined(BEELOOP_MODEL_ASAN)
inline constexpr bool kModelMemoryLimitEnforced = false;
#else
inline constexpr bool kModelMemoryLimitEnforced = true;
#endif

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

/// Caps on what one model file may cost (docs/environment.md, "Limits on assets").
/// A model file is untrusted input: assimp's importers trust the counts a header
/// declares (a 187-byte PLY that claims 10 million faces parses for minutes) and
/// crash on some malformed files, so the file is parsed in a child process under
/// these limits and only the finished mesh comes back.
inline constexpr std::uint64_t kMaxModelFileBytes = std::uint64_t{256} << 20;  ///< 256 MiB
inline constexpr std::uint64_t kMaxModelVertices = 4'000'000;
inline constexpr std::uint64_t kMaxModelTriangles = 4'000'000;
inline constexpr unsigned kMaxModelParseSeconds = 60;  ///< wall clock, and CPU time
/// Address space the parse may add to what the process already maps: 4 GiB.
inline constexpr std::uint64_t kMaxModelParseMemoryBytes = std::uint64_t{4} << 30;

struct ModelLimits {
  std::uint64_t max_file_bytes = kMaxModelFileBytes;
  std::uint64_t max_vertices = kMaxModelVertices;    ///< after vertices are joined
  std::uint64_t max_triangles = kMaxModelTriangles;  ///< after triangulation
  unsigned max_parse_seconds = kMaxModelParseSeconds;
  std::uint64_t max_parse_memory_bytes = kMaxModelParseMemoryBytes;
};

/// Imports `file` for rendering: triangulated, smooth normals, node transforms
/// applied. 3DS files keep their own Z-up axes (assimp's Y-up root rotation is
/// undone), so a 3DS model's +Z is world up; other formats come as assimp gives
/// them (rotate them in the scene file). Throws SceneError naming the file for
/// bad input: a file assimp cannot read or whose data structure it finds
/// invalid (face indices out of range...), a file or mesh over `limits`, a parse
/// that crashes or runs out of time or memory, a non-finite vertex position or
/// texture coordinate, more than one distinct texture, no triangles. Throws
/// std::runtime_error (not SceneError) when the machine fails (no process or pipe).
[[nodiscard]] MeshData LoadModelMesh(const std::filesystem::path& file,
                                     const ModelLimits& limits = {});

/// Counts as assimp imports a file with identical vertices joined and nothing
/// else changed: used to check that a written file reads back as written.
struct ModelCounts {
  std::size_t meshes = 0;
  std::size_t vertices = 0;
  std::size_t faces = 0;
};
/// Errors as LoadModelMesh.
[[nodiscard]] ModelCounts CountModelFile(const std::filesystem::path& file,
                                         const ModelLimits& limits = {});

}  // namespace beeloop::environment
