#pragma once
/// Typed errors. Every error message says what was expected and what was
/// found, and where (file:line:column, plugin, key) when that is known.

#include <stdexcept>
#include <string>

namespace beeloop {

// Errors cross plugin boundaries: default visibility keeps one type identity
// even in plugins built with -fvisibility=hidden.
#define BEELOOP_EXPORT __attribute__((visibility("default")))

/// Base of all beeloop errors.
class BEELOOP_EXPORT Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// A plugin library or class could not be found, loaded or instantiated.
class BEELOOP_EXPORT PluginError : public Error {
 public:
  enum class Kind {
    kNotFound,         ///< no plugin with that name in the search path
    kLoadFailed,       ///< dlopen failed (missing symbol, not a shared object...)
    kMissingHook,      ///< the library does not export beeloop_plugin_descriptor
    kAbiMismatch,      ///< ABI version, descriptor layout, framework or library id differs
    kCreateFailed,     ///< the class constructor threw
    kWrongSlot,        ///< the class does not implement the slot it claims
    kConfigureFailed,  ///< the instance threw from Configure
    kClassParams,      ///< the class could not declare its parameters (ClassParamsHook)
  };
  PluginError(Kind kind, const std::string& message) : Error(message), kind_(kind) {}
  [[nodiscard]] Kind kind() const { return kind_; }

 private:
  Kind kind_;
};

/// A configuration file or override is malformed. The message starts with
/// `file:line:column:` when the location is known.
class BEELOOP_EXPORT ConfigError : public Error {
 public:
  using Error::Error;
};

/// A plugin rejects the value of one of its parameters. Throw it from
/// DoConfigure; the framework adds the plugin name and the file location.
class BEELOOP_EXPORT ParameterError : public Error {
 public:
  ParameterError(std::string key, const std::string& message)
      : Error(message), key_(std::move(key)) {}
  [[nodiscard]] const std::string& key() const { return key_; }

 private:
  std::string key_;
};

/// A component was used out of its lifecycle order (e.g. Step before Start).
class BEELOOP_EXPORT LifecycleError : public Error {
 public:
  using Error::Error;
};

}  // namespace beeloop
