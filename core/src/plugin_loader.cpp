#include "beeloop/core/plugin_loader.hpp"

#include <dlfcn.h>
#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <set>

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
  void* handle_;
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

/// Major.minor must match: the interfaces may change between minor versions before 1.0.
bool CompatibleFramework(const std::string& version) {
  return version.rfind(fmt::format("{}.{}.", kVersionMajor, kVersionMinor), 0) == 0;
}

}  // namespace

const std::vector<std::string>& SlotNames() {
  static const std::vector<std::string> kSlots = {"environment", "sensor", "flow", "controller",
                                                  "plant"};
  return kSlots;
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

PluginLoader::PluginLoader(std::vector<fs::path> extra_dirs) {
  if (const char* env = std::getenv("BEELOOP_PLUGIN_PATH"); env != nullptr) {
    std::string all(env);
    std::size_t start = 0;
    while (start <= all.size()) {
      std::size_t colon = all.find(':', start);
      if (colon == std::string::npos) colon = all.size();
      if (colon > start) search_path_.emplace_back(all.substr(start, colon - start));
      start = colon + 1;
    }
  }
  for (auto& dir : extra_dirs) search_path_.push_back(std::move(dir));
  if (fs::path bundled = BundledPluginDirectory(); !bundled.empty()) {
    search_path_.push_back(bundled);
  }
}

PluginLoader::~PluginLoader() = default;

void PluginLoader::LoadLibrary(const fs::path& path) {
  std::error_code ec;
  const fs::path canonical = fs::weakly_canonical(path, ec);
  for (const auto& lib : libraries_) {
    if (lib->path() == canonical) return;
  }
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
  // The version comes first so that it can be read from any future layout.
  if (d->abi_version != abi::kAbiVersion) {
    mismatch("plugin ABI version", std::to_string(abi::kAbiVersion),
             std::to_string(d->abi_version));
  }
  if (d->descriptor_size != sizeof(abi::PluginDescriptor) ||
      d->descriptor_align != alignof(abi::PluginDescriptor)) {
    mismatch("descriptor layout",
             fmt::format("size {} align {}", sizeof(abi::PluginDescriptor),
                         alignof(abi::PluginDescriptor)),
             fmt::format("size {} align {}", d->descriptor_size, d->descriptor_align));
  }
  if (d->class_descriptor_size != sizeof(abi::ClassDescriptor)) {
    mismatch("class descriptor size", std::to_string(sizeof(abi::ClassDescriptor)),
             std::to_string(d->class_descriptor_size));
  }
  if (!CompatibleFramework(SafeString(d->framework_version))) {
    mismatch("framework version", fmt::format("{}.{}.x", kVersionMajor, kVersionMinor),
             SafeString(d->framework_version));
  }
  if (SafeString(d->stdlib_id) != abi::kStdlibId) {
    mismatch("C++ standard library", abi::kStdlibId, SafeString(d->stdlib_id));
  }
  if (SafeString(d->compiler_id) != abi::kCompilerId) {
    mismatch("compiler", abi::kCompilerId, SafeString(d->compiler_id));
  }
  auto library = std::make_shared<PluginLibrary>(canonical, handle, d);
  std::vector<ClassInfo> found;
  for (std::uint32_t i = 0; i < d->class_count; ++i) {
    const abi::ClassDescriptor& c = d->classes[i];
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
    for (std::uint32_t j = 0; j < c.param_count; ++j) {
      const abi::ParamSpec& p = c.params[j];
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
      info.params.push_back(std::move(param));
    }
    found.push_back(std::move(info));
  }
  libraries_.push_back(std::move(library));
  for (auto& info : found) classes_.push_back(std::move(info));
}

void PluginLoader::Scan() {
  if (scanned_) return;
  scanned_ = true;
  for (const auto& dir : search_path_) {
    std::error_code ec;
    if (!fs::is_directory(dir, ec)) continue;
    std::vector<fs::path> files;
    for (const auto& entry : fs::directory_iterator(dir, ec)) {
      if (entry.path().extension() == ".so") files.push_back(entry.path());
    }
    std::sort(files.begin(), files.end());  // deterministic order
    for (const auto& file : files) {
      try {
        LoadLibrary(file);
      } catch (const PluginError& e) {
        scan_errors_.emplace_back(e.what());
      }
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
  Scan();
  // First match wins: BEELOOP_PLUGIN_PATH comes first, so a researcher's
  // plugin can shadow a bundled one of the same name.
  for (const auto& c : classes_) {
    if (c.slot == slot && c.name == name) return c;
  }
  std::string message = fmt::format("no {} plugin named '{}'.", slot, name);
  std::vector<std::string> in_slot;
  std::string elsewhere;
  for (const auto& c : classes_) {
    if (c.slot == slot) in_slot.push_back(c.name);
    if (c.name == name) elsewhere = c.slot;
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
