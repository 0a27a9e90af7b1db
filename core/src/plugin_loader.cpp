#include "beeloop/core/plugin_loader.hpp"

#include <dlfcn.h>
#include <elf.h>
#include <fcntl.h>
#include <fmt/format.h>
#include <poll.h>
#include <signal.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <bit>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <optional>
#include <set>

#include "beeloop/core/run_folder.hpp"
#include "beeloop/core/slots.hpp"
#include "beeloop/core/version.hpp"

namespace beeloop {

namespace fs = std::filesystem;

class PluginLibrary {
 public:
  PluginLibrary(fs::path path, void* handle, const abi::PluginDescriptor* descriptor)
      : path_(std::move(path)), handle_(handle), descriptor_(descriptor) {}
  // The handle is never dlclose'd: objects made by the plugin's code can
  // outlive every instance -- an exception in flight (its vtable lives in the
  // plugin), a std::function, a thread-local -- and unmapping that code would
  // turn them into crashes. The OS unmaps everything at process exit.
  ~PluginLibrary() = default;
  PluginLibrary(const PluginLibrary&) = delete;
  PluginLibrary& operator=(const PluginLibrary&) = delete;

  [[nodiscard]] const fs::path& path() const { return path_; }
  [[nodiscard]] const abi::PluginDescriptor& descriptor() const { return *descriptor_; }

 private:
  fs::path path_;
  // Kept though never read: the handle is what the library's lifetime is
  // tied to, and a debugger finds it here.
  [[maybe_unused]] void* handle_;
  const abi::PluginDescriptor* descriptor_;
};

namespace {

/// Directory of the shared object that contains this function.
fs::path CoreLibraryDirectory() {
  Dl_info info{};
  if (dladdr(reinterpret_cast<void*>(&CoreLibraryDirectory), &info) == 0 ||
      info.dli_fname == nullptr) {
    return {};
  }
  std::error_code ec;
  fs::path path = fs::weakly_canonical(fs::path(info.dli_fname), ec);
  return path.parent_path();
}

std::string SafeString(const char* s) { return s == nullptr ? std::string() : std::string(s); }

std::vector<std::string> SplitChoices(const char* choices) {
  std::vector<std::string> out;
  if (choices == nullptr) return out;
  std::string all(choices);
  std::size_t start = 0;
  while (start <= all.size()) {
    std::size_t bar = all.find('|', start);
    if (bar == std::string::npos) bar = all.size();
    out.push_back(all.substr(start, bar - start));
    start = bar + 1;
  }
  return out;
}

bool IsKnownSlot(const std::string& slot) {
  const auto& slots = SlotNames();
  return std::find(slots.begin(), slots.end(), slot) != slots.end();
}

/// Major.minor must match: a plugin binary is rebuilt for each minor version
/// (its source still builds against every 1.x; docs/writing-plugins.md,
/// "Compatibility").
bool CompatibleFramework(const std::string& version) {
  return version.rfind(fmt::format("{}.{}.", kVersionMajor, kVersionMinor), 0) == 0;
}

/// What a plugin built against beeloop 0.x has to change: the planar types became 3-D in 1.0.
constexpr const char* kPortingFromPlanar =
    "it was built against beeloop {} (0.x), whose interfaces were planar. 1.0 made them 3-D: "
    "BodyState and Pose hold a position and an orientation quaternion (psi is "
    "state.Planar().psi_rad or PlanarPsi), Command has torque_body_Nm (the paper's torque is "
    ".z), Wind has velocity_world_mps, and Attitude and SensorFrame::attitude carry the "
    "quaternion and the body rates. Port the source as docs/writing-plugins.md, \"Porting a "
    "0.x plugin\", shows, and rebuild it against this beeloop";

struct OpenedLibrary {
  void* handle = nullptr;
  const abi::PluginDescriptor* descriptor = nullptr;
};

/// dlopen `canonical` and check its descriptor field by field, each field only
/// after the ones that say how to read it. Throws PluginError.
OpenedLibrary OpenAndCheck(const fs::path& canonical) {
  // RTLD_NOW: fail here on a missing symbol rather than mid-run. RTLD_LOCAL:
  // two plugins may use the same internal symbol names without clashing.
  void* handle = dlopen(canonical.c_str(), RTLD_NOW | RTLD_LOCAL);
  if (handle == nullptr) {
    throw PluginError(PluginError::Kind::kLoadFailed,
                      fmt::format("cannot load plugin library {}: {}", canonical.string(),
                                  SafeString(dlerror())));
  }
  auto close_on_error = [&] { dlclose(handle); };
  void* symbol = dlsym(handle, abi::kDescriptorHookName);
  if (symbol == nullptr) {
    close_on_error();
    throw PluginError(PluginError::Kind::kMissingHook,
                      fmt::format("{} is not a beeloop plugin: it does not export '{}' "
                                  "(register a class with BEELOOP_REGISTER_CLASS)",
                                  canonical.string(), abi::kDescriptorHookName));
  }
  auto hook = reinterpret_cast<abi::DescriptorHook>(symbol);
  const abi::PluginDescriptor* d = hook();
  auto mismatch = [&](const std::string& what, const std::string& expected,
                      const std::string& actual) {
    close_on_error();
    throw PluginError(PluginError::Kind::kAbiMismatch,
                      fmt::format("{}: {} mismatch: expected {}, found {} (rebuild the plugin "
                                  "against this beeloop)",
                                  canonical.string(), what, expected, actual));
  };
  if (d == nullptr) mismatch("descriptor", "a descriptor", "a null pointer");
  // The version comes first so that it can be read from any future layout;
  // the size next, and nothing past it is read until it matches.
  if (d->abi_version != abi::kAbiVersion) {
    mismatch("plugin ABI version", std::to_string(abi::kAbiVersion),
             std::to_string(d->abi_version));
  }
  if (d->descriptor_size != sizeof(abi::PluginDescriptor)) {
    mismatch("descriptor layout", fmt::format("size {}", sizeof(abi::PluginDescriptor)),
             fmt::format("size {}", d->descriptor_size));
  }
  if (d->descriptor_align != alignof(abi::PluginDescriptor)) {
    mismatch("descriptor layout", fmt::format("align {}", alignof(abi::PluginDescriptor)),
             fmt::format("align {}", d->descriptor_align));
  }
  if (d->class_descriptor_size != sizeof(abi::ClassDescriptor)) {
    mismatch("class descriptor size", std::to_string(sizeof(abi::ClassDescriptor)),
             std::to_string(d->class_descriptor_size));
  }
  if (const std::string built = SafeString(d->framework_version); !CompatibleFramework(built)) {
    if (built.rfind("0.", 0) == 0 && kVersionMajor >= 1) {
      close_on_error();
      throw PluginError(PluginError::Kind::kAbiMismatch,
                        fmt::format("{}: framework version mismatch: expected {}.{}.x, found {}: "
                                    "{}",
                                    canonical.string(), kVersionMajor, kVersionMinor, built,
                                    fmt::format(fmt::runtime(kPortingFromPlanar), built)));
    }
    mismatch("framework version", fmt::format("{}.{}.x", kVersionMajor, kVersionMinor), built);
  }
  if (SafeString(d->stdlib_id) != abi::kStdlibId) {
    mismatch("C++ standard library", abi::kStdlibId, SafeString(d->stdlib_id));
  }
  if (SafeString(d->compiler_id) != abi::kCompilerId) {
    mismatch("compiler", abi::kCompilerId, SafeString(d->compiler_id));
  }
  return {handle, d};
}

ParamInfo CopyParam(const abi::ParamSpec& p) {
  ParamInfo param;
  param.name = SafeString(p.name);
  param.type = p.type;
  param.unit = SafeString(p.unit);
  param.required = p.default_value == nullptr;
  param.default_value = SafeString(p.default_value);
  param.min = p.min;
  param.max = p.max;
  param.choices = SplitChoices(p.choices);
  param.doc = SafeString(p.doc);
  return param;
}

/// The classes a checked descriptor declares, copied out. Throws PluginError
/// (and leaves the library open: nothing of it has been used yet).
std::vector<ClassInfo> ReadClasses(const fs::path& canonical, const abi::PluginDescriptor& d) {
  auto mismatch = [&](const std::string& what, const std::string& expected,
                      const std::string& actual) {
    throw PluginError(PluginError::Kind::kAbiMismatch,
                      fmt::format("{}: {} mismatch: expected {}, found {} (rebuild the plugin "
                                  "against this beeloop)",
                                  canonical.string(), what, expected, actual));
  };
  std::vector<ClassInfo> found;
  for (std::uint32_t i = 0; i < d.class_count; ++i) {
    const abi::ClassDescriptor& c = d.classes[i];
    ClassInfo info;
    info.slot = SafeString(c.slot);
    info.name = SafeString(c.name);
    info.summary = SafeString(c.summary);
    info.requires_real_time = c.requires_real_time != 0;
    info.library_path = canonical;
    for (const auto& other : found) {
      if (other.slot == info.slot && other.name == info.name) {
        mismatch(fmt::format("class list of slot {}", info.slot), "unique class names",
                 fmt::format("'{}' registered twice", info.name));
      }
    }
    if (!IsKnownSlot(info.slot)) {
      mismatch(fmt::format("slot of class '{}'", info.name),
               "one of environment, sensor, flow, controller, plant",
               fmt::format("'{}'", info.slot));
    }
    for (std::uint32_t j = 0; j < c.param_count; ++j) info.params.push_back(CopyParam(c.params[j]));
    found.push_back(std::move(info));
  }
  return found;
}

/// The class index section of an ELF shared object (see abi::ClassIndexEntry),
/// read from the file with every offset checked against its size; no code of
/// the library runs. nullopt when the file has no index (or is not a 64-bit
/// ELF file of this machine's byte order): the caller then probes it.
std::optional<std::vector<std::pair<std::string, std::string>>> ReadClassIndex(
    const fs::path& path) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC | O_NONBLOCK);
  if (fd < 0) return std::nullopt;
  struct Closer {
    int fd;
    ~Closer() { ::close(fd); }
  } closer{fd};
  struct stat st {};
  if (::fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) return std::nullopt;
  const auto size = static_cast<std::uint64_t>(st.st_size);
  auto read_at = [&](std::uint64_t offset, void* out, std::uint64_t n) {
    if (offset > size || n > size - offset) return false;
    return ::pread(fd, out, n, static_cast<off_t>(offset)) == static_cast<ssize_t>(n);
  };
  Elf64_Ehdr eh{};
  if (!read_at(0, &eh, sizeof eh) || std::memcmp(eh.e_ident, ELFMAG, SELFMAG) != 0 ||
      eh.e_ident[EI_CLASS] != ELFCLASS64 ||
      eh.e_ident[EI_DATA] !=
          (std::endian::native == std::endian::little ? ELFDATA2LSB : ELFDATA2MSB) ||
      eh.e_shentsize != sizeof(Elf64_Shdr) || eh.e_shnum == 0 || eh.e_shstrndx >= eh.e_shnum) {
    return std::nullopt;
  }
  std::vector<Elf64_Shdr> sections(eh.e_shnum);
  if (!read_at(eh.e_shoff, sections.data(), sections.size() * sizeof(Elf64_Shdr))) {
    return std::nullopt;
  }
  const Elf64_Shdr& names = sections[eh.e_shstrndx];
  constexpr std::uint64_t kMaxSection = 1 << 20;  // far above any real index or name table
  if (names.sh_size > kMaxSection) return std::nullopt;
  std::string name_table(names.sh_size, '\0');
  if (!read_at(names.sh_offset, name_table.data(), names.sh_size)) return std::nullopt;
  for (const Elf64_Shdr& sh : sections) {
    if (sh.sh_name >= name_table.size() || sh.sh_type != SHT_PROGBITS) continue;
    if (std::strcmp(name_table.c_str() + sh.sh_name, abi::kClassIndexSection) != 0) continue;
    if (sh.sh_size > kMaxSection) return std::nullopt;
    std::vector<char> bytes(sh.sh_size);
    if (!read_at(sh.sh_offset, bytes.data(), sh.sh_size)) return std::nullopt;
    std::vector<std::pair<std::string, std::string>> classes;
    // Records are 128 bytes at 8-byte alignment; scan every 8 bytes for the
    // magic so that padding a linker may insert between objects is skipped.
    constexpr std::size_t kRecord = sizeof(abi::ClassIndexEntry);
    for (std::size_t at = 0; at + kRecord <= bytes.size(); at += 8) {
      if (std::memcmp(bytes.data() + at, abi::kClassIndexMagic, 8) != 0) continue;
      const char* text = bytes.data() + at + 8;
      const std::size_t text_size = kRecord - 8;
      const std::size_t slot_len = strnlen(text, text_size);
      if (slot_len + 1 >= text_size) continue;
      const std::size_t name_len = strnlen(text + slot_len + 1, text_size - slot_len - 1);
      if (slot_len + 1 + name_len >= text_size) continue;
      classes.emplace_back(std::string(text, slot_len), std::string(text + slot_len + 1, name_len));
      at += kRecord - 8;
    }
    return classes;
  }
  return std::nullopt;
}

/// Open a library in a child process and report its classes (or why it
/// cannot be used): a constructor that crashes or hangs, or a descriptor that
/// points nowhere, ends the child, not this process. The child runs the same
/// checks as LoadLibrary; its report is "slot\tname" lines, or "!" and the
/// error message.
PluginLoader::ProbeResult ProbeLibrary(const fs::path& canonical) {
  PluginLoader::ProbeResult result;
  int fds[2];
  if (::pipe2(fds, O_CLOEXEC) != 0) {
    result.error =
        fmt::format("{}: cannot probe it: pipe: {}", canonical.string(), std::strerror(errno));
    return result;
  }
  std::fflush(nullptr);  // nothing buffered is written twice
  const pid_t pid = ::fork();
  if (pid < 0) {
    ::close(fds[0]);
    ::close(fds[1]);
    result.error =
        fmt::format("{}: cannot probe it: fork: {}", canonical.string(), std::strerror(errno));
    return result;
  }
  if (pid == 0) {
    ::close(fds[0]);
    std::string report;
    try {
      const OpenedLibrary opened = OpenAndCheck(canonical);
      for (const ClassInfo& c : ReadClasses(canonical, *opened.descriptor)) {
        report += c.slot + "\t" + c.name + "\n";
      }
    } catch (const std::exception& e) {
      report = std::string("!") + e.what();
    }
    std::size_t done = 0;
    while (done < report.size()) {
      const ssize_t n = ::write(fds[1], report.data() + done, report.size() - done);
      if (n <= 0) break;
      done += static_cast<std::size_t>(n);
    }
    ::_exit(0);  // no atexit handlers or static destructors of the parent's state
  }
  ::close(fds[1]);
  std::string report;
  constexpr int kProbeTimeoutMs = 10000;
  constexpr std::size_t kMaxReport = 1 << 20;
  bool timed_out = false;
  char buffer[4096];
  for (;;) {
    pollfd p{fds[0], POLLIN, 0};
    const int ready = ::poll(&p, 1, kProbeTimeoutMs);
    if (ready < 0 && errno == EINTR) continue;
    if (ready <= 0) {
      timed_out = true;
      break;
    }
    const ssize_t n = ::read(fds[0], buffer, sizeof buffer);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) break;
    report.append(buffer, static_cast<std::size_t>(n));
    if (report.size() > kMaxReport) break;
  }
  ::close(fds[0]);
  if (timed_out) ::kill(pid, SIGKILL);
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  if (timed_out) {
    result.error = fmt::format(
        "{}: opening it did not finish within {} s (a constructor that "
        "hangs?)",
        canonical.string(), kProbeTimeoutMs / 1000);
  } else if (WIFSIGNALED(status)) {
    result.error = fmt::format(
        "{}: opening it crashed a probe process ({}): its constructors "
        "or descriptor are broken",
        canonical.string(), SignalName(WTERMSIG(status)));
  } else if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) {
    result.error = fmt::format("{}: opening it ended a probe process with exit status {}",
                               canonical.string(), WEXITSTATUS(status));
  } else if (!report.empty() && report[0] == '!') {
    result.error = report.substr(1);
  } else {
    std::size_t start = 0;
    while (start < report.size()) {
      std::size_t end = report.find('\n', start);
      if (end == std::string::npos) end = report.size();
      const std::string line = report.substr(start, end - start);
      const std::size_t tab = line.find('\t');
      if (tab != std::string::npos) {
        result.classes.emplace_back(line.substr(0, tab), line.substr(tab + 1));
      }
      start = end + 1;
    }
  }
  return result;
}

/// Why a plugin folder or library must not be loaded, or nullopt: anyone on
/// the machine could replace code in a world-writable one.
std::optional<std::string> UnsafeFile(const fs::path& path, bool allow_world_writable) {
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) {
    return fmt::format("cannot stat it: {}", std::strerror(errno));
  }
  if (!S_ISREG(st.st_mode) && !S_ISDIR(st.st_mode)) return "not a regular file";
  if ((st.st_mode & S_IWOTH) != 0 && !allow_world_writable) {
    return fmt::format(
        "it is world-writable (mode {:o}): anyone on this machine could replace its code; "
        "chmod o-w it, or set BEELOOP_ALLOW_WORLD_WRITABLE_PLUGINS=1 to load it anyway",
        st.st_mode & 07777);
  }
  return std::nullopt;
}

bool AllowWorldWritable() {
  const char* env = std::getenv("BEELOOP_ALLOW_WORLD_WRITABLE_PLUGINS");
  return env != nullptr && std::string(env) == "1";
}

}  // namespace

const std::vector<std::string>& SlotNames() {
  static const std::vector<std::string> kNames(kSlots.begin(), kSlots.end());
  return kNames;
}

fs::path BundledPluginDirectory() {
  fs::path dir = CoreLibraryDirectory();
  return dir.empty() ? dir : dir / "beeloop" / "plugins";
}

fs::path DataDirectory() {
  if (const char* env = std::getenv("BEELOOP_DATA_DIR"); env != nullptr && *env != '\0') {
    return fs::path(env);
  }
  fs::path dir = CoreLibraryDirectory();
  return dir.empty() ? dir : dir.parent_path() / "share" / "beeloop";
}

const ParamInfo* ClassInfo::FindParam(const std::string& key) const {
  for (const auto& p : params) {
    if (p.name == key) return &p;
  }
  return nullptr;
}

bool PluginLoader::AcceptFolder(const fs::path& dir, const char* origin) {
  std::error_code ec;
  if (!fs::exists(dir, ec)) {
    Warn(fmt::format("plugin folder {} ({}) does not exist: skipped", dir.string(), origin));
    return false;
  }
  if (!fs::is_directory(dir, ec)) {
    Warn(
        fmt::format("plugin folder {} ({}) is a file, not a folder: skipped (name the folder "
                    "that holds the .so file)",
                    dir.string(), origin));
    return false;
  }
  if (const auto why = UnsafeFile(dir, AllowWorldWritable())) {
    Warn(fmt::format("plugin folder {} ({}) skipped: {}", dir.string(), origin, *why));
    return false;
  }
  return true;
}

void PluginLoader::PrependSearchFolders(const std::vector<fs::path>& dirs, const char* origin) {
  std::vector<fs::path> accepted;
  for (const auto& dir : dirs) {
    if (std::find(search_path_.begin(), search_path_.end(), dir) != search_path_.end()) continue;
    if (std::find(accepted.begin(), accepted.end(), dir) != accepted.end()) continue;
    if (AcceptFolder(dir, origin)) accepted.push_back(dir);
  }
  if (accepted.empty()) return;
  search_path_.insert(search_path_.begin(), accepted.begin(), accepted.end());
  // Listed again on the next lookup; libraries already open stay open.
  indexed_ = false;
  scanned_ = false;
  index_.clear();
}

PluginLoader::PluginLoader(std::vector<fs::path> extra_dirs) {
  // Each folder is checked once here; a skipped one is named with the reason.
  auto add = [&](const fs::path& dir, const char* origin) {
    if (AcceptFolder(dir, origin)) search_path_.push_back(dir);
  };
  if (const char* env = std::getenv("BEELOOP_PLUGIN_PATH"); env != nullptr) {
    std::string all(env);
    std::size_t start = 0;
    while (start <= all.size()) {
      std::size_t colon = all.find(':', start);
      if (colon == std::string::npos) colon = all.size();
      if (colon > start) {
        const fs::path dir(all.substr(start, colon - start));
        // A relative entry would mean a different folder in every working
        // directory (a sweep's workers, a SLURM job): refused, not guessed.
        if (dir.is_relative()) {
          Warn(
              fmt::format("BEELOOP_PLUGIN_PATH entry '{}' is a relative path: skipped (give "
                          "an absolute path)",
                          dir.string()));
        } else {
          add(dir, "BEELOOP_PLUGIN_PATH");
        }
      }
      start = colon + 1;
    }
  }
  for (auto& dir : extra_dirs) add(dir, "given by the program");
  if (fs::path bundled = BundledPluginDirectory(); !bundled.empty()) {
    add(bundled, "bundled with beeloop");
  }
}

PluginLoader::~PluginLoader() = default;

void PluginLoader::LoadLibrary(const fs::path& path) {
  std::error_code ec;
  const fs::path canonical = fs::weakly_canonical(path, ec);
  for (const auto& lib : libraries_) {
    if (lib->path() == canonical) return;
  }
  const OpenedLibrary opened = OpenAndCheck(canonical);
  std::vector<ClassInfo> found;
  try {
    found = ReadClasses(canonical, *opened.descriptor);
  } catch (...) {
    dlclose(opened.handle);
    throw;
  }
  libraries_.push_back(
      std::make_shared<PluginLibrary>(canonical, opened.handle, opened.descriptor));
  const auto hook =
      reinterpret_cast<abi::ClassParamsHook>(dlsym(opened.handle, abi::kClassParamsHookName));
  for (auto& info : found) {
    info.class_params_hook = hook;
    classes_.push_back(std::move(info));
  }
}

std::vector<ParamInfo> PluginLoader::MoreParams(
    const ClassInfo& info, const std::vector<std::pair<std::string, std::string>>& strings) {
  std::vector<ParamInfo> out;
  if (info.class_params_hook == nullptr) return out;
  std::vector<const char*> keys;
  std::vector<const char*> values;
  for (const auto& [key, value] : strings) {
    keys.push_back(key.c_str());
    values.push_back(value.c_str());
  }
  const abi::ParamSpec* params = nullptr;
  std::uint32_t count = 0;
  std::array<char, 16384> error{};
  const std::int32_t status = info.class_params_hook(
      info.slot.c_str(), info.name.c_str(), keys.data(), values.data(),
      static_cast<std::uint32_t>(keys.size()), &params, &count, error.data(), error.size());
  if (status != 0) {
    error.back() = '\0';
    throw PluginError(PluginError::Kind::kClassParams,
                      error[0] != '\0' ? std::string(error.data())
                                       : fmt::format("{} declared no parameters", info.name));
  }
  if (count > 0 && params == nullptr) {
    throw PluginError(
        PluginError::Kind::kClassParams,
        fmt::format("plugin bug: {} declared {} parameters and gave none", info.name, count));
  }
  for (std::uint32_t i = 0; i < count; ++i) {
    ParamInfo param = CopyParam(params[i]);
    if (param.name.empty() || info.FindParam(param.name) != nullptr) {
      throw PluginError(
          PluginError::Kind::kClassParams,
          fmt::format("plugin bug: {} declared the parameter '{}', {}", info.name, param.name,
                      param.name.empty() ? "an empty name" : "which it has already"));
    }
    for (const auto& earlier : out) {
      if (earlier.name == param.name) {
        throw PluginError(
            PluginError::Kind::kClassParams,
            fmt::format("plugin bug: {} declared the parameter '{}' twice", info.name, param.name));
      }
    }
    out.push_back(std::move(param));
  }
  return out;
}

void PluginLoader::Warn(std::string message) {
  std::fprintf(stderr, "beeloop: warning: %s\n", message.c_str());
  warnings_.push_back(std::move(message));
}

void PluginLoader::Index() {
  if (indexed_) return;
  indexed_ = true;
  const bool allow_world_writable = AllowWorldWritable();
  for (const auto& dir : search_path_) {
    std::error_code ec;
    std::vector<fs::path> files;
    for (const auto& entry : fs::directory_iterator(dir, ec)) {
      if (entry.path().extension() == ".so") files.push_back(entry.path());
    }
    std::sort(files.begin(), files.end());  // deterministic order
    for (const auto& file : files) {
      const fs::path canonical = fs::weakly_canonical(file, ec);
      if (const auto why = UnsafeFile(canonical, allow_world_writable)) {
        Warn(fmt::format("plugin library {} skipped: {}", canonical.string(), *why));
        scan_errors_.push_back(fmt::format("{}: {}", canonical.string(), *why));
        continue;
      }
      LibraryEntry library;
      library.path = canonical;
      library.index = ReadClassIndex(canonical);
      index_.push_back(std::move(library));
    }
  }
}

const std::vector<std::pair<std::string, std::string>>* PluginLoader::IndexedClasses(
    LibraryEntry& library) {
  if (library.index) return &*library.index;
  EnsureProbed(library, /*announce=*/true);
  return library.probe.error.empty() ? &library.probe.classes : nullptr;
}

void PluginLoader::EnsureProbed(LibraryEntry& library, bool announce) {
  if (library.probed) return;
  library.probed = true;
  library.probe = ProbeLibrary(library.path);
  if (library.probe.error.empty()) return;
  scan_errors_.push_back(library.probe.error);
  if (announce) Warn(fmt::format("plugin library skipped: {}", library.probe.error));
}

void PluginLoader::Scan() {
  if (scanned_) return;
  scanned_ = true;
  Index();
  // Every library is opened here, each first in a child process: one whose
  // constructor crashes is listed as skipped instead of ending the listing.
  for (auto& library : index_) {
    EnsureProbed(library, /*announce=*/false);
    if (!library.probe.error.empty()) continue;
    try {
      LoadLibrary(library.path);
    } catch (const PluginError& e) {
      scan_errors_.emplace_back(e.what());
    }
  }
}

const std::deque<ClassInfo>& PluginLoader::Classes() {
  Scan();
  return classes_;
}

const std::vector<std::string>& PluginLoader::ScanErrors() {
  Scan();
  return scan_errors_;
}

const ClassInfo& PluginLoader::Find(const std::string& slot, const std::string& name) {
  Index();
  // First match in search order wins: BEELOOP_PLUGIN_PATH comes first, so a
  // researcher's plugin can shadow a bundled one of the same name. Only the
  // library that holds the class is opened.
  for (auto& library : index_) {
    const auto* listed = IndexedClasses(library);
    if (listed == nullptr) continue;
    const bool here = std::any_of(listed->begin(), listed->end(), [&](const auto& entry) {
      return entry.first == slot && entry.second == name;
    });
    if (!here) continue;
    LoadLibrary(library.path);
    for (const auto& c : classes_) {
      if (c.slot == slot && c.name == name && c.library_path == library.path) return c;
    }
    throw PluginError(PluginError::Kind::kAbiMismatch,
                      fmt::format("{}: its class index lists {} class '{}' but its descriptor "
                                  "does not (rebuild the plugin)",
                                  library.path.string(), slot, name));
  }
  // Then the libraries a caller loaded by path (LoadLibrary), outside the search path.
  for (const auto& c : classes_) {
    if (c.slot == slot && c.name == name) return c;
  }
  std::string message = fmt::format("no {} plugin named '{}'.", slot, name);
  std::vector<std::string> in_slot;
  std::string elsewhere;
  for (auto& library : index_) {
    const auto* listed = IndexedClasses(library);
    if (listed == nullptr) continue;
    for (const auto& [s, n] : *listed) {
      if (s == slot && std::find(in_slot.begin(), in_slot.end(), n) == in_slot.end()) {
        in_slot.push_back(n);
      }
      if (n == name) elsewhere = s;
    }
  }
  if (!elsewhere.empty()) message += fmt::format(" ('{}' is a {} plugin.)", name, elsewhere);
  message += fmt::format(
      "\n  {} plugins found: {}", slot,
      in_slot.empty() ? std::string("(none)") : fmt::format("{}", fmt::join(in_slot, ", ")));
  message += "\n  searched (BEELOOP_PLUGIN_PATH first):";
  for (const auto& dir : search_path_) message += "\n    " + dir.string();
  for (const auto& err : scan_errors_) message += "\n  skipped: " + err;
  throw PluginError(PluginError::Kind::kNotFound, message);
}

const ClassInfo& PluginLoader::FindAnySlot(const std::string& name) {
  Scan();
  for (const auto& c : classes_) {
    if (c.name == name) return c;
  }
  std::vector<std::string> all;
  for (const auto& c : classes_) all.push_back(c.name);
  throw PluginError(PluginError::Kind::kNotFound,
                    fmt::format("no plugin named '{}'; found: {}", name, fmt::join(all, ", ")));
}

std::shared_ptr<Component> PluginLoader::CreateComponent(const std::string& slot,
                                                         const std::string& name) {
  const ClassInfo& info = Find(slot, name);
  std::shared_ptr<PluginLibrary> library;
  const abi::ClassDescriptor* descriptor = nullptr;
  for (const auto& lib : libraries_) {
    if (lib->path() != info.library_path) continue;
    const auto& d = lib->descriptor();
    for (std::uint32_t i = 0; i < d.class_count; ++i) {
      if (SafeString(d.classes[i].name) == name && SafeString(d.classes[i].slot) == slot) {
        library = lib;
        descriptor = &d.classes[i];
      }
    }
  }
  if (descriptor == nullptr) {
    throw PluginError(
        PluginError::Kind::kNotFound,
        fmt::format("internal: class '{}' vanished from {}", name, info.library_path.string()));
  }
  char error[1024] = {0};
  void* raw = descriptor->create(error, sizeof error);
  if (raw == nullptr) {
    throw PluginError(PluginError::Kind::kCreateFailed,
                      fmt::format("{} plugin '{}' ({}) failed to construct: {}", slot, name,
                                  info.library_path.string(), error[0] ? error : "no message"));
  }
  auto destroy = descriptor->destroy;
  // The deleter owns a reference to the library: the code of the destructor
  // stays mapped until the instance is gone.
  std::shared_ptr<Component> component(static_cast<Component*>(raw),
                                       [destroy, library](Component* c) { destroy(c); });
  component->set_name(name);
  return component;
}

void PluginLoader::ThrowWrongSlot(const std::string& slot, const std::string& name) {
  const ClassInfo& info = Find(slot, name);
  throw PluginError(PluginError::Kind::kWrongSlot,
                    fmt::format("class '{}' in {} claims the {} slot but does not implement its "
                                "interface (check the first argument of BEELOOP_REGISTER_CLASS)",
                                name, info.library_path.string(), slot));
}

}  // namespace beeloop
