#pragma once
/// The binary interface between the framework and a plugin library.
///
/// Only plain C data crosses this boundary. Each plugin `.so` exports one
/// function with C linkage, `beeloop_plugin_descriptor`, that returns a
/// PluginDescriptor. The loader checks the ABI version, the descriptor's size
/// and alignment, the framework version and the C++ standard library before it
/// touches anything else. Bump kAbiVersion (and the inline namespace) whenever
/// a struct below changes.

#include <cstddef>
#include <cstdint>

namespace beeloop::abi {
inline namespace v1 {

inline constexpr std::uint32_t kAbiVersion = 1;

/// Parameter types a plugin can declare.
enum class ParamType : std::uint32_t {
  kBool = 1,
  kInt = 2,
  kDouble = 3,
  kString = 4,
  kDoubleList = 5,
};

/// One declared parameter. Declared once, in the plugin; the framework uses it
/// to validate YAML, print `beeloop plugins --describe` and write the
/// configuration reference.
struct ParamSpec {
  /// YAML key, snake_case with a unit suffix; `group.key` puts it in the
  /// sub-section `group` (written `group: {key: VALUE}`).
  const char* name;
  ParamType type;
  const char* unit;           ///< "m", "deg", "Hz", "" for none
  const char* default_value;  ///< YAML text of the default; nullptr = required
  double min;                 ///< inclusive lower bound (numbers, list items); NaN = none
  double max;                 ///< inclusive upper bound; NaN = none
  const char* choices;        ///< "a|b|c" for a string enumeration; nullptr = any string
  const char* doc;            ///< one line
};

/// Function that creates an instance. Returns a `beeloop::Component*` as
/// void*, or nullptr after writing a NUL-terminated message into `error`.
using CreateFn = void* (*)(char* error, std::size_t error_size);
/// Function that destroys an instance made by the matching CreateFn.
using DestroyFn = void (*)(void* instance);

/// One loadable class.
struct ClassDescriptor {
  const char* slot;     ///< "sensor", "flow", "controller", "plant", "environment"
  const char* name;     ///< as YAML spells it, e.g. "virtual_firefly"
  const char* summary;  ///< one line for `beeloop plugins`
  const ParamSpec* params;
  std::uint32_t param_count;
  std::uint32_t requires_real_time;  ///< nonzero for hardware: the run is paced to wall time
  CreateFn create;
  DestroyFn destroy;
};

struct PluginDescriptor {
  std::uint32_t abi_version;
  std::uint32_t descriptor_size;   ///< sizeof(PluginDescriptor) as the plugin saw it
  std::uint32_t descriptor_align;  ///< alignof(PluginDescriptor)
  std::uint32_t class_descriptor_size;
  const char* framework_version;  ///< e.g. "0.1.0"
  const char* compiler_id;        ///< e.g. "gcc 12.2.0"
  const char* stdlib_id;          ///< e.g. "libstdc++ 12"
  const ClassDescriptor* classes;
  std::uint32_t class_count;
};

using DescriptorHook = const PluginDescriptor* (*)();

/// Optional, one per library: the parameters a class declares once the values
/// of its string parameters are known, beyond those of its ClassDescriptor. A
/// class written in another language (a Python class, which its module
/// declares) has them. The loader calls it while it validates a section:
/// first the ClassDescriptor's parameters (keys it does not know are left for
/// this hook), then this hook with those string values by name, then the whole
/// section against both lists, so that the class's own keys get the checks and
/// messages every parameter gets. Returns 0 and sets `params` and
/// `param_count` (the array stays valid while the library is loaded), or
/// nonzero after writing a NUL-terminated message into `error`; a message
/// that starts with one of the given keys and ": " is reported at that key's
/// line. Libraries without it declare only their ClassDescriptor's parameters.
using ClassParamsHook = std::int32_t (*)(const char* slot, const char* name,
                                         const char* const* keys, const char* const* values,
                                         std::uint32_t count, const ParamSpec** params,
                                         std::uint32_t* param_count, char* error,
                                         std::size_t error_size);

/// A record in the library file that names one class without running any of
/// its code. BEELOOP_REGISTER_CLASS places one per class in the ELF section
/// kClassIndexSection; the loader reads that section from the file and opens
/// only the libraries whose classes a command needs, so a broken library that
/// nothing names (a crashing constructor, a wild descriptor) harms no command.
/// Libraries without the section (hand-written descriptors) are probed in a
/// child process instead. The same idea as Qt's plugin metadata section.
struct ClassIndexEntry {
  char magic[8];   ///< kClassIndexMagic, NUL-padded
  char text[120];  ///< "SLOT\0NAME\0", NUL-padded
};
static_assert(sizeof(ClassIndexEntry) == 128);

}  // namespace v1

/// Section name: a C identifier, so that GNU ld keeps it like any named section.
inline constexpr const char* kClassIndexSection = "beeloop_class_index";
inline constexpr char kClassIndexMagic[8] = {'B', 'L', 'C', 'L', 'S', '0', '1', '\0'};

/// The index record for class `name` of `slot`, built at compile time.
constexpr ClassIndexEntry MakeClassIndexEntry(const char* slot, const char* name) {
  ClassIndexEntry entry{};
  for (int i = 0; i < 8; ++i) entry.magic[i] = kClassIndexMagic[i];
  int n = 0;
  for (const char* c = slot; *c != '\0'; ++c) entry.text[n++] = *c;
  entry.text[n++] = '\0';
  for (const char* c = name; *c != '\0'; ++c) entry.text[n++] = *c;
  entry.text[n] = '\0';
  return entry;
}

/// True when slot and name fit one ClassIndexEntry (checked by the macro).
constexpr bool FitsClassIndex(const char* slot, const char* name) {
  int n = 0;
  while (slot[n] != '\0') ++n;
  int m = 0;
  while (name[m] != '\0') ++m;
  return n + m + 2 <= static_cast<int>(sizeof(ClassIndexEntry::text));
}

/// Name of the hook every plugin library exports.
inline constexpr const char* kDescriptorHookName = "beeloop_plugin_descriptor";
/// Name of the optional ClassParamsHook.
inline constexpr const char* kClassParamsHookName = "beeloop_plugin_class_params";

#define BEELOOP_STRINGIFY_INNER(x) #x
#define BEELOOP_STRINGIFY(x) BEELOOP_STRINGIFY_INNER(x)

/// Compiler id compiled into both sides; they must agree on the major version.
#if defined(__clang__)
inline constexpr const char* kCompilerId = "clang " BEELOOP_STRINGIFY(__clang_major__);
#elif defined(__GNUC__)
inline constexpr const char* kCompilerId = "gcc " BEELOOP_STRINGIFY(__GNUC__);
#else
inline constexpr const char* kCompilerId = "unknown";
#endif

/// Standard library id: objects of std:: types cross the plugin boundary, so
/// both sides must use the same library (and ABI generation).
#if defined(_LIBCPP_VERSION)
inline constexpr const char* kStdlibId = "libc++ " BEELOOP_STRINGIFY(_LIBCPP_VERSION);
#elif defined(__GLIBCXX__)
inline constexpr const char* kStdlibId =
    "libstdc++ cxx11abi=" BEELOOP_STRINGIFY(_GLIBCXX_USE_CXX11_ABI);
#else
inline constexpr const char* kStdlibId = "unknown";
#endif

}  // namespace beeloop::abi
