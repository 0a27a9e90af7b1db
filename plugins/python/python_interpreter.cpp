#include "python_interpreter.hpp"

#include <dlfcn.h>
#include <fmt/format.h>
#include <pybind11/embed.h>
#include <pybind11/stl.h>

#include <filesystem>
#include <mutex>

#include "beeloop/core/errors.hpp"

namespace beeloop::python_plugin {
namespace {

/// The folder this plugin library lies in.
std::filesystem::path PluginFolder() {
  Dl_info info{};
  if (dladdr(reinterpret_cast<void*>(&PluginFolder), &info) == 0 || info.dli_fname == nullptr) {
    return {};
  }
  std::error_code ec;
  return std::filesystem::weakly_canonical(info.dli_fname, ec).parent_path();
}

/// The `beeloop` package beside this plugin (the build tree's python/ or the
/// install tree's lib/python3/dist-packages), appended to sys.path so that
/// `beeloop.plugin` imports in a bare interpreter with no PYTHONPATH.
void AddBundledPackage() {
  const std::filesystem::path here = PluginFolder();  // lib/beeloop/plugins
  py::list path = py::module_::import("sys").attr("path");
  for (const auto& candidate : {here / "../../../python", here / "../../python3/dist-packages"}) {
    std::error_code ec;
    const std::filesystem::path folder = std::filesystem::weakly_canonical(candidate, ec);
    if (ec || !std::filesystem::exists(folder / "beeloop" / "__init__.py", ec)) continue;
    const py::str entry(folder.string());
    if (!path.contains(entry)) path.append(entry);
  }
}

}  // namespace

void EnsureInterpreter() {
  static std::once_flag once;
  std::call_once(once, [] {
    if (Py_IsInitialized() != 0) return;  // a Python process hosts beeloop
    // The loader opens plugins RTLD_LOCAL, so libpython's symbols would be
    // invisible to the extension modules Python opens (numpy's): make them global.
    (void)dlopen(BEELOOP_LIBPYTHON_SONAME, RTLD_NOW | RTLD_NOLOAD | RTLD_GLOBAL);
    // No signal handlers: SIGINT stays the command line's (a clean interrupt).
    // sys.path[0] is then '' (the working folder), as for `python3 -c`.
    py::initialize_interpreter(/*init_signal_handlers=*/false);
    AddBundledPackage();
    // Every call takes the lock with gil_scoped_acquire, as under a host.
    (void)PyEval_SaveThread();
  });
}

Held::~Held() { Drop(); }

Held& Held::operator=(py::object object) {
  Drop();
  object_ = std::move(object);
  return *this;
}

void Held::Drop() {
  if (!object_) return;
  if (Py_IsInitialized() == 0) {
    (void)object_.release();  // the interpreter is gone, and its objects with it
    return;
  }
  const py::gil_scoped_acquire lock;
  object_ = py::object();
}

std::string FormatTraceback(py::error_already_set& error) {
  std::string text;
  try {
    const py::list lines =
        py::module_::import("traceback")
            .attr("format_exception")(error.type(), error.value(), error.trace());
    for (const auto& line : lines) text += line.cast<std::string>();
  } catch (const std::exception&) {
    text = error.what();
  }
  while (!text.empty() && text.back() == '\n') text.pop_back();
  return text;
}

py::object ImportClass(const ClassRef& ref) {
  py::module_ sys = py::module_::import("sys");
  py::list path = sys.attr("path");
  // Put python_path's folders first, in their order, each once.
  std::vector<std::string> folders;
  std::size_t start = 0;
  while (start <= ref.python_path.size()) {
    std::size_t colon = ref.python_path.find(':', start);
    if (colon == std::string::npos) colon = ref.python_path.size();
    if (colon > start) {
      std::error_code ec;
      folders.push_back(
          std::filesystem::absolute(ref.python_path.substr(start, colon - start), ec).string());
    }
    start = colon + 1;
  }
  for (auto it = folders.rbegin(); it != folders.rend(); ++it) {
    const py::str entry(*it);
    if (!path.contains(entry)) path.insert(0, entry);
  }
  py::module_ module;
  try {
    module = py::module_::import(ref.module.c_str());
  } catch (py::error_already_set& e) {
    throw Error(fmt::format("module: cannot import '{}':\n{}", ref.module, FormatTraceback(e)));
  }
  if (!py::hasattr(module, ref.class_name.c_str())) {
    throw Error(fmt::format("class: module '{}' ({}) has no attribute '{}'", ref.module,
                            py::hasattr(module, "__file__")
                                ? py::str(module.attr("__file__")).cast<std::string>()
                                : std::string("built in"),
                            ref.class_name));
  }
  py::object cls = module.attr(ref.class_name.c_str());
  if (!PyType_Check(cls.ptr())) {
    throw Error(fmt::format("class: '{}' is a {}, not a class", ref.QualifiedName(),
                            py::str(py::type::of(cls).attr("__name__")).cast<std::string>()));
  }
  return cls;
}

py::dict ParametersToDict(const ParameterSet& params, const std::vector<std::string>& keys) {
  py::dict out;
  for (const std::string& key : keys) {
    const ParamValue& value = params.values().at(key);
    std::visit([&](const auto& v) { out[py::str(key)] = py::cast(v); }, value);
  }
  return out;
}

}  // namespace beeloop::python_plugin
