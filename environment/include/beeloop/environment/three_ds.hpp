#pragma once
/// A minimal writer for binary Autodesk 3DS files (the format the paper imports
/// flowers in). It writes the chunks assimp's 3DS importer reads: MAIN3DS
/// (0x4D4D) > M3D_VERSION (0x0002), EDIT3DS (0x3D3D) > MESH_VERSION (0x3D3E),
/// MAT_ENTRY (0xAFFF: MAT_NAME 0xA000, MAT_AMBIENT 0xA010 / MAT_DIFFUSE 0xA020
/// with COLOR_24 0x0011), EDIT_OBJECT (0x4000) > OBJ_TRIMESH (0x4100) >
/// TRI_VERTEXL (0x4110), TRI_LOCAL (0x4160), TRI_FACEL1 (0x4120) >
/// TRI_MATERIAL (0x4130), TRI_SMOOTH (0x4150). All integers little-endian.

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

namespace beeloop::environment {

struct ThreeDsMaterial {
  std::string name;  ///< referenced by ThreeDsObject::material
  std::array<std::uint8_t, 3> diffuse_rgb{200, 200, 200};
};

/// One triangle mesh with a single material.
struct ThreeDsObject {
  std::string name;
  std::vector<Eigen::Vector3f> vertices;            ///< model units (metres here)
  std::vector<std::array<std::uint16_t, 3>> faces;  ///< counter-clockwise seen from outside
  std::string material;
};

struct ThreeDsModel {
  std::vector<ThreeDsMaterial> materials;
  std::vector<ThreeDsObject> objects;

  [[nodiscard]] std::size_t VertexCount() const;
  [[nodiscard]] std::size_t FaceCount() const;
};

/// The bytes of a 3DS file. Throws std::invalid_argument for more than 65535
/// vertices or faces in an object, an index out of range, or an unknown material.
[[nodiscard]] std::vector<std::uint8_t> EncodeThreeDs(const ThreeDsModel& model);
/// Writes EncodeThreeDs(model) to `file`; throws std::runtime_error on I/O failure.
void WriteThreeDsFile(const ThreeDsModel& model, const std::filesystem::path& file);

}  // namespace beeloop::environment
