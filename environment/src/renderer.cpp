#include "beeloop/environment/renderer.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdlib>
#include <map>
#include <numbers>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#define GL_GLEXT_PROTOTYPES 1
#include <GL/glcorearb.h>

#include <Eigen/Geometry>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "beeloop/core/image_header.hpp"
#include "beeloop/environment/model_loader.hpp"
#include "egl_context.hpp"
#include "image_io.hpp"

namespace beeloop::environment {
namespace {

// Lighting is per vertex and fixed in the world (no specular term), so brightness
// does not change as the camera moves: optical flow assumes brightness constancy.
// Per-vertex (not per-fragment) lighting and a single texture lookup keep the
// fragment shader to one bilinear fetch, which is what llvmpipe pays for.
// The scene is static, so LoadScene bakes the lighting into the vertex colours
// and transforms every vertex to world coordinates once: a frame sets one matrix,
// the vertex shader does one multiply and the fragment shader one bilinear fetch
// (what llvmpipe pays for).
constexpr const char* kMeshVs = R"(#version 330 core
layout(location = 0) in vec3 a_pos;
layout(location = 1) in vec2 a_uv;
layout(location = 2) in vec4 a_colour;
uniform mat4 u_vp;
out vec2 v_uv;
out vec4 v_colour;
void main() {
  gl_Position = u_vp * vec4(a_pos, 1.0);
  v_colour = a_colour;
  v_uv = a_uv;
}
)";

constexpr const char* kMeshFs = R"(#version 330 core
in vec2 v_uv;
in vec4 v_colour;
uniform sampler2D u_texture;
out vec4 o_colour;
void main() {
  vec3 t = texture(u_texture, v_uv).rgb;
  o_colour = vec4(clamp(v_colour.rgb * mix(vec3(1.0), t, v_colour.a), 0.0, 1.0), 1.0);
}
)";

// Two special cases of kMeshVs/kMeshFs, chosen per batch at load time, that
// give the same bytes with less work per fragment on llvmpipe:
// - untextured batches (the default flowers) skip the texture fetch, which is
//   about two thirds of a fragment's cost (colour x white texture = colour);
// - textured batches whose vertex colours are all grey with texture weight 1
//   (the ground: tint x light) interpolate one float instead of four (-4 %).
constexpr const char* kColourVs = R"(#version 330 core
layout(location = 0) in vec3 a_pos;
layout(location = 2) in vec4 a_colour;
uniform mat4 u_vp;
out vec4 v_colour;
void main() {
  gl_Position = u_vp * vec4(a_pos, 1.0);
  v_colour = a_colour;
}
)";

constexpr const char* kColourFs = R"(#version 330 core
in vec4 v_colour;
out vec4 o_colour;
void main() { o_colour = vec4(clamp(v_colour.rgb, 0.0, 1.0), 1.0); }
)";

constexpr const char* kGreyVs = R"(#version 330 core
layout(location = 0) in vec3 a_pos;
layout(location = 1) in vec2 a_uv;
layout(location = 2) in vec4 a_colour;
uniform mat4 u_vp;
out vec2 v_uv;
out float v_grey;
void main() {
  gl_Position = u_vp * vec4(a_pos, 1.0);
  v_grey = a_colour.r;
  v_uv = a_uv;
}
)";

constexpr const char* kGreyFs = R"(#version 330 core
in vec2 v_uv;
in float v_grey;
uniform sampler2D u_texture;
out vec4 o_colour;
void main() {
  vec3 t = texture(u_texture, v_uv).rgb;
  o_colour = vec4(clamp(vec3(v_grey) * t, 0.0, 1.0), 1.0);
}
)";

// One triangle covering the viewport; gl_VertexID gives its corners.
constexpr const char* kFullscreenVs = R"(#version 330 core
out vec2 v_ndc;
void main() {
  vec2 p = vec2((gl_VertexID == 1) ? 3.0 : -1.0, (gl_VertexID == 2) ? 3.0 : -1.0);
  v_ndc = p;
  gl_Position = vec4(p, 1.0, 1.0);
}
)";

// The sky is a cube around the camera (rotation only, so it stays at infinity)
// drawn at depth 1. Interpolated face coordinates are cheap for llvmpipe; a
// per-fragment direction-to-face lookup measured about ten times slower.
constexpr const char* kSkyVs = R"(#version 330 core
layout(location = 0) in vec3 a_pos;
layout(location = 1) in vec3 a_uv_layer;
uniform mat4 u_rot_proj;
out vec3 v_uv_layer;
void main() {
  vec4 p = u_rot_proj * vec4(a_pos, 1.0);
  gl_Position = p.xyww;
  v_uv_layer = a_uv_layer;
}
)";

constexpr const char* kSkyFs = R"(#version 330 core
in vec3 v_uv_layer;
uniform sampler2DArray u_sky;
out vec4 o_colour;
void main() { o_colour = vec4(texture(u_sky, v_uv_layer).rgb, 1.0); }
)";

// Exact integer box filter: sum the 8-bit values, divide with rounding half up.
constexpr const char* kDownsampleFs = R"(#version 330 core
uniform sampler2D u_source;
uniform int u_factor;
out vec4 o_colour;
void main() {
  ivec2 base = ivec2(gl_FragCoord.xy) * u_factor;
  uvec3 sum = uvec3(0u);
  for (int j = 0; j < u_factor; ++j) {
    for (int i = 0; i < u_factor; ++i) {
      sum += uvec3(texelFetch(u_source, base + ivec2(i, j), 0).rgb * 255.0 + 0.5);
    }
  }
  uint n = uint(u_factor * u_factor);
  o_colour = vec4(vec3((sum + n / 2u) / n) / 255.0, 1.0);
}
)";

std::string GlString(GLenum name) {
  const auto* s = reinterpret_cast<const char*>(glGetString(name));
  return s == nullptr ? std::string("unknown") : std::string(s);
}

void CheckGl(const char* what) {
  const GLenum e = glGetError();
  if (e != GL_NO_ERROR) {
    throw std::runtime_error(std::string("Renderer: OpenGL error 0x") + [](GLenum v) {
      char b[16];
      std::snprintf(b, sizeof b, "%04X", v);
      return std::string(b);
    }(e) + " in " + what);
  }
}

GLuint CompileShader(GLenum type, const char* source, const char* name) {
  const GLuint s = glCreateShader(type);
  glShaderSource(s, 1, &source, nullptr);
  glCompileShader(s);
  GLint ok = 0;
  glGetShaderiv(s, GL_COMPILE_STATUS, &ok);
  if (ok != GL_TRUE) {
    char log[2048] = {};
    glGetShaderInfoLog(s, sizeof log, nullptr, log);
    glDeleteShader(s);
    throw std::runtime_error(std::string("Renderer: shader '") + name +
                             "' does not compile: " + log);
  }
  return s;
}

GLuint LinkProgram(const char* vs, const char* fs, const char* name) {
  const GLuint v = CompileShader(GL_VERTEX_SHADER, vs, name);
  const GLuint f = CompileShader(GL_FRAGMENT_SHADER, fs, name);
  const GLuint p = glCreateProgram();
  glAttachShader(p, v);
  glAttachShader(p, f);
  glLinkProgram(p);
  glDeleteShader(v);
  glDeleteShader(f);
  GLint ok = 0;
  glGetProgramiv(p, GL_LINK_STATUS, &ok);
  if (ok != GL_TRUE) {
    char log[2048] = {};
    glGetProgramInfoLog(p, sizeof log, nullptr, log);
    glDeleteProgram(p);
    throw std::runtime_error(std::string("Renderer: program '") + name + "' does not link: " + log);
  }
  return p;
}

/// The header of an image file named in a scene, checked before decoding: a
/// decompression bomb is refused by its declared size (beeloop::kMaxImagePixels).
beeloop::ImageHeader CheckSceneImage(const std::filesystem::path& file, const std::string& what) {
  try {
    return beeloop::CheckImageFile(file);
  } catch (const beeloop::ImageError& e) {
    throw SceneError(what + ": " + e.what());
  }
}

/// Decodes a file whose header was checked, refused if it decodes to another size.
cv::Mat DecodeChecked(const std::filesystem::path& file, const beeloop::ImageHeader& header,
                      beeloop::image_io::Decode decode, const std::string& what) {
  cv::Mat m = beeloop::image_io::ReadFile(file, decode);
  if (m.empty()) {
    throw SceneError(what + ": cannot decode " + header.format + " image '" + file.string() + "'");
  }
  try {
    beeloop::CheckDecodedSize(header, m.cols, m.rows, file);
  } catch (const beeloop::ImageError& e) {
    throw SceneError(what + ": " + e.what());
  }
  return m;
}

/// Reads an image file as 8-bit RGB, rows top-down.
cv::Mat ReadRgb(const std::filesystem::path& file, const std::string& what) {
  const cv::Mat bgr =
      DecodeChecked(file, CheckSceneImage(file, what), beeloop::image_io::Decode::kBgr8, what);
  cv::Mat rgb;
  cv::cvtColor(bgr, rgb, cv::COLOR_BGR2RGB);
  return rgb;
}

/// Triangles culled together by one bounding sphere (world coordinates).
struct Chunk {
  GLsizei first_index = 0, index_count = 0;
  Eigen::Vector3f centre_world = Eigen::Vector3f::Zero();
  float radius_m = 0.0f;
};

/// World-space vertices (position, uv, lit colour: 9 floats) sharing one texture.
struct WorldMesh {
  std::vector<float> vertices;
  std::vector<std::uint32_t> indices;
  std::vector<Chunk> chunks;
  GLuint texture = 0;      ///< 0: untextured
  bool one_sided = false;  ///< see Batch::one_sided
  std::size_t VertexCount() const { return vertices.size() / 9; }
};

/// Which program draws a batch (see kColourFs and kGreyFs); indexes
/// Impl::mesh_programs.
enum class Shading { kTextured, kGreyTextured, kColour };
constexpr std::size_t kShadingCount = 3;

/// One WorldMesh on the GPU, drawn with one glMultiDrawElements per frame.
struct Batch {
  GLuint vao = 0, vbo = 0, ebo = 0;
  GLuint texture = 0;  // 0: untextured, drawn with the colour-only program
  // Back faces culled: the ground, a height field seen from above. Its
  // triangles wind counter-clockwise seen from +Z, so from below it is
  // transparent (a camera under the terrain has crashed anyway).
  bool one_sided = false;
  Shading shading = Shading::kTextured;
  std::vector<Chunk> chunks;
};

/// Appends `m` placed by `model` with its lighting baked in: colour x (ambient +
/// (1 - ambient) |n . sun|), two-sided because petals and leaves are single
/// sheets; a sun fixed in the world and no specular term keep brightness constant
/// as the camera moves (optical flow assumes brightness constancy). Returns the
/// index of the first vertex appended.
std::uint32_t AppendVertices(const MeshData& m, const Eigen::Matrix4d& model,
                             const Eigen::Vector3d& sun, double ambient, WorldMesh& out) {
  const auto base = static_cast<std::uint32_t>(out.VertexCount());
  const Eigen::Matrix3d lin = model.topLeftCorner<3, 3>();
  const Eigen::Matrix3d normal_to_world = lin.inverse().transpose();
  for (std::size_t i = 0; i < m.positions.size(); ++i) {
    const Eigen::Vector3d p = (model * m.positions[i].cast<double>().homogeneous()).head<3>();
    const Eigen::Vector3d n = normal_to_world * m.normals[i].cast<double>();
    const double norm = n.norm();
    const double d = norm > 0.0 ? std::abs(n.dot(sun)) / norm : 0.0;
    const auto light = static_cast<float>(ambient + (1.0 - ambient) * d);
    const Eigen::Vector4f& c = m.colours[i];
    out.vertices.insert(out.vertices.end(), {static_cast<float>(p.x()), static_cast<float>(p.y()),
                                             static_cast<float>(p.z()), m.uvs[i].x(), m.uvs[i].y(),
                                             c.x() * light, c.y() * light, c.z() * light, c.w()});
  }
  return base;
}

/// Appends the triangles `triangles` of `m` (whose vertices start at `base`) as one chunk.
void AppendChunk(const MeshData& m, std::uint32_t base, const std::vector<std::size_t>& triangles,
                 WorldMesh& out) {
  if (triangles.empty()) return;
  Chunk c;
  c.first_index = static_cast<GLsizei>(out.indices.size());
  Eigen::Vector3f lo = Eigen::Vector3f::Constant(1e30f), hi = -lo;
  auto world = [&](std::uint32_t v) {
    const float* p = &out.vertices[static_cast<std::size_t>(base + v) * 9];
    return Eigen::Vector3f(p[0], p[1], p[2]);
  };
  for (std::size_t t : triangles) {
    for (std::size_t k = 0; k < 3; ++k) {
      const std::uint32_t v = m.indices[3 * t + k];
      out.indices.push_back(base + v);
      lo = lo.cwiseMin(world(v));
      hi = hi.cwiseMax(world(v));
    }
  }
  c.index_count = static_cast<GLsizei>(out.indices.size()) - c.first_index;
  c.centre_world = 0.5f * (lo + hi);
  for (std::size_t i = static_cast<std::size_t>(c.first_index); i < out.indices.size(); ++i) {
    const Eigen::Vector3f p = Eigen::Map<const Eigen::Vector3f>(
        &out.vertices[static_cast<std::size_t>(out.indices[i]) * 9]);
    c.radius_m = std::max(c.radius_m, (p - c.centre_world).norm());
  }
  out.chunks.push_back(c);
}

Batch UploadBatch(const WorldMesh& w) {
  Batch g;
  g.texture = w.texture;
  g.one_sided = w.one_sided;
  g.chunks = w.chunks;
  bool grey = true;
  for (std::size_t v = 0; v < w.VertexCount() && grey; ++v) {
    const float* c = &w.vertices[9 * v + 5];
    grey = c[0] == c[1] && c[1] == c[2] && c[3] == 1.0f;
  }
  g.shading = w.texture == 0 ? Shading::kColour
              : grey         ? Shading::kGreyTextured
                             : Shading::kTextured;
  glGenVertexArrays(1, &g.vao);
  glBindVertexArray(g.vao);
  glGenBuffers(1, &g.vbo);
  glBindBuffer(GL_ARRAY_BUFFER, g.vbo);
  glBufferData(GL_ARRAY_BUFFER, static_cast<GLsizeiptr>(w.vertices.size() * sizeof(float)),
               w.vertices.data(), GL_STATIC_DRAW);
  glGenBuffers(1, &g.ebo);
  glBindBuffer(GL_ELEMENT_ARRAY_BUFFER, g.ebo);
  glBufferData(GL_ELEMENT_ARRAY_BUFFER,
               static_cast<GLsizeiptr>(w.indices.size() * sizeof(std::uint32_t)), w.indices.data(),
               GL_STATIC_DRAW);
  const GLsizei stride = 9 * sizeof(float);
  const std::array<std::pair<GLint, std::size_t>, 3> attrs{{{3, 0}, {2, 3}, {4, 5}}};
  for (GLuint i = 0; i < attrs.size(); ++i) {
    glEnableVertexAttribArray(i);
    glVertexAttribPointer(i, attrs[i].first, GL_FLOAT, GL_FALSE, stride,
                          reinterpret_cast<const void*>(attrs[i].second * sizeof(float)));
  }
  glBindVertexArray(0);
  return g;
}

/// The next mip level of an 8-bit RGB image: half the size (rounded down, at
/// least 1), each texel the exact mean of the 2 x 2 block it covers, rounded
/// half up. An odd side's last row or column is dropped; a side of 1 is
/// averaged with itself.
cv::Mat HalfLevel(const cv::Mat& rgb) {
  const int w = std::max(1, rgb.cols / 2), h = std::max(1, rgb.rows / 2);
  cv::Mat out(h, w, CV_8UC3);
  for (int y = 0; y < h; ++y) {
    const int y0 = std::min(2 * y, rgb.rows - 1), y1 = std::min(2 * y + 1, rgb.rows - 1);
    const std::uint8_t* r0 = rgb.ptr<std::uint8_t>(y0);
    const std::uint8_t* r1 = rgb.ptr<std::uint8_t>(y1);
    std::uint8_t* o = out.ptr<std::uint8_t>(y);
    for (int x = 0; x < w; ++x) {
      const int x0 = 3 * std::min(2 * x, rgb.cols - 1), x1 = 3 * std::min(2 * x + 1, rgb.cols - 1);
      for (int c = 0; c < 3; ++c) {
        o[3 * x + c] =
            static_cast<std::uint8_t>((r0[x0 + c] + r0[x1 + c] + r1[x0 + c] + r1[x1 + c] + 2) / 4);
      }
    }
  }
  return out;
}

GLuint UploadTexture(const cv::Mat& rgb, bool mipmaps, bool repeat) {
  GLuint t = 0;
  glGenTextures(1, &t);
  glBindTexture(GL_TEXTURE_2D, t);
  glPixelStorei(GL_UNPACK_ALIGNMENT, 1);
  cv::Mat c = rgb.isContinuous() ? rgb : rgb.clone();
  glTexImage2D(GL_TEXTURE_2D, 0, GL_RGB8, c.cols, c.rows, 0, GL_RGB, GL_UNSIGNED_BYTE, c.data);
  // The mip levels are made here, not by glGenerateMipmap: llvmpipe does that
  // with a blit shader it compiles with LLVM, 140 ms of every run's start-up
  // for a 512 x 512 texture (1 ms here); and the levels are the same bytes on
  // every driver, where glGenerateMipmap's filter is the driver's choice.
  for (int level = 1; mipmaps && (c.cols > 1 || c.rows > 1); ++level) {
    c = HalfLevel(c);
    glTexImage2D(GL_TEXTURE_2D, level, GL_RGB8, c.cols, c.rows, 0, GL_RGB, GL_UNSIGNED_BYTE,
                 c.data);
  }
  // Bilinear within the nearest mip level: trilinear measured 20-30 % slower on
  // llvmpipe, and the supersampling box filter already blends across mip steps.
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER,
                  mipmaps ? GL_LINEAR_MIPMAP_NEAREST : GL_LINEAR);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_LINEAR);
  // One mip level finer than GL's choice. GL picks the level whose texel is
  // one sample apart, and its bilinear tent spans two samples, so a pixel's
  // s x s box of samples integrated about (s + 1) samples of texture, not s.
  // A level finer, the tent spans one sample and the box comes out close to
  // the pixel's own: the 8-bit sensor image moves 30-50 % closer to an 8 x 8
  // supersampled reference at every size, at no cost (docs/environment.md,
  // "Pixel integration against a reference"; -0.5 and -1.5 measured worse).
  // Multisampling binds its own sampler, whose bias is 0.
  if (mipmaps) glTexParameterf(GL_TEXTURE_2D, GL_TEXTURE_LOD_BIAS, -1.0f);
  const GLint wrap = repeat ? GL_REPEAT : GL_CLAMP_TO_EDGE;
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_S, wrap);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_T, wrap);
  return t;
}

/// Bilinear sample of a single-channel height image normalised to 0..1.
double SampleHeight(const cv::Mat& h, double col, double row) {
  col = std::clamp(col, 0.0, static_cast<double>(h.cols - 1));
  row = std::clamp(row, 0.0, static_cast<double>(h.rows - 1));
  const int c0 = std::min(static_cast<int>(col), h.cols - 2 < 0 ? 0 : h.cols - 2);
  const int r0 = std::min(static_cast<int>(row), h.rows - 2 < 0 ? 0 : h.rows - 2);
  const int c1 = std::min(c0 + 1, h.cols - 1), r1 = std::min(r0 + 1, h.rows - 1);
  const double tc = col - c0, tr = row - r0;
  const auto at = [&](int r, int c) { return static_cast<double>(h.at<float>(r, c)); };
  return (at(r0, c0) * (1 - tc) + at(r0, c1) * tc) * (1 - tr) +
         (at(r1, c0) * (1 - tc) + at(r1, c1) * tc) * tr;
}

/// Smooth value noise in [0, 1] with unit cells. It tints ground vertices so the
/// tiled texture does not repeat visibly and distant terrain keeps contrast once
/// the texture's fine octaves are mip-mapped away (per vertex: no fragment cost).
double MacroNoise(double x, double y) {
  auto hash = [](std::int64_t i, std::int64_t j) {
    auto h = static_cast<std::uint32_t>(i * 73856093LL ^ j * 19349663LL);
    h ^= h >> 13;
    h *= 0x5bd1e995u;
    h ^= h >> 15;
    return static_cast<double>(h) / 4294967296.0;
  };
  const double fx = std::floor(x), fy = std::floor(y);
  const auto ix = static_cast<std::int64_t>(fx), iy = static_cast<std::int64_t>(fy);
  const double tx = (x - fx) * (x - fx) * (3 - 2 * (x - fx));
  const double ty = (y - fy) * (y - fy) * (3 - 2 * (y - fy));
  const double a = hash(ix, iy), b = hash(ix + 1, iy), c = hash(ix, iy + 1),
               d = hash(ix + 1, iy + 1);
  return (a + (b - a) * tx) * (1 - ty) + (c + (d - c) * tx) * ty;
}

MeshData BuildGround(const GroundSpec& g) {
  const cv::Mat raw =
      DecodeChecked(g.height_map_file, CheckSceneImage(g.height_map_file, "ground: height map"),
                    beeloop::image_io::Decode::kGreyAnyDepth, "ground: height map");
  if (raw.depth() != CV_8U && raw.depth() != CV_16U) {
    throw SceneError("ground: height map '" + g.height_map_file.string() +
                     "': expected an 8- or 16-bit grey image");
  }
  cv::Mat h;
  raw.convertTo(h, CV_32F, raw.depth() == CV_16U ? 1.0 / 65535.0 : 1.0 / 255.0);
  const int nx = g.grid[0], ny = g.grid[1];
  const double x0 = g.center_m.x() - g.size_m.x() / 2, y0 = g.center_m.y() - g.size_m.y() / 2;
  const double dx = g.size_m.x() / (nx - 1), dy = g.size_m.y() / (ny - 1);
  auto height = [&](double x, double y) {
    // Column grows with X; row 0 is the +Y edge.
    const double col = (x - x0) / g.size_m.x() * (h.cols - 1);
    const double row = (y0 + g.size_m.y() - y) / g.size_m.y() * (h.rows - 1);
    return g.base_m + g.height_scale_m * SampleHeight(h, col, row);
  };
  MeshData m;
  std::vector<double> arc(static_cast<std::size_t>(nx), 0.0);  // surface length along Y per column
  for (int j = 0; j < ny; ++j) {
    for (int i = 0; i < nx; ++i) {
      const double x = x0 + i * dx, y = y0 + j * dy, z = height(x, y);
      if (j > 0) {
        const double dz = z - height(x, y - dy);
        arc[static_cast<std::size_t>(i)] += std::sqrt(dy * dy + dz * dz);
      }
      const double gx = (height(x + dx, y) - height(x - dx, y)) / (2 * dx);
      const double gy = (height(x, y + dy) - height(x, y - dy)) / (2 * dy);
      m.positions.emplace_back(static_cast<float>(x), static_cast<float>(y), static_cast<float>(z));
      m.normals.push_back(
          Eigen::Vector3f(static_cast<float>(-gx), static_cast<float>(-gy), 1.0f).normalized());
      // Texture follows the surface (arc length in Y) so the steep hillside is not stretched.
      m.uvs.emplace_back(static_cast<float>((x - x0) / g.texture_tile_m),
                         static_cast<float>(-arc[static_cast<std::size_t>(i)] / g.texture_tile_m));
      const auto tint = static_cast<float>(0.75 + 0.5 * MacroNoise(x / 5.0, y / 5.0));
      m.colours.emplace_back(tint, tint, tint, 1.0f);
    }
  }
  for (int j = 0; j + 1 < ny; ++j) {
    for (int i = 0; i + 1 < nx; ++i) {
      const auto a = static_cast<std::uint32_t>(j * nx + i), b = a + 1;
      const auto c = static_cast<std::uint32_t>(a + static_cast<std::uint32_t>(nx)), d = c + 1;
      m.indices.insert(m.indices.end(), {a, b, d, a, d, c});
    }
  }
  m.texture_file = g.texture_file;
  return m;
}

std::array<cv::Mat, 6> GeneratedSkyFaces(const GeneratedSkySpec& s) {
  constexpr int kSize = 32;
  std::array<cv::Mat, 6> out;
  for (std::size_t k = 0; k < 6; ++k) {
    out[k] = cv::Mat(kSize, kSize, CV_8UC3);
    for (int r = 0; r < kSize; ++r) {
      for (int c = 0; c < kSize; ++c) {
        const Eigen::Vector3d d = SkyFaceDirection(k, c, r, kSize);
        const double t = std::clamp(d.z(), 0.0, 1.0);
        const Eigen::Vector3d col = (1.0 - t) * s.horizon_rgb + t * s.zenith_rgb;
        for (int ch = 0; ch < 3; ++ch) {
          out[k].at<cv::Vec3b>(r, c)[ch] = cv::saturate_cast<std::uint8_t>(255.0 * col[ch]);
        }
      }
    }
  }
  return out;
}

/// A limit as people write it: 170, not 170.000000.
std::string Number(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
}

/// GL projection of a pinhole with square pixels: `fov_deg` across the width,
/// so the vertical scale is the horizontal one times width / height (1.0
/// exactly for a square image, which keeps its bytes).
Eigen::Matrix4f Perspective(double fov_deg, int width_px, int height_px, double near_m,
                            double far_m) {
  const double f = 1.0 / std::tan(fov_deg * std::numbers::pi / 360.0);
  const double aspect = static_cast<double>(width_px) / static_cast<double>(height_px);
  Eigen::Matrix4d p = Eigen::Matrix4d::Zero();
  p(0, 0) = f;
  p(1, 1) = f * aspect;
  p(2, 2) = (far_m + near_m) / (near_m - far_m);
  p(2, 3) = 2.0 * far_m * near_m / (near_m - far_m);
  p(3, 2) = -1.0;
  return p.cast<float>();
}

/// Whether any of the `width` x `height` RGBA8 samples is uncovered. Alpha is 0
/// (cleared) or 255 (drawn), so the AND of all alphas is 255 only if every
/// sample was drawn; a branch-free reduction the compiler vectorises.
bool AnyUncovered(const std::uint8_t* samples, int width, int height) {
  const std::size_t n = static_cast<std::size_t>(width) * height;
  std::uint8_t all = 0xFF;
  for (std::size_t i = 0; i < n; ++i) all &= samples[4 * i + 3];
  return all != 0xFF;
}

/// Exact box average of `factor` x `factor` RGBA8 samples (GL rows, bottom-up)
/// into `width` x `height` RGB8 pixels (row 0 at the top): 8-bit values summed
/// as integers, divided with rounding half up. `kFactor` = 0 reads `factor` at
/// run time; otherwise it is the factor.
template <int kFactor>
void BoxAverage(const std::uint8_t* samples, int width, int height, std::uint8_t* dst,
                int factor = kFactor) {
  const int ss = kFactor > 0 ? kFactor : factor, big = width * ss;
  const auto n = static_cast<std::uint32_t>(ss * ss);
  for (int y = 0; y < height; ++y) {
    std::uint8_t* row = dst + static_cast<std::size_t>(height - 1 - y) * width * 3;
    const std::uint8_t* band = samples + static_cast<std::size_t>(y) * ss * big * 4;
    for (int x = 0; x < width; ++x) {
      std::uint32_t s0 = 0, s1 = 0, s2 = 0;
      for (int j = 0; j < ss; ++j) {
        const std::uint8_t* src = band + (static_cast<std::size_t>(j) * big + x * ss) * 4;
        for (int i = 0; i < ss; ++i, src += 4) {
          s0 += src[0];
          s1 += src[1];
          s2 += src[2];
        }
      }
      row[3 * x] = static_cast<std::uint8_t>((s0 + n / 2) / n);
      row[3 * x + 1] = static_cast<std::uint8_t>((s1 + n / 2) / n);
      row[3 * x + 2] = static_cast<std::uint8_t>((s2 + n / 2) / n);
    }
  }
}

}  // namespace

CameraPose CameraPose::Planar(const Eigen::Vector3d& position_world_m, double psi_rad) {
  CameraPose p;
  p.position_world_m = position_world_m;
  const double s = std::sin(psi_rad), c = std::cos(psi_rad);
  p.rotation_world_body.col(0) = Eigen::Vector3d(s, 0.0, c);
  p.rotation_world_body.col(1) = Eigen::Vector3d(c, 0.0, -s);
  p.rotation_world_body.col(2) = Eigen::Vector3d(0.0, 1.0, 0.0);
  return p;
}

Eigen::Matrix3d CameraPose::HoverRotation() {
  Eigen::Matrix3d r;
  r.col(0) = Eigen::Vector3d::UnitZ();
  r.col(1) = Eigen::Vector3d::UnitX();
  r.col(2) = Eigen::Vector3d::UnitY();
  return r;
}

struct Renderer::Impl {
  RendererOptions options;
  std::unique_ptr<detail::EglContext> egl;
  std::string gl_renderer, gl_vendor, gl_version;
  bool gpu_downsample = false;

  /// The scene's programs, indexed by Shading; each takes the view-projection.
  struct MeshProgram {
    GLuint id = 0;
    GLint u_vp = -1;
  };
  std::array<MeshProgram, kShadingCount> mesh_programs;
  GLuint sky_program = 0, downsample_program = 0;
  GLint u_rot_proj = -1, u_sky = -1, u_source = -1, u_factor = -1;
  GLuint empty_vao = 0, sky_vao = 0, sky_vbo = 0, sky_ebo = 0;

  std::vector<Batch> batches;  // in draw order: models, then the ground
  // Per-frame scratch for glMultiDrawElements (kept to avoid allocation).
  std::vector<GLsizei> draw_counts;
  std::vector<const void*> draw_offsets;
  std::vector<GLuint> scene_textures;
  GLuint sky_texture = 0;
  Eigen::Vector3f background = Eigen::Vector3f::Zero();
  std::size_t triangle_count = 0;

  // Framebuffers, kept across frames and rebuilt only when the size changes.
  int fb_width = 0, fb_height = 0, fb_scale = 0, fb_samples = 0;
  GLuint big_fbo = 0, big_colour = 0, big_depth = 0, small_fbo = 0, small_colour = 0;
  GLuint ms_fbo = 0, ms_colour = 0, ms_depth = 0;
  // Overrides the textures' own filter (GL_LINEAR_MIPMAP_NEAREST) when multisampling.
  GLuint trilinear_sampler = 0;
  std::vector<std::uint8_t> readback;

  void DeleteScene() {
    for (auto& m : batches) {
      glDeleteVertexArrays(1, &m.vao);
      glDeleteBuffers(1, &m.vbo);
      glDeleteBuffers(1, &m.ebo);
    }
    batches.clear();
    if (!scene_textures.empty()) {
      glDeleteTextures(static_cast<GLsizei>(scene_textures.size()), scene_textures.data());
    }
    scene_textures.clear();
    if (sky_texture != 0) glDeleteTextures(1, &sky_texture);
    sky_texture = 0;
    triangle_count = 0;
  }

  void DeleteFramebuffers() {
    if (big_fbo != 0) {
      glDeleteFramebuffers(1, &big_fbo);
      glDeleteTextures(1, &big_colour);
      glDeleteRenderbuffers(1, &big_depth);
      glDeleteFramebuffers(1, &small_fbo);
      glDeleteRenderbuffers(1, &small_colour);
    }
    if (ms_fbo != 0) {
      glDeleteFramebuffers(1, &ms_fbo);
      glDeleteRenderbuffers(1, &ms_colour);
      glDeleteRenderbuffers(1, &ms_depth);
    }
    big_fbo = big_colour = big_depth = small_fbo = small_colour = 0;
    ms_fbo = ms_colour = ms_depth = 0;
    fb_width = fb_height = fb_scale = fb_samples = 0;
  }

  /// `scale`: rendered pixels per output pixel along each axis; `samples`: 1, or
  /// the coverage samples per rendered pixel of a multisample target resolved
  /// into the single-sample one before read-back.
  void EnsureFramebuffers(int width, int height, int scale, int samples) {
    if (width == fb_width && height == fb_height && scale == fb_scale && samples == fb_samples) {
      return;
    }
    DeleteFramebuffers();
    const int big_w = width * scale, big_h = height * scale;
    glGenTextures(1, &big_colour);
    glBindTexture(GL_TEXTURE_2D, big_colour);
    glTexImage2D(GL_TEXTURE_2D, 0, GL_RGBA8, big_w, big_h, 0, GL_RGBA, GL_UNSIGNED_BYTE, nullptr);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
    glGenRenderbuffers(1, &big_depth);
    glBindRenderbuffer(GL_RENDERBUFFER, big_depth);
    glRenderbufferStorage(GL_RENDERBUFFER, GL_DEPTH_COMPONENT24, big_w, big_h);
    glGenFramebuffers(1, &big_fbo);
    glBindFramebuffer(GL_FRAMEBUFFER, big_fbo);
    glFramebufferTexture2D(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_TEXTURE_2D, big_colour, 0);
    glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_RENDERBUFFER, big_depth);
    if (glCheckFramebufferStatus(GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE) {
      throw std::runtime_error("Renderer: supersampled framebuffer of " + std::to_string(big_w) +
                               "x" + std::to_string(big_h) + " px is incomplete");
    }
    if (samples > 1) {
      glGenRenderbuffers(1, &ms_colour);
      glBindRenderbuffer(GL_RENDERBUFFER, ms_colour);
      glRenderbufferStorageMultisample(GL_RENDERBUFFER, samples, GL_RGBA8, big_w, big_h);
      glGenRenderbuffers(1, &ms_depth);
      glBindRenderbuffer(GL_RENDERBUFFER, ms_depth);
      glRenderbufferStorageMultisample(GL_RENDERBUFFER, samples, GL_DEPTH_COMPONENT24, big_w,
                                       big_h);
      glGenFramebuffers(1, &ms_fbo);
      glBindFramebuffer(GL_FRAMEBUFFER, ms_fbo);
      glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_RENDERBUFFER, ms_colour);
      glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_RENDERBUFFER, ms_depth);
      GLint got = 0;
      glGetIntegerv(GL_SAMPLES, &got);
      // A driver may allocate more samples than asked for (GL spec), never fewer.
      if (glCheckFramebufferStatus(GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE || got < samples) {
        throw std::runtime_error("Renderer: expected a complete >= " + std::to_string(samples) +
                                 "-sample framebuffer of " + std::to_string(big_w) + "x" +
                                 std::to_string(big_h) + " px, found one with " +
                                 std::to_string(got) + " samples");
      }
    }
    glGenRenderbuffers(1, &small_colour);
    glBindRenderbuffer(GL_RENDERBUFFER, small_colour);
    glRenderbufferStorage(GL_RENDERBUFFER, GL_RGBA8, width, height);
    glGenFramebuffers(1, &small_fbo);
    glBindFramebuffer(GL_FRAMEBUFFER, small_fbo);
    glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_RENDERBUFFER, small_colour);
    if (glCheckFramebufferStatus(GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE) {
      throw std::runtime_error("Renderer: output framebuffer is incomplete");
    }
    CheckGl("framebuffer creation");
    fb_width = width;
    fb_height = height;
    fb_scale = scale;
    fb_samples = samples;
    readback.assign(static_cast<std::size_t>(big_w) * big_h * 4, 0);
  }
};

Renderer::Renderer(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}

Renderer::~Renderer() {
  if (!impl_ || !impl_->egl) return;
  try {
    impl_->egl->MakeCurrent();
    impl_->DeleteScene();
    impl_->DeleteFramebuffers();
    for (const auto& p : impl_->mesh_programs) glDeleteProgram(p.id);
    glDeleteProgram(impl_->sky_program);
    glDeleteProgram(impl_->downsample_program);
    glDeleteVertexArrays(1, &impl_->empty_vao);
    glDeleteVertexArrays(1, &impl_->sky_vao);
    glDeleteBuffers(1, &impl_->sky_vbo);
    glDeleteBuffers(1, &impl_->sky_ebo);
    glDeleteSamplers(1, &impl_->trilinear_sampler);
  } catch (const std::exception&) {
    // The context is going away with its objects anyway.
  }
}

std::unique_ptr<Renderer> Renderer::Create(const RendererOptions& options) {
  auto impl = std::make_unique<Impl>();
  impl->options = options;
  const bool device = options.backend != Backend::kSurfaceless;
  const bool software_device = options.backend == Backend::kDevice;
  const bool surfaceless = options.backend != Backend::kDevice;
  impl->egl = std::make_unique<detail::EglContext>(device, software_device, surfaceless);

  GLint major = 0, minor = 0;
  glGetIntegerv(GL_MAJOR_VERSION, &major);
  glGetIntegerv(GL_MINOR_VERSION, &minor);
  if (major * 10 + minor < 33) {
    throw std::runtime_error("Renderer: expected OpenGL >= 3.3, found " + std::to_string(major) +
                             "." + std::to_string(minor));
  }
  impl->gl_renderer = GlString(GL_RENDERER);
  impl->gl_vendor = GlString(GL_VENDOR);
  impl->gl_version = GlString(GL_VERSION);
  // llvmpipe pays per fragment for the shader pass but reads memory for free;
  // a real GPU is the other way round (docs/environment.md has the figures).
  const bool software = impl->gl_renderer.find("llvmpipe") != std::string::npos ||
                        impl->gl_renderer.find("softpipe") != std::string::npos ||
                        impl->gl_renderer.find("SwiftShader") != std::string::npos;
  impl->gpu_downsample = options.downsample == Downsample::kGpu ||
                         (options.downsample == Downsample::kAuto && !software);

  Impl& r = *impl;
  struct Source {
    Shading shading;
    const char *vs, *fs, *name;
  };
  for (const Source& src : {Source{Shading::kTextured, kMeshVs, kMeshFs, "mesh"},
                            Source{Shading::kGreyTextured, kGreyVs, kGreyFs, "grey"},
                            Source{Shading::kColour, kColourVs, kColourFs, "colour"}}) {
    Impl::MeshProgram& p = r.mesh_programs[static_cast<std::size_t>(src.shading)];
    p.id = LinkProgram(src.vs, src.fs, src.name);
    p.u_vp = glGetUniformLocation(p.id, "u_vp");
    glUseProgram(p.id);
    // Texture unit 0; the colour program has no sampler (location -1: a no-op).
    glUniform1i(glGetUniformLocation(p.id, "u_texture"), 0);
  }
  r.sky_program = LinkProgram(kSkyVs, kSkyFs, "sky");
  r.u_rot_proj = glGetUniformLocation(r.sky_program, "u_rot_proj");
  r.u_sky = glGetUniformLocation(r.sky_program, "u_sky");
  r.downsample_program = LinkProgram(kFullscreenVs, kDownsampleFs, "downsample");
  r.u_source = glGetUniformLocation(r.downsample_program, "u_source");
  r.u_factor = glGetUniformLocation(r.downsample_program, "u_factor");
  glUseProgram(r.sky_program);
  glUniform1i(r.u_sky, 1);
  glUseProgram(r.downsample_program);
  glUniform1i(r.u_source, 2);
  glGenVertexArrays(1, &r.empty_vao);
  {
    // Faces +X -X +Y -Y +Z -Z: axis f, image up w, image right f x w (SkySpec).
    std::vector<float> v;
    std::vector<std::uint16_t> idx;
    for (std::size_t k = 0; k < 6; ++k) {
      const Eigen::Vector3f f = SkyFaceAxis(k).cast<float>(), w = SkyFaceUp(k).cast<float>(),
                            right = f.cross(w);
      const auto base = static_cast<std::uint16_t>(k * 4);
      for (int corner = 0; corner < 4; ++corner) {
        const float a = (corner == 1 || corner == 2) ? 1.0f : -1.0f;
        const float b = (corner >= 2) ? 1.0f : -1.0f;
        const Eigen::Vector3f p = f + a * right + b * w;
        v.insert(v.end(), {p.x(), p.y(), p.z(), 0.5f * (a + 1.0f), 0.5f * (1.0f - b),
                           static_cast<float>(k)});
      }
      idx.insert(
          idx.end(),
          {base, static_cast<std::uint16_t>(base + 1), static_cast<std::uint16_t>(base + 2), base,
           static_cast<std::uint16_t>(base + 2), static_cast<std::uint16_t>(base + 3)});
    }
    glGenVertexArrays(1, &r.sky_vao);
    glBindVertexArray(r.sky_vao);
    glGenBuffers(1, &r.sky_vbo);
    glBindBuffer(GL_ARRAY_BUFFER, r.sky_vbo);
    glBufferData(GL_ARRAY_BUFFER, static_cast<GLsizeiptr>(v.size() * sizeof(float)), v.data(),
                 GL_STATIC_DRAW);
    glGenBuffers(1, &r.sky_ebo);
    glBindBuffer(GL_ELEMENT_ARRAY_BUFFER, r.sky_ebo);
    glBufferData(GL_ELEMENT_ARRAY_BUFFER,
                 static_cast<GLsizeiptr>(idx.size() * sizeof(std::uint16_t)), idx.data(),
                 GL_STATIC_DRAW);
    glEnableVertexAttribArray(0);
    glVertexAttribPointer(0, 3, GL_FLOAT, GL_FALSE, 6 * sizeof(float), nullptr);
    glEnableVertexAttribArray(1);
    glVertexAttribPointer(1, 3, GL_FLOAT, GL_FALSE, 6 * sizeof(float),
                          reinterpret_cast<const void*>(3 * sizeof(float)));
    glBindVertexArray(0);
  }
  // Multisampling shades once per pixel, so the texture filter alone integrates
  // texture detail: trilinear, so the footprint blends smoothly across mip levels
  // instead of switching level abruptly as the camera moves.
  glGenSamplers(1, &r.trilinear_sampler);
  glSamplerParameteri(r.trilinear_sampler, GL_TEXTURE_MIN_FILTER, GL_LINEAR_MIPMAP_LINEAR);
  glSamplerParameteri(r.trilinear_sampler, GL_TEXTURE_MAG_FILTER, GL_LINEAR);
  glSamplerParameteri(r.trilinear_sampler, GL_TEXTURE_WRAP_S, GL_REPEAT);
  glSamplerParameteri(r.trilinear_sampler, GL_TEXTURE_WRAP_T, GL_REPEAT);
  glEnable(GL_DEPTH_TEST);
  glDisable(GL_CULL_FACE);  // petals and leaves are single sheets seen from both sides
  glCullFace(GL_BACK);      // for one-sided batches (the ground)
  glFrontFace(GL_CCW);
  glPixelStorei(GL_PACK_ALIGNMENT, 1);
  CheckGl("renderer set-up");
  return std::unique_ptr<Renderer>(new Renderer(std::move(impl)));
}

std::string Renderer::BackendName() const {
  return impl_->egl->platform() == detail::EglPlatform::kDevice ? "device" : "surfaceless";
}
std::string Renderer::GlRenderer() const { return impl_->gl_renderer; }
std::string Renderer::GlVendor() const { return impl_->gl_vendor; }
void Renderer::ReleaseContext() { impl_->egl->Release(); }
bool Renderer::DownsamplesOnGpu() const { return impl_->gpu_downsample; }
std::string Renderer::Description() const {
  return impl_->egl->description() + " | GL_RENDERER " + impl_->gl_renderer + " | GL_VENDOR " +
         impl_->gl_vendor + " | GL_VERSION " + impl_->gl_version;
}
std::size_t Renderer::SceneTriangleCount() const { return impl_->triangle_count; }

void Renderer::LoadScene(const SceneDescription& scene) {
  Impl& r = *impl_;
  r.egl->MakeCurrent();
  r.DeleteScene();
  // A scene that fails part-way (an unreadable texture, mismatched sky faces)
  // leaves no half-loaded scene behind: the renderer is left empty instead.
  struct DeleteUnlessLoaded {
    Impl& r;
    bool loaded = false;
    ~DeleteUnlessLoaded() {
      if (!loaded) r.DeleteScene();
    }
  } guard{r};
  r.background = scene.background_rgb.cast<float>();
  std::map<std::filesystem::path, GLuint> textures;
  auto texture_for = [&](const std::filesystem::path& file, const std::string& what) -> GLuint {
    if (file.empty()) return 0;
    if (auto it = textures.find(file); it != textures.end()) return it->second;
    const GLuint t = UploadTexture(ReadRgb(file, what), true, true);
    r.scene_textures.push_back(t);
    textures[file] = t;
    return t;
  };
  const Eigen::Vector3d sun = scene.sun_direction.normalized();

  // Models first, grouped by texture (one batch each, one chunk per placed model),
  // then the ground: drawing the near, small models first lets early depth testing
  // skip the ground fragments they hide.
  std::map<GLuint, std::size_t> batch_of_texture;
  std::vector<WorldMesh> worlds;
  std::map<std::filesystem::path, MeshData> mesh_of_file;
  for (const ModelInstance& m : scene.models) {
    auto it = mesh_of_file.find(m.file);
    if (it == mesh_of_file.end()) {
      // Bad model files throw SceneError; anything else (no process for the
      // parser) is a failure of the machine and stays what it is.
      it = mesh_of_file.emplace(m.file, LoadModelMesh(m.file)).first;
    }
    const MeshData& data = it->second;
    const GLuint texture = texture_for(data.texture_file, "model texture");
    auto [slot, added] = batch_of_texture.emplace(texture, worlds.size());
    if (added) {
      worlds.emplace_back().texture = texture;
    }
    Eigen::Matrix4d model = Eigen::Matrix4d::Identity();
    model.topLeftCorner<3, 3>() = m.rotation * m.scale.asDiagonal();
    model.topRightCorner<3, 1>() = m.position_m;
    WorldMesh& w = worlds[slot->second];
    const std::uint32_t base = AppendVertices(data, model, sun, scene.ambient, w);
    std::vector<std::size_t> all(data.TriangleCount());
    for (std::size_t t = 0; t < all.size(); ++t) all[t] = t;
    AppendChunk(data, base, all, w);
    r.triangle_count += data.TriangleCount();
  }
  if (scene.ground) {
    const MeshData ground = BuildGround(*scene.ground);
    WorldMesh w;
    const std::uint32_t base =
        AppendVertices(ground, Eigen::Matrix4d::Identity(), sun, scene.ambient, w);
    // Square blocks of grid cells (two triangles each, row-major) so that the
    // part of the terrain behind or beside the camera costs no vertex work.
    constexpr int kBlockCells = 6;
    const int cells_x = scene.ground->grid[0] - 1, cells_y = scene.ground->grid[1] - 1;
    std::vector<std::size_t> block;
    for (int bj = 0; bj < cells_y; bj += kBlockCells) {
      for (int bi = 0; bi < cells_x; bi += kBlockCells) {
        block.clear();
        for (int j = bj; j < std::min(bj + kBlockCells, cells_y); ++j) {
          for (int i = bi; i < std::min(bi + kBlockCells, cells_x); ++i) {
            const auto cell = static_cast<std::size_t>(j * cells_x + i);
            block.push_back(2 * cell);
            block.push_back(2 * cell + 1);
          }
        }
        AppendChunk(ground, base, block, w);
      }
    }
    w.texture = texture_for(ground.texture_file, "ground texture");
    w.one_sided = true;
    worlds.push_back(std::move(w));
    r.triangle_count += ground.TriangleCount();
  }
  for (const WorldMesh& w : worlds) r.batches.push_back(UploadBatch(w));

  if (scene.sky_faces || scene.generated_sky) {
    std::array<cv::Mat, 6> faces;
    if (scene.sky_faces) {
      // Sizes from the headers first: a mismatched face is refused before any is decoded.
      const auto& files = scene.sky_faces->face_files;
      std::array<beeloop::ImageHeader, 6> headers;
      for (std::size_t k = 0; k < 6; ++k) {
        headers[k] = CheckSceneImage(files[k], "sky");
        if (headers[k].width != headers[0].width || headers[k].height != headers[0].height ||
            headers[k].width != headers[k].height) {
          throw SceneError(
              "sky: expected six square faces of equal size; face " + std::to_string(k) + " '" +
              files[k].string() + "' declares " + std::to_string(headers[k].width) + "x" +
              std::to_string(headers[k].height) + ", face 0 declares " +
              std::to_string(headers[0].width) + "x" + std::to_string(headers[0].height));
        }
      }
      for (std::size_t k = 0; k < 6; ++k) {
        const cv::Mat bgr =
            DecodeChecked(files[k], headers[k], beeloop::image_io::Decode::kBgr8, "sky");
        cv::cvtColor(bgr, faces[k], cv::COLOR_BGR2RGB);
      }
    } else {
      faces = GeneratedSkyFaces(*scene.generated_sky);
    }
    for (std::size_t k = 0; k < 6; ++k) {
      if (faces[k].cols != faces[0].cols || faces[k].rows != faces[0].rows ||
          faces[k].cols != faces[k].rows) {
        throw SceneError("sky: expected six square faces of equal size; face " + std::to_string(k) +
                         " is " + std::to_string(faces[k].cols) + "x" +
                         std::to_string(faces[k].rows) + ", face 0 is " +
                         std::to_string(faces[0].cols) + "x" + std::to_string(faces[0].rows));
      }
    }
    glGenTextures(1, &r.sky_texture);
    glBindTexture(GL_TEXTURE_2D_ARRAY, r.sky_texture);
    glPixelStorei(GL_UNPACK_ALIGNMENT, 1);
    const int n = faces[0].cols;
    glTexImage3D(GL_TEXTURE_2D_ARRAY, 0, GL_RGB8, n, n, 6, 0, GL_RGB, GL_UNSIGNED_BYTE, nullptr);
    for (std::size_t k = 0; k < 6; ++k) {
      const cv::Mat c = faces[k].isContinuous() ? faces[k] : faces[k].clone();
      glTexSubImage3D(GL_TEXTURE_2D_ARRAY, 0, 0, 0, static_cast<GLint>(k), n, n, 1, GL_RGB,
                      GL_UNSIGNED_BYTE, c.data);
    }
    glTexParameteri(GL_TEXTURE_2D_ARRAY, GL_TEXTURE_MIN_FILTER, GL_LINEAR);
    glTexParameteri(GL_TEXTURE_2D_ARRAY, GL_TEXTURE_MAG_FILTER, GL_LINEAR);
    glTexParameteri(GL_TEXTURE_2D_ARRAY, GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
    glTexParameteri(GL_TEXTURE_2D_ARRAY, GL_TEXTURE_WRAP_T, GL_CLAMP_TO_EDGE);
  }

  CheckGl("LoadScene");
  guard.loaded = true;
}

beeloop::Image Renderer::Render(const CameraSpec& spec, const CameraPose& pose) {
  beeloop::Image out;
  RenderInto(spec, pose, out);
  return out;
}

void Renderer::RenderInto(const CameraSpec& spec, const CameraPose& pose, beeloop::Image& out) {
  if (spec.resolution_px < 1 || spec.resolution_px > kMaxResolutionPx) {
    throw std::invalid_argument("Render: expected resolution_px in [1, " +
                                std::to_string(kMaxResolutionPx) + "], found " +
                                std::to_string(spec.resolution_px));
  }
  if (spec.height_px < 0 || spec.height_px > kMaxResolutionPx) {
    throw std::invalid_argument(
        "Render: expected height_px in [1, " + std::to_string(kMaxResolutionPx) +
        "] or 0 (= resolution_px), found " + std::to_string(spec.height_px));
  }
  if (!(spec.fov_deg >= beeloop::kMinFovDeg && spec.fov_deg <= beeloop::kMaxFovDeg)) {
    throw std::invalid_argument("Render: expected fov_deg in [" + Number(beeloop::kMinFovDeg) +
                                ", " + Number(beeloop::kMaxFovDeg) + "], found " +
                                std::to_string(spec.fov_deg));
  }
  if (spec.supersample < 1 || spec.supersample > beeloop::kMaxSupersample ||
      std::max(spec.resolution_px, spec.rows()) * spec.supersample > kMaxFramebufferPx) {
    throw std::invalid_argument(
        "Render: expected supersample in [1, " + std::to_string(beeloop::kMaxSupersample) +
        "] with the larger side * supersample <= " + std::to_string(kMaxFramebufferPx) +
        ", found " + std::to_string(spec.supersample));
  }
  if (!(spec.near_m > 0.0 && spec.far_m > spec.near_m && std::isfinite(spec.far_m))) {
    throw std::invalid_argument("Render: expected 0 < near_m < far_m < inf, found near_m " +
                                std::to_string(spec.near_m) + ", far_m " +
                                std::to_string(spec.far_m));
  }
  const Eigen::Matrix3d& rot = pose.rotation_world_body;
  if (!pose.position_world_m.allFinite() || !rot.allFinite() ||
      !(rot.transpose() * rot).isApprox(Eigen::Matrix3d::Identity(), 1e-6) ||
      rot.determinant() <= 0.0) {
    throw std::invalid_argument(
        "Render: expected a finite position and a rotation matrix (orthonormal, det +1) as "
        "rotation_world_body");
  }

  Impl& r = *impl_;
  r.egl->MakeCurrent();
  const bool multisample =
      spec.integration == PixelIntegration::kMultisample && spec.supersample > 1;
  // Multisampling: 4 coverage samples per rendered pixel, so a supersample
  // factor s needs s/2 rendered pixels per output pixel along each axis.
  const int width = spec.resolution_px, height = spec.rows();
  const int ss = multisample ? (spec.supersample + 1) / 2 : spec.supersample;
  const int big_w = width * ss, big_h = height * ss;
  const int samples = multisample ? 4 : 1;
  r.EnsureFramebuffers(width, height, ss, samples);

  // GL camera axes: x = image right = y_b, y = image up = x_b, -z = view = z_b.
  Eigen::Matrix3d view_rot;
  view_rot.row(0) = rot.col(1).transpose();
  view_rot.row(1) = rot.col(0).transpose();
  view_rot.row(2) = -rot.col(2).transpose();
  Eigen::Matrix4d view = Eigen::Matrix4d::Identity();
  view.topLeftCorner<3, 3>() = view_rot;
  view.topRightCorner<3, 1>() = -view_rot * pose.position_world_m;
  const Eigen::Matrix4f proj = Perspective(spec.fov_deg, width, height, spec.near_m, spec.far_m);
  const Eigen::Matrix4f vp = proj * view.cast<float>();

  // Frustum planes (Gribb-Hartmann) for culling whole objects by bounding sphere.
  std::array<Eigen::Vector4f, 6> planes;
  for (int i = 0; i < 3; ++i) {
    planes[2 * i] = vp.row(3).transpose() + vp.row(i).transpose();
    planes[2 * i + 1] = vp.row(3).transpose() - vp.row(i).transpose();
  }
  for (auto& p : planes) p /= p.head<3>().norm();

  glBindFramebuffer(GL_FRAMEBUFFER, multisample ? r.ms_fbo : r.big_fbo);
  glViewport(0, 0, big_w, big_h);
  // Alpha 0 marks a sample that nothing covered: every program writes alpha 1.
  glClearColor(r.background.x(), r.background.y(), r.background.z(), 0.0f);
  glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);
  glEnable(GL_DEPTH_TEST);
  glDepthMask(GL_TRUE);
  glDepthFunc(GL_LESS);
  glActiveTexture(GL_TEXTURE0);
  glBindSampler(0, multisample ? r.trilinear_sampler : 0);
  for (const auto& p : r.mesh_programs) {
    glUseProgram(p.id);
    glUniformMatrix4fv(p.u_vp, 1, GL_FALSE, vp.data());  // Eigen is column-major like GL
  }
  for (const Batch& batch : r.batches) {
    r.draw_counts.clear();
    r.draw_offsets.clear();
    GLsizei run_first = 0, run_count = 0;  // visible chunks next to each other form one run
    auto flush = [&] {
      if (run_count == 0) return;
      r.draw_counts.push_back(run_count);
      r.draw_offsets.push_back(
          reinterpret_cast<const void*>(static_cast<std::uintptr_t>(run_first) * 4u));
      run_count = 0;
    };
    for (const Chunk& c : batch.chunks) {
      bool visible = true;
      for (const auto& p : planes) {
        visible = visible && p.head<3>().dot(c.centre_world) + p.w() >= -c.radius_m;
      }
      if (!visible) {
        flush();
        continue;
      }
      if (run_count == 0) run_first = c.first_index;
      run_count += c.index_count;
    }
    flush();
    if (r.draw_counts.empty()) continue;
    glUseProgram(r.mesh_programs[static_cast<std::size_t>(batch.shading)].id);
    if (batch.texture != 0) glBindTexture(GL_TEXTURE_2D, batch.texture);
    if (batch.one_sided) {
      glEnable(GL_CULL_FACE);
    } else {
      glDisable(GL_CULL_FACE);
    }
    glBindVertexArray(batch.vao);
    glMultiDrawElements(GL_TRIANGLES, r.draw_counts.data(), GL_UNSIGNED_INT, r.draw_offsets.data(),
                        static_cast<GLsizei>(r.draw_counts.size()));
  }
  glDisable(GL_CULL_FACE);
  glBindVertexArray(r.empty_vao);
  // The sky is drawn last at depth 1, so only samples no geometry covered run
  // its shader; but llvmpipe still pays for every 4 x 4 block the sky covers
  // (about 20 us per 64 px frame at supersample 2, for a sky that the default
  // scene hides at the hover pose). So when the CPU averages, the sky waits for
  // the read-back, and is drawn (and the frame read again) only if some sample
  // is still uncovered (alpha 0). Same bytes either way.
  const bool cpu_average = ss == 1 || !r.gpu_downsample;
  const bool defer_sky = cpu_average && !multisample && r.sky_texture != 0;
  auto draw_sky = [&] {
    glDepthFunc(GL_LEQUAL);
    glDepthMask(GL_FALSE);
    glUseProgram(r.sky_program);
    Eigen::Matrix4f sky_rot = Eigen::Matrix4f::Identity();
    sky_rot.topLeftCorner<3, 3>() = view_rot.cast<float>();
    const Eigen::Matrix4f rot_proj = proj * sky_rot;
    glUniformMatrix4fv(r.u_rot_proj, 1, GL_FALSE, rot_proj.data());
    glActiveTexture(GL_TEXTURE1);
    glBindTexture(GL_TEXTURE_2D_ARRAY, r.sky_texture);
    glBindVertexArray(r.sky_vao);
    glDrawElements(GL_TRIANGLES, 36, GL_UNSIGNED_SHORT, nullptr);
    glDepthMask(GL_TRUE);
  };
  if (r.sky_texture != 0 && !defer_sky) draw_sky();
  if (multisample) {
    // Resolve: each pixel becomes the mean of its coverage samples.
    glBindFramebuffer(GL_READ_FRAMEBUFFER, r.ms_fbo);
    glBindFramebuffer(GL_DRAW_FRAMEBUFFER, r.big_fbo);
    glBlitFramebuffer(0, 0, big_w, big_h, 0, 0, big_w, big_h, GL_COLOR_BUFFER_BIT, GL_NEAREST);
    glBindFramebuffer(GL_FRAMEBUFFER, r.big_fbo);
  }

  if (out.width() != width || out.height() != height || out.channels() != 3) {
    out = beeloop::Image(width, height, 3);
  }
  std::uint8_t* dst = out.data();
  if (cpu_average) {
    const auto read_back = [&] {
      glReadPixels(0, 0, big_w, big_h, GL_RGBA, GL_UNSIGNED_BYTE, r.readback.data());
      CheckGl("Render read-back");
    };
    read_back();
    if (defer_sky && AnyUncovered(r.readback.data(), big_w, big_h)) {
      draw_sky();
      read_back();
    }
    // The factor is a compile-time constant for the common cases so that the
    // compiler unrolls the box; 3 and 2 are the sensors' defaults
    // (SupersampleForSize).
    switch (ss) {
      case 1:
        BoxAverage<1>(r.readback.data(), width, height, dst);
        break;
      case 2:
        BoxAverage<2>(r.readback.data(), width, height, dst);
        break;
      case 3:
        BoxAverage<3>(r.readback.data(), width, height, dst);
        break;
      case 4:
        BoxAverage<4>(r.readback.data(), width, height, dst);
        break;
      default:
        BoxAverage<0>(r.readback.data(), width, height, dst, ss);
        break;
    }
    return;
  }
  glBindFramebuffer(GL_FRAMEBUFFER, r.small_fbo);
  glViewport(0, 0, width, height);
  glDisable(GL_DEPTH_TEST);
  glUseProgram(r.downsample_program);
  glUniform1i(r.u_factor, ss);
  glActiveTexture(GL_TEXTURE2);
  glBindTexture(GL_TEXTURE_2D, r.big_colour);
  glDrawArrays(GL_TRIANGLES, 0, 3);
  glEnable(GL_DEPTH_TEST);
  glReadPixels(0, 0, width, height, GL_RGBA, GL_UNSIGNED_BYTE, r.readback.data());
  CheckGl("Render read-back");
  for (int y = 0; y < height; ++y) {
    const std::uint8_t* src = r.readback.data() + static_cast<std::size_t>(y) * width * 4;
    std::uint8_t* row = dst + static_cast<std::size_t>(height - 1 - y) * width * 3;
    for (int x = 0; x < width; ++x) {
      row[3 * x] = src[4 * x];
      row[3 * x + 1] = src[4 * x + 1];
      row[3 * x + 2] = src[4 * x + 2];
    }
  }
}

}  // namespace beeloop::environment
