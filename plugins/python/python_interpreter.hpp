#pragma once
// The Python side of the `python` plugins: the interpreter they run in, the
// class a configuration names, and Python's errors as beeloop's.

#include <pybind11/pybind11.h>

#include <string>
#include <utility>
#include <vector>

#include "beeloop/core/parameters.hpp"

namespace beeloop::python_plugin {

namespace py = pybind11;

/// Makes sure an interpreter runs and this thread may take its lock: the
/// host's when a Python process loaded beeloop (the `beeloop` package), else
/// one of the plugin's own, started once per process and never finalised
/// (extension modules such as numpy cannot be unloaded). Its own runs with
/// Python's signal handlers left out, so that Ctrl-C stays the command
/// line's, and with the lock released between calls.
void EnsureInterpreter();

/// A Python object held from C++: its reference is dropped under the
/// interpreter lock, or left when the interpreter is already gone (a host
/// that exits while a plugin instance lives).
class Held {
 public:
  Held() = default;
  explicit Held(py::object object) : object_(std::move(object)) {}
  ~Held();
  Held(const Held&) = delete;
  Held& operator=(const Held&) = delete;
  Held& operator=(py::object object);

  [[nodiscard]] const py::object& get() const { return object_; }
  [[nodiscard]] explicit operator bool() const { return static_cast<bool>(object_); }

 private:
  void Drop();
  py::object object_;
};

/// What `module`, `class` and `python_path` name.
struct ClassRef {
  std::string module;
  std::string class_name;
  std::string python_path;  ///< colon-separated folders

  [[nodiscard]] std::string QualifiedName() const { return module + "." + class_name; }
};

/// The class, imported after putting `python_path` first on sys.path. Needs
/// the lock. Throws beeloop::Error with "module: ..." or "class: ..." first.
[[nodiscard]] py::object ImportClass(const ClassRef& ref);

/// The pending Python error's traceback, as Python prints it (no final line break).
[[nodiscard]] std::string FormatTraceback(py::error_already_set& error);

/// The values of `keys` (the class's own parameters, not module, class or
/// python_path) as a dict for the class's configure().
[[nodiscard]] py::dict ParametersToDict(const ParameterSet& params,
                                        const std::vector<std::string>& keys);

}  // namespace beeloop::python_plugin
