#pragma once
/// Finds plugin libraries, checks their descriptors and creates instances.

#include <deque>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "beeloop/core/component.hpp"
#include "beeloop/core/plugin_abi.hpp"

namespace beeloop {

/// A loaded plugin library. Every instance created from it holds a shared_ptr
/// to it; the library is never unloaded (no dlclose), so no code goes away
/// while anything made from it -- an instance, an exception -- is alive.
class PluginLibrary;

/// A parameter declaration copied out of a plugin (owning strings).
struct ParamInfo {
  std::string name;
  ParamType type = ParamType::kDouble;
  std::string unit;
  bool required = false;
  std::string default_value;  ///< YAML text; empty when required
  double min = 0;             ///< NaN = unbounded
  double max = 0;
  std::vector<std::string> choices;
  std::string doc;
};

/// One loadable class, as its library describes it.
struct ClassInfo {
  std::string slot;
  std::string name;
  std::string summary;
  std::vector<ParamInfo> params;
  bool requires_real_time = false;
  std::filesystem::path library_path;
  /// The library's abi::ClassParamsHook, or nullptr: the class then declares
  /// only `params`. Use PluginLoader::MoreParams rather than calling it.
  abi::ClassParamsHook class_params_hook = nullptr;

  [[nodiscard]] const ParamInfo* FindParam(const std::string& key) const;
};

/// Owning pointer to a component made by a plugin; keeps its library loaded.
template <typename Interface>
using PluginPtr = std::shared_ptr<Interface>;

class PluginLoader {
 public:
  /// Directories searched, in order: a configuration's run.plugin_path (see
  /// PrependSearchFolders), each entry of BEELOOP_PLUGIN_PATH (colon-separated,
  /// absolute), then `extra_dirs`, then the plugin folder next to
  /// libbeeloop_core (lib/beeloop/plugins in the build and install trees).
  explicit PluginLoader(std::vector<std::filesystem::path> extra_dirs = {});
  ~PluginLoader();
  PluginLoader(const PluginLoader&) = delete;
  PluginLoader& operator=(const PluginLoader&) = delete;

  [[nodiscard]] const std::vector<std::filesystem::path>& search_path() const {
    return search_path_;
  }

  /// Put `dirs` first in the search path (a configuration's run.plugin_path),
  /// with the same checks as the constructor's folders; `origin` names where
  /// they came from in the warnings. Folders already in the path are skipped.
  void PrependSearchFolders(const std::vector<std::filesystem::path>& dirs, const char* origin);

  /// Load one library file and check its descriptor. Throws PluginError.
  /// Libraries already loaded are returned from the cache.
  void LoadLibrary(const std::filesystem::path& path);

  /// Every class of every loadable library in the search path, for listings.
  /// Each library is first opened in a child process; those that fail to load
  /// or crash there are skipped and listed by ScanErrors(). Commands that run
  /// a configuration use Find, which opens only the libraries they name.
  /// A deque: references into it (held by RunConfig) stay valid as libraries are added.
  [[nodiscard]] const std::deque<ClassInfo>& Classes();
  [[nodiscard]] const std::vector<std::string>& ScanErrors();
  /// Folders and libraries skipped (missing, a file, relative, world-writable,
  /// crashed when probed), one line each; also printed to stderr as they occur.
  [[nodiscard]] const std::vector<std::string>& Warnings() const { return warnings_; }

  /// What a child process found in a library: its classes, or why it cannot be used.
  struct ProbeResult {
    std::vector<std::pair<std::string, std::string>> classes;  ///< (slot, name)
    std::string error;                                         ///< empty when usable
  };

  /// The class named `name` in `slot`. Throws PluginError(kNotFound) listing
  /// the directories searched and the classes found in that slot.
  [[nodiscard]] const ClassInfo& Find(const std::string& slot, const std::string& name);
  /// Find a class by name in any slot (for `beeloop plugins --describe`).
  [[nodiscard]] const ClassInfo& FindAnySlot(const std::string& name);

  /// The parameters `info` declares beyond `info.params` for these values of
  /// its string parameters (abi::ClassParamsHook); empty when its library has
  /// no hook. Throws PluginError(kClassParams) with the plugin's message.
  [[nodiscard]] static std::vector<ParamInfo> MoreParams(
      const ClassInfo& info, const std::vector<std::pair<std::string, std::string>>& strings);

  /// Create an instance of `name` implementing Interface (kSlot names the slot).
  template <typename Interface>
  [[nodiscard]] PluginPtr<Interface> Create(const std::string& name) {
    std::shared_ptr<Component> component = CreateComponent(Interface::kSlot, name);
    auto typed = std::dynamic_pointer_cast<Interface>(component);
    if (!typed) ThrowWrongSlot(Interface::kSlot, name);
    return typed;
  }

 private:
  /// A library file in the search path and the classes it names.
  struct LibraryEntry {
    std::filesystem::path path;  ///< canonical
    /// From the file's class index section; nullopt when it has none.
    std::optional<std::vector<std::pair<std::string, std::string>>> index;
    bool probed = false;
    ProbeResult probe;
  };

  void Warn(std::string message);
  /// Whether `dir` may be searched (exists, is a folder, not world-writable); warns if not.
  bool AcceptFolder(const std::filesystem::path& dir, const char* origin);
  /// List the libraries of every folder and read their class indexes (no dlopen).
  void Index();
  /// The classes a library names: its index, else a probe in a child process.
  /// nullptr when the probe failed.
  const std::vector<std::pair<std::string, std::string>>* IndexedClasses(LibraryEntry& library);
  void EnsureProbed(LibraryEntry& library, bool announce);
  /// Open every library (each probed in a child first), for listings.
  void Scan();
  std::shared_ptr<Component> CreateComponent(const std::string& slot, const std::string& name);
  [[noreturn]] void ThrowWrongSlot(const std::string& slot, const std::string& name);

  std::vector<std::filesystem::path> search_path_;
  std::vector<std::shared_ptr<PluginLibrary>> libraries_;
  std::deque<ClassInfo> classes_;
  std::vector<std::string> scan_errors_;
  std::vector<std::string> warnings_;
  std::vector<LibraryEntry> index_;
  bool indexed_ = false;
  bool scanned_ = false;
};

/// The folder of plugins that ships with this build or installation.
[[nodiscard]] std::filesystem::path BundledPluginDirectory();
/// Shared data (scenes, LUTs): BEELOOP_DATA_DIR, else share/beeloop next to lib/.
[[nodiscard]] std::filesystem::path DataDirectory();
/// Slot names in pipeline order: environment, sensor, flow, controller, plant
/// (kSlots in slots.hpp).
[[nodiscard]] const std::vector<std::string>& SlotNames();

}  // namespace beeloop
