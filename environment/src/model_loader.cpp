#include "beeloop/environment/model_loader.hpp"

#include <assimp/material.h>
#include <assimp/postprocess.h>
#include <assimp/scene.h>
#include <fcntl.h>
#include <poll.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <assimp/Importer.hpp>
#include <cctype>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstring>
#include <fstream>
#include <functional>
#include <limits>
#include <new>
#include <sstream>
#include <stdexcept>
#include <string>
#include <system_error>

#include "beeloop/core/regular_file.hpp"

namespace beeloop::environment {
namespace {

/// Runs in the child process. aiProcess_ValidateDataStructure runs before every
/// other step, so out-of-range face indices are refused before the steps that
/// would index with them (JoinIdenticalVertices crashed on them).
const aiScene* Import(Assimp::Importer& importer, const std::filesystem::path& file, unsigned flags,
                      const ModelLimits& limits) {
  const aiScene* scene = importer.ReadFile(file.string(), flags | aiProcess_ValidateDataStructure);
  if (scene == nullptr || (scene->mFlags & AI_SCENE_FLAGS_INCOMPLETE) != 0 ||
      scene->mNumMeshes == 0) {
    const std::string why = importer.GetErrorString();
    if (why.find("bad_alloc") != std::string::npos) {
      // assimp catches std::bad_alloc itself: under RLIMIT_AS that is the limit.
      throw SceneError(
          "model '" + file.string() + "': parsing needed more than the memory limit of " +
          std::to_string(limits.max_parse_memory_bytes >> 20) + " MiB (assimp: " + why + ")");
    }
    throw SceneError("assimp cannot import model '" + file.string() + "': " + why);
  }
  std::uint64_t vertices = 0, faces = 0;
  for (unsigned i = 0; i < scene->mNumMeshes; ++i) {
    vertices += scene->mMeshes[i]->mNumVertices;
    faces += scene->mMeshes[i]->mNumFaces;
  }
  if (vertices > limits.max_vertices || faces > limits.max_triangles) {
    throw SceneError(
        "model '" + file.string() + "': expected at most " + std::to_string(limits.max_vertices) +
        " vertices and " + std::to_string(limits.max_triangles) + " faces, found " +
        std::to_string(vertices) + " vertices and " + std::to_string(faces) + " faces");
  }
  return scene;
}

bool IsThreeDs(const std::filesystem::path& file) {
  std::string ext = file.extension().string();
  for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return ext == ".3ds";
}

/// assimp's 3DS importer turns the file's Z-up coordinates into Y-up with this
/// root rotation (x, y, z) -> (x, z, -y). The world here is Z-up like 3DS, so
/// it is undone; other formats are taken as assimp gives them.
bool IsThreeDsYUpRotation(const aiMatrix4x4& m) {
  const aiMatrix4x4 y_up(1, 0, 0, 0, 0, 0, 1, 0, 0, -1, 0, 0, 0, 0, 0, 1);
  for (unsigned r = 0; r < 4; ++r) {
    for (unsigned c = 0; c < 4; ++c) {
      if (std::abs(m[r][c] - y_up[r][c]) > 1e-6f) return false;
    }
  }
  return true;
}

void AppendMesh(const std::filesystem::path& file, const aiScene* scene, const aiMesh* mesh,
                const aiMatrix4x4& transform, MeshData& out) {
  if ((mesh->mPrimitiveTypes & aiPrimitiveType_TRIANGLE) == 0) return;  // points, lines
  const aiMaterial* mat = scene->mMaterials[mesh->mMaterialIndex];
  aiColor4D diffuse(0.8f, 0.8f, 0.8f, 1.0f);
  mat->Get(AI_MATKEY_COLOR_DIFFUSE, diffuse);
  float textured = 0.0f;
  aiString tex;
  if (mesh->HasTextureCoords(0) && mat->GetTexture(aiTextureType_DIFFUSE, 0, &tex) == AI_SUCCESS) {
    const std::filesystem::path t = (file.parent_path() / tex.C_Str()).lexically_normal();
    if (!out.texture_file.empty() && out.texture_file != t) {
      throw SceneError("model '" + file.string() +
                       "': expected at most one diffuse texture, found '" +
                       out.texture_file.string() + "' and '" + t.string() + "'");
    }
    out.texture_file = t;
    textured = 1.0f;
  }
  aiMatrix3x3 normal_matrix(transform);
  normal_matrix.Inverse().Transpose();
  const auto base = static_cast<std::uint32_t>(out.positions.size());
  for (unsigned v = 0; v < mesh->mNumVertices; ++v) {
    const aiVector3D p = transform * mesh->mVertices[v];
    out.positions.emplace_back(p.x, p.y, p.z);
    aiVector3D n = mesh->HasNormals() ? normal_matrix * mesh->mNormals[v] : aiVector3D(0, 0, 1);
    n.Normalize();
    out.normals.emplace_back(n.x, n.y, n.z);
    const aiVector3D uv = mesh->HasTextureCoords(0) ? mesh->mTextureCoords[0][v] : aiVector3D();
    out.uvs.emplace_back(uv.x, uv.y);
    out.colours.emplace_back(diffuse.r, diffuse.g, diffuse.b, textured);
  }
  for (unsigned f = 0; f < mesh->mNumFaces; ++f) {
    const aiFace& face = mesh->mFaces[f];
    if (face.mNumIndices != 3) continue;
    for (int k = 0; k < 3; ++k) out.indices.push_back(base + face.mIndices[k]);
  }
}

void AppendNode(const std::filesystem::path& file, const aiScene* scene, const aiNode* node,
                const aiMatrix4x4& parent, MeshData& out) {
  const aiMatrix4x4 transform = parent * node->mTransformation;
  for (unsigned i = 0; i < node->mNumMeshes; ++i) {
    AppendMesh(file, scene, scene->mMeshes[node->mMeshes[i]], transform, out);
  }
  for (unsigned i = 0; i < node->mNumChildren; ++i) {
    AppendNode(file, scene, node->mChildren[i], transform, out);
  }
}

/// Refuses a PLY or OFF file whose header declares more elements than the caps
/// allow or than the file has bytes for, before any parser starts: the parser
/// would otherwise loop over the declared count (a 187-byte PLY claiming 10
/// million faces ran for minutes). Other formats rely on the child's limits.
void CheckDeclaredCounts(const std::filesystem::path& file, std::uint64_t file_bytes,
                         const ModelLimits& limits) {
  std::ifstream in(file, std::ios::binary);
  std::string magic(4, '\0');
  in.read(magic.data(), 4);
  magic.resize(static_cast<std::size_t>(std::max<std::streamsize>(in.gcount(), 0)));
  std::uint64_t vertices = 0, faces = 0, min_bytes = 0;
  const auto number = [&](const std::string& token, std::uint64_t* out) {
    if (token.empty() || token.size() > 18 ||
        token.find_first_not_of("0123456789") != std::string::npos) {
      return false;
    }
    *out = std::stoull(token);
    return true;
  };
  if (magic == "ply\n" || magic == "ply\r") {
    // Header lines up to end_header; each element needs at least one byte per
    // property in binary and two ("0 ") in ASCII.
    std::string line, format;
    std::uint64_t* count = nullptr;
    std::uint64_t current = 0, other = 0;
    std::uint64_t per_element = 0;
    const auto close_element = [&] {
      min_bytes += current * std::max<std::uint64_t>(per_element, 1);
      per_element = 0;
    };
    in.seekg(0);
    for (int n = 0; n < 10000 && std::getline(in, line); ++n) {
      if (!line.empty() && line.back() == '\r') line.pop_back();
      std::istringstream words(line);
      std::string key, a, b;
      words >> key >> a >> b;
      if (key == "format") format = a;
      if (key == "element") {
        close_element();
        count = a == "vertex" ? &vertices : a == "face" ? &faces : &other;
        if (!number(b, &current)) return;  // the parser reports a malformed header
        *count += current;
      }
      if (key == "property") per_element += format == "ascii" ? 2 : 1;
      if (key == "end_header") break;
    }
    close_element();
  } else if (magic.rfind("OFF", 0) == 0) {
    in.seekg(0);
    std::string word, nv, nf;
    in >> word;
    while (in >> nv && nv[0] == '#') std::getline(in, word);  // comments
    in >> nf;
    if (!number(nv, &vertices) || !number(nf, &faces)) return;
    min_bytes = 2 * (vertices + faces);  // "0\n" at the very least
  } else {
    return;
  }
  if (vertices > limits.max_vertices || faces > limits.max_triangles) {
    throw SceneError(
        "model '" + file.string() + "': expected at most " + std::to_string(limits.max_vertices) +
        " vertices and " + std::to_string(limits.max_triangles) + " faces, the header declares " +
        std::to_string(vertices) + " vertices and " + std::to_string(faces) + " faces");
  }
  if (min_bytes > file_bytes) {
    throw SceneError("model '" + file.string() + "': the header declares " +
                     std::to_string(vertices) + " vertices and " + std::to_string(faces) +
                     " faces, which need at least " + std::to_string(min_bytes) +
                     " bytes; the file has " + std::to_string(file_bytes));
  }
}

/// What the child reports first: the rest of the pipe is the payload or a message.
enum class ChildStatus : char { kOk = 0, kBadInput = 1, kFailed = 2 };

bool WriteAll(int fd, const void* data, std::size_t n) {
  const auto* p = static_cast<const char*>(data);
  while (n > 0) {
    const ssize_t w = ::write(fd, p, n);
    if (w < 0 && errno == EINTR) continue;
    if (w <= 0) return false;
    p += w;
    n -= static_cast<std::size_t>(w);
  }
  return true;
}

/// Bytes the process maps now: the memory limit is set on top of it, because
/// RLIMIT_AS counts the whole address space (sanitizer shadow, GL drivers).
std::uint64_t MappedBytes() {
  std::ifstream statm("/proc/self/statm");
  std::uint64_t pages = 0;
  statm >> pages;
  return pages * static_cast<std::uint64_t>(::sysconf(_SC_PAGESIZE));
}

[[noreturn]] void ChildMain(int fd, const ModelLimits& limits,
                            const std::function<std::string()>& parse) {
  // The parent's handlers and mask do not apply: the limits below must kill.
  for (int sig : {SIGALRM, SIGXCPU, SIGINT, SIGTERM, SIGHUP, SIGPIPE, SIGSEGV, SIGBUS, SIGABRT}) {
    std::signal(sig, SIG_DFL);
  }
  sigset_t all;
  sigfillset(&all);
  sigprocmask(SIG_UNBLOCK, &all, nullptr);
  const rlimit no_core{0, 0};  // a crash on hostile input leaves no core file
  setrlimit(RLIMIT_CORE, &no_core);
  const rlimit cpu{limits.max_parse_seconds, limits.max_parse_seconds + 1};
  setrlimit(RLIMIT_CPU, &cpu);
  const std::uint64_t mapped = MappedBytes();
  // Under AddressSanitizer an address-space limit does not bound the parse:
  // ASan's allocator, out of address space, hangs in its own report instead
  // of failing the allocation. Sanitizer builds rely on the time limit.
  if (kModelMemoryLimitEnforced &&
      mapped < std::numeric_limits<rlim_t>::max() - limits.max_parse_memory_bytes) {
    const rlimit as{mapped + limits.max_parse_memory_bytes, mapped + limits.max_parse_memory_bytes};
    setrlimit(RLIMIT_AS, &as);
  }
  alarm(limits.max_parse_seconds);
  ChildStatus status = ChildStatus::kOk;
  std::string out;
  try {
    out = parse();
  } catch (const SceneError& e) {
    status = ChildStatus::kBadInput;
    out = e.what();
  } catch (const std::bad_alloc&) {
    status = ChildStatus::kBadInput;
    out = "parsing needed more than the memory limit of " +
          std::to_string(limits.max_parse_memory_bytes >> 20) + " MiB";
  } catch (const std::exception& e) {
    status = ChildStatus::kFailed;
    out = e.what();
  } catch (...) {
    status = ChildStatus::kFailed;
    out = "unknown exception";
  }
  const bool ok = WriteAll(fd, &status, 1) && WriteAll(fd, out.data(), out.size());
  ::_exit(ok ? 0 : 1);  // no atexit handlers, no flush of the parent's stdio buffers
}

/// Runs `parse` on `file` in a child process under `limits` and returns the
/// bytes it produced. The parent reads at most `max_payload` bytes and waits at
/// most the time limit plus a grace period, then kills the child.
std::string ParseInChild(const std::filesystem::path& file, const ModelLimits& limits,
                         std::uint64_t max_payload, const std::function<std::string()>& parse) {
  const std::string name = "model '" + file.string() + "'";
  if (const auto why = beeloop::NotARegularFile(file)) throw SceneError(name + ": " + *why);
  std::error_code ec;
  const std::uint64_t bytes = std::filesystem::file_size(file, ec);
  if (ec) throw SceneError(name + ": cannot read its size: " + ec.message());
  if (bytes > limits.max_file_bytes) {
    throw SceneError(name + ": expected at most " + std::to_string(limits.max_file_bytes) +
                     " bytes, found " + std::to_string(bytes));
  }
  CheckDeclaredCounts(file, bytes, limits);

  int fds[2];
  if (::pipe2(fds, O_CLOEXEC) != 0) {
    throw std::system_error(errno, std::generic_category(), "pipe for parsing " + name);
  }
  const pid_t pid = ::fork();
  if (pid < 0) {
    const int err = errno;
    ::close(fds[0]);
    ::close(fds[1]);
    throw std::system_error(err, std::generic_category(), "fork for parsing " + name);
  }
  if (pid == 0) {
    ::close(fds[0]);
    ChildMain(fds[1], limits, parse);
  }
  ::close(fds[1]);

  std::string got;
  bool too_big = false, too_slow = false;
  const auto deadline = std::chrono::steady_clock::now() +
                        std::chrono::seconds(limits.max_parse_seconds) + std::chrono::seconds(5);
  std::vector<char> buffer(std::size_t{1} << 16);
  for (;;) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
        deadline - std::chrono::steady_clock::now());
    if (left.count() <= 0) {
      too_slow = true;
      break;
    }
    pollfd p{fds[0], POLLIN, 0};
    const int ready = ::poll(&p, 1, static_cast<int>(std::min<long long>(left.count(), 1000)));
    if (ready < 0 && errno == EINTR) continue;
    if (ready == 0) continue;
    const ssize_t n = ::read(fds[0], buffer.data(), buffer.size());
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) break;  // end of file: the child is done (or dead)
    got.append(buffer.data(), static_cast<std::size_t>(n));
    if (got.size() > max_payload + 1 + 4096) {
      too_big = true;
      break;
    }
  }
  ::close(fds[0]);
  if (too_big || too_slow) ::kill(pid, SIGKILL);
  int wstatus = 0;
  while (::waitpid(pid, &wstatus, 0) < 0) {
    if (errno != EINTR) {
      throw std::system_error(errno, std::generic_category(), "waiting for the parser of " + name);
    }
  }
  if (too_slow) {
    throw SceneError(name + ": parsing took longer than the time limit of " +
                     std::to_string(limits.max_parse_seconds) + " s");
  }
  if (too_big) {
    throw SceneError(name + ": the parsed mesh is larger than the limits allow (" +
                     std::to_string(max_payload) + " bytes)");
  }
  if (WIFSIGNALED(wstatus)) {
    const int sig = WTERMSIG(wstatus);
    if (sig == SIGALRM || sig == SIGXCPU) {
      throw SceneError(name + ": parsing took longer than the time limit of " +
                       std::to_string(limits.max_parse_seconds) + " s");
    }
    if (sig == SIGINT || sig == SIGTERM || sig == SIGHUP) {
      // Not the file's fault: the user (or a supervisor) stopped the run.
      throw std::runtime_error(name + ": parsing was interrupted by signal " + std::to_string(sig) +
                               " (" + strsignal(sig) + ")");
    }
    throw SceneError(name + ": the model parser crashed on it (signal " + std::to_string(sig) +
                     ", " + strsignal(sig) + "): a malformed file, or the memory limit of " +
                     std::to_string(limits.max_parse_memory_bytes >> 20) + " MiB was reached");
  }
  if (got.empty()) {
    throw std::runtime_error(name + ": the parser process exited (status " +
                             std::to_string(WEXITSTATUS(wstatus)) + ") without a result");
  }
  const auto status = static_cast<ChildStatus>(got[0]);
  got.erase(0, 1);
  if (status == ChildStatus::kBadInput) throw SceneError(got);
  if (status != ChildStatus::kOk || WEXITSTATUS(wstatus) != 0) {
    throw std::runtime_error(name + ": " + got);
  }
  return got;
}

/// The mesh as raw bytes: counts, then each array as stored (floats are copied
/// bit for bit, so the parent's mesh is identical to the child's).
template <typename T>
void PutArray(std::string& out, const std::vector<T>& v) {
  out.append(reinterpret_cast<const char*>(v.data()), v.size() * sizeof(T));
}
void PutCount(std::string& out, std::uint64_t n) {
  out.append(reinterpret_cast<const char*>(&n), sizeof n);
}

class PayloadReader {
 public:
  PayloadReader(const std::string& bytes, const std::string& name) : bytes_(bytes), name_(name) {}
  std::uint64_t Count() {
    std::uint64_t n = 0;
    Take(&n, sizeof n);
    return n;
  }
  template <typename T>
  void Array(std::vector<T>& v, std::uint64_t n) {
    if (n > (bytes_.size() - pos_) / sizeof(T)) Corrupt();
    v.resize(n);
    Take(v.data(), n * sizeof(T));
  }
  std::string String(std::uint64_t n) {
    if (n > bytes_.size() - pos_) Corrupt();
    std::string s = bytes_.substr(pos_, n);
    pos_ += n;
    return s;
  }
  void ExpectEnd() const {
    if (pos_ != bytes_.size()) Corrupt();
  }

 private:
  void Take(void* out, std::size_t n) {
    if (n > bytes_.size() - pos_) Corrupt();
    std::memcpy(out, bytes_.data() + pos_, n);
    pos_ += n;
  }
  [[noreturn]] void Corrupt() const {
    throw std::runtime_error(name_ + ": the parser process returned a malformed result");
  }
  const std::string& bytes_;
  const std::string& name_;
  std::size_t pos_ = 0;
};

/// Runs in the child: everything LoadModelMesh did in-process before, plus the
/// checks on the result.
MeshData BuildMesh(const std::filesystem::path& file, const ModelLimits& limits) {
  Assimp::Importer importer;
  const aiScene* scene =
      Import(importer, file,
             aiProcess_Triangulate | aiProcess_JoinIdenticalVertices | aiProcess_GenSmoothNormals |
                 aiProcess_FlipUVs | aiProcess_SortByPType,
             limits);
  MeshData out;
  aiMatrix4x4 root_correction;  // identity
  if (IsThreeDs(file) && IsThreeDsYUpRotation(scene->mRootNode->mTransformation)) {
    root_correction = scene->mRootNode->mTransformation;
    root_correction.Inverse();
  }
  AppendNode(file, scene, scene->mRootNode, root_correction, out);
  if (out.indices.empty()) {
    throw SceneError("model '" + file.string() + "': expected triangles, found none");
  }
  // Nodes can place one mesh many times: the caps apply to what is drawn.
  if (out.positions.size() > limits.max_vertices || out.TriangleCount() > limits.max_triangles) {
    throw SceneError("model '" + file.string() + "': expected at most " +
                     std::to_string(limits.max_vertices) + " vertices and " +
                     std::to_string(limits.max_triangles) + " triangles, its nodes place " +
                     std::to_string(out.positions.size()) + " vertices and " +
                     std::to_string(out.TriangleCount()) + " triangles");
  }
  for (std::size_t v = 0; v < out.positions.size(); ++v) {
    if (!out.positions[v].allFinite() || !out.uvs[v].allFinite()) {
      std::ostringstream found;
      found << "position (" << out.positions[v].transpose() << "), texture coordinate ("
            << out.uvs[v].transpose() << ")";
      throw SceneError("model '" + file.string() + "': expected finite vertices, vertex " +
                       std::to_string(v) + " has " + found.str());
    }
  }
  for (std::uint32_t i : out.indices) {
    if (i >= out.positions.size()) {
      throw SceneError("model '" + file.string() + "': face index " + std::to_string(i) +
                       " >= vertex count " + std::to_string(out.positions.size()));
    }
  }
  return out;
}

}  // namespace

MeshData LoadModelMesh(const std::filesystem::path& file, const ModelLimits& limits) {
  const std::string name = "model '" + file.string() + "'";
  const std::uint64_t max_payload =
      3 * sizeof(std::uint64_t) +
      limits.max_vertices *
          (2 * sizeof(Eigen::Vector3f) + sizeof(Eigen::Vector2f) + sizeof(Eigen::Vector4f)) +
      3 * limits.max_triangles * sizeof(std::uint32_t) + 4096;  // + the texture path
  const std::string payload = ParseInChild(file, limits, max_payload, [&] {
    const MeshData m = BuildMesh(file, limits);
    std::string out;
    const std::string texture = m.texture_file.string();
    PutCount(out, m.positions.size());
    PutCount(out, m.indices.size());
    PutCount(out, texture.size());
    PutArray(out, m.positions);
    PutArray(out, m.normals);
    PutArray(out, m.uvs);
    PutArray(out, m.colours);
    PutArray(out, m.indices);
    out += texture;
    return out;
  });
  PayloadReader in(payload, name);
  MeshData out;
  const std::uint64_t vertices = in.Count(), indices = in.Count(), texture = in.Count();
  in.Array(out.positions, vertices);
  in.Array(out.normals, vertices);
  in.Array(out.uvs, vertices);
  in.Array(out.colours, vertices);
  in.Array(out.indices, indices);
  out.texture_file = in.String(texture);
  in.ExpectEnd();
  return out;
}

ModelCounts CountModelFile(const std::filesystem::path& file, const ModelLimits& limits) {
  const std::string name = "model '" + file.string() + "'";
  const std::string payload = ParseInChild(file, limits, 3 * sizeof(std::uint64_t), [&] {
    Assimp::Importer importer;
    const aiScene* scene = Import(importer, file, aiProcess_JoinIdenticalVertices, limits);
    std::uint64_t vertices = 0, faces = 0;
    for (unsigned i = 0; i < scene->mNumMeshes; ++i) {
      vertices += scene->mMeshes[i]->mNumVertices;
      faces += scene->mMeshes[i]->mNumFaces;
    }
    std::string out;
    PutCount(out, scene->mNumMeshes);
    PutCount(out, vertices);
    PutCount(out, faces);
    return out;
  });
  PayloadReader in(payload, name);
  ModelCounts c;
  c.meshes = in.Count();
  c.vertices = in.Count();
  c.faces = in.Count();
  in.ExpectEnd();
  return c;
}

}  // namespace beeloop::environment
