#include "beeloop/environment/three_ds.hpp"

#include <bit>
#include <cstring>
#include <fstream>
#include <stdexcept>

namespace beeloop::environment {
namespace {

static_assert(std::endian::native == std::endian::little,
              "the 3DS writer stores integers and floats in native order, which must be "
              "little-endian as the format requires");

/// Appends chunks to a byte buffer; a chunk's length is patched when it closes.
class ChunkWriter {
 public:
  std::size_t Open(std::uint16_t id) {
    const std::size_t start = bytes_.size();
    U16(id);
    U32(0);
    return start;
  }
  void Close(std::size_t start) {
    const auto length = static_cast<std::uint32_t>(bytes_.size() - start);
    std::memcpy(bytes_.data() + start + 2, &length, 4);
  }
  void U16(std::uint16_t v) { Raw(&v, 2); }
  void U32(std::uint32_t v) { Raw(&v, 4); }
  void F32(float v) { Raw(&v, 4); }
  void U8(std::uint8_t v) { bytes_.push_back(v); }
  void CString(const std::string& s) {
    Raw(s.data(), s.size());
    U8(0);
  }
  std::vector<std::uint8_t> Take() { return std::move(bytes_); }

 private:
  void Raw(const void* p, std::size_t n) {
    const auto* b = static_cast<const std::uint8_t*>(p);
    bytes_.insert(bytes_.end(), b, b + n);
  }
  std::vector<std::uint8_t> bytes_;
};

void Colour24(ChunkWriter& w, std::uint16_t id, const std::array<std::uint8_t, 3>& rgb) {
  const std::size_t c = w.Open(id);
  const std::size_t col = w.Open(0x0011);  // COLOR_24
  for (std::uint8_t v : rgb) w.U8(v);
  w.Close(col);
  w.Close(c);
}

}  // namespace

std::size_t ThreeDsModel::VertexCount() const {
  std::size_t n = 0;
  for (const auto& o : objects) n += o.vertices.size();
  return n;
}

std::size_t ThreeDsModel::FaceCount() const {
  std::size_t n = 0;
  for (const auto& o : objects) n += o.faces.size();
  return n;
}

std::vector<std::uint8_t> EncodeThreeDs(const ThreeDsModel& model) {
  for (const auto& o : model.objects) {
    if (o.vertices.size() > 65535 || o.faces.size() > 65535) {
      throw std::invalid_argument(
          "3DS object '" + o.name + "': expected at most 65535 vertices and faces, found " +
          std::to_string(o.vertices.size()) + " and " + std::to_string(o.faces.size()));
    }
    for (const auto& f : o.faces) {
      for (std::uint16_t i : f) {
        if (i >= o.vertices.size()) {
          throw std::invalid_argument("3DS object '" + o.name + "': face index " +
                                      std::to_string(i) + " >= vertex count " +
                                      std::to_string(o.vertices.size()));
        }
      }
    }
    bool known = false;
    for (const auto& m : model.materials) known = known || m.name == o.material;
    if (!known) {
      throw std::invalid_argument("3DS object '" + o.name + "': unknown material '" + o.material +
                                  "'");
    }
  }

  ChunkWriter w;
  const std::size_t main = w.Open(0x4D4D);
  const std::size_t version = w.Open(0x0002);
  w.U32(3);
  w.Close(version);
  const std::size_t edit = w.Open(0x3D3D);
  const std::size_t mesh_version = w.Open(0x3D3E);
  w.U32(3);
  w.Close(mesh_version);
  for (const auto& m : model.materials) {
    const std::size_t mat = w.Open(0xAFFF);
    const std::size_t name = w.Open(0xA000);
    w.CString(m.name);
    w.Close(name);
    Colour24(w, 0xA010, m.diffuse_rgb);  // ambient = diffuse: the scene lights it evenly
    Colour24(w, 0xA020, m.diffuse_rgb);
    Colour24(w, 0xA030, {0, 0, 0});  // no specular highlight (it would move with the view)
    w.Close(mat);
  }
  for (const auto& o : model.objects) {
    const std::size_t obj = w.Open(0x4000);
    w.CString(o.name);
    const std::size_t tri = w.Open(0x4100);
    const std::size_t verts = w.Open(0x4110);
    w.U16(static_cast<std::uint16_t>(o.vertices.size()));
    for (const auto& v : o.vertices) {
      w.F32(v.x());
      w.F32(v.y());
      w.F32(v.z());
    }
    w.Close(verts);
    // Identity local frame: vertices are already in model coordinates.
    const std::size_t local = w.Open(0x4160);
    for (int r = 0; r < 4; ++r) {
      for (int c = 0; c < 3; ++c) w.F32(r == c ? 1.0f : 0.0f);
    }
    w.Close(local);
    const std::size_t faces = w.Open(0x4120);
    w.U16(static_cast<std::uint16_t>(o.faces.size()));
    for (const auto& f : o.faces) {
      w.U16(f[0]);
      w.U16(f[1]);
      w.U16(f[2]);
      w.U16(0x0007);  // edge visibility flags AB, BC, CA
    }
    const std::size_t mat = w.Open(0x4130);
    w.CString(o.material);
    w.U16(static_cast<std::uint16_t>(o.faces.size()));
    for (std::size_t i = 0; i < o.faces.size(); ++i) w.U16(static_cast<std::uint16_t>(i));
    w.Close(mat);
    const std::size_t smooth = w.Open(0x4150);
    for (std::size_t i = 0; i < o.faces.size(); ++i) w.U32(1);  // one smoothing group
    w.Close(smooth);
    w.Close(faces);
    w.Close(tri);
    w.Close(obj);
  }
  w.Close(edit);
  w.Close(main);
  return w.Take();
}

void WriteThreeDsFile(const ThreeDsModel& model, const std::filesystem::path& file) {
  const std::vector<std::uint8_t> bytes = EncodeThreeDs(model);
  std::ofstream out(file, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(bytes.data()),
            static_cast<std::streamsize>(bytes.size()));
  if (!out) throw std::runtime_error("cannot write 3DS file '" + file.string() + "'");
}

}  // namespace beeloop::environment
