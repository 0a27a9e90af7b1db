#include "plugin_scaffold.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <cctype>
#include <fstream>
#include <iostream>
#include <string_view>
#include <system_error>

#include "beeloop/core/config.hpp"
#include "beeloop/core/errors.hpp"
#include "beeloop/core/plugin_abi.hpp"
#include "beeloop/core/plugin_loader.hpp"
#include "beeloop/core/version.hpp"
#include "plugin_templates.hpp"  // generated from core/cli/templates/ at build time
#include "tool_support.hpp"

namespace beeloop::cli {
namespace fs = std::filesystem;

namespace {

/// Longest plugin name taken: long enough for any real name, short enough for
/// the class index (slot, name and two NULs in 120 bytes) and for file names.
constexpr std::size_t kMaxNameLength = 64;

/// Target names CMake keeps for itself: a plugin target of that name would not configure.
constexpr std::array<std::string_view, 11> kReservedTargetNames = {"all",
                                                                   "clean",
                                                                   "help",
                                                                   "install",
                                                                   "test",
                                                                   "package",
                                                                   "package_source",
                                                                   "rebuild_cache",
                                                                   "edit_cache",
                                                                   "install_strip",
                                                                   "list_install_components"};

std::string_view TemplateText(std::string_view name) {
  for (const auto& t : templates::kTemplates) {
    if (t.name == name) return t.text;
  }
  // Every name asked for is in core/CMakeLists.txt's list: a build defect.
  throw Error(fmt::format("beeloop plugin new: the template {} is not built in", name));
}

std::string ReplaceAll(std::string text, std::string_view from, std::string_view to) {
  for (std::size_t at = text.find(from); at != std::string::npos;
       at = text.find(from, at + to.size())) {
    text.replace(at, from.size(), to);
  }
  return text;
}

std::string Fill(std::string_view text, const ScaffoldRequest& request) {
  std::string out(text);
  out = ReplaceAll(std::move(out), "@NAME@", request.name);
  out = ReplaceAll(std::move(out), "@CLASS@", ClassNameOf(request.name));
  out = ReplaceAll(std::move(out), "@SLOT@", request.slot);
  out = ReplaceAll(std::move(out), "@VERSION@", fmt::format("{}.{}", kVersionMajor, kVersionMinor));
  return out;
}

/// `text` with its one `from` replaced by `to`; a template that no longer
/// holds `from` is a build defect, named, not a silently different file.
std::string ReplaceOnce(std::string text, const std::string& from, std::string_view to) {
  const std::size_t at = text.find(from);
  if (at == std::string::npos) {
    throw Error(fmt::format("beeloop plugin new: the config template has no '{}'", from));
  }
  return text.replace(at, from.size(), to);
}

/// `yaml` with the top-level section `key:` (its line and the indented lines
/// under it) replaced by `section`.
std::string ReplaceSection(const std::string& yaml, const std::string& key,
                           const std::string& section) {
  const std::string head = key + ":\n";
  const std::size_t begin = yaml.rfind("\n" + head);
  if (begin == std::string::npos) {
    throw Error(fmt::format("beeloop plugin new: the config template has no '{}' section", key));
  }
  std::size_t end = begin + 1 + head.size();
  while (end < yaml.size() && yaml[end] == ' ') {
    const std::size_t line_end = yaml.find('\n', end);
    end = line_end == std::string::npos ? yaml.size() : line_end + 1;
  }
  return yaml.substr(0, begin + 1) + section + yaml.substr(end);
}

void CheckName(const std::string& name) {
  const auto why = [&]() -> std::string {
    if (name.empty()) return "it is empty";
    if (name.size() > kMaxNameLength) {
      return fmt::format("it is {} characters long, at most {} are taken", name.size(),
                         kMaxNameLength);
    }
    if (!(name[0] >= 'a' && name[0] <= 'z')) return "it must start with a lower-case letter";
    for (char c : name) {
      if (!((c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '_')) {
        return fmt::format("'{}' is not a lower-case letter, a digit or '_'",
                           std::isprint(static_cast<unsigned char>(c))
                               ? std::string(1, c)
                               : fmt::format("\\x{:02x}", static_cast<unsigned char>(c)));
      }
    }
    if (std::find(kReservedTargetNames.begin(), kReservedTargetNames.end(), name) !=
        kReservedTargetNames.end()) {
      return "CMake reserves it as a target name";
    }
    return {};
  }();
  if (!why.empty()) {
    throw ConfigError(fmt::format(
        "beeloop plugin new: NAME '{}' is not a plugin name: {}; expected a lower-case "
        "identifier such as my_flow (letters a-z, digits and '_', starting with a letter), the "
        "name YAML will use",
        EchoText(name), why));
  }
}

void CheckSlot(const std::string& slot) {
  const auto& slots = SlotNames();
  if (std::find(slots.begin(), slots.end(), slot) == slots.end()) {
    throw ConfigError(fmt::format("beeloop plugin new: unknown slot '{}'; expected one of {}",
                                  EchoText(slot), fmt::join(slots, ", ")));
  }
}

void CheckFolder(const fs::path& dir, bool force) {
  std::error_code ec;
  const fs::file_status status = fs::status(dir, ec);
  if (status.type() == fs::file_type::not_found) return;
  if (ec) {
    throw ConfigError(
        fmt::format("beeloop plugin new: cannot use {}: {}", dir.string(), ec.message()));
  }
  if (!fs::is_directory(status)) {
    throw ConfigError(
        fmt::format("beeloop plugin new: {} exists and is not a folder", dir.string()));
  }
  if (!force && !fs::is_empty(dir, ec)) {
    throw ConfigError(fmt::format(
        "beeloop plugin new: {} is not empty; give an empty or new folder with -o, or --force to "
        "write the project's files into it (files of the same names are replaced)",
        dir.string()));
  }
}

void WriteText(const fs::path& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out << text;
  out.close();
  if (!out) throw Error(fmt::format("beeloop plugin new: cannot write {}", path.string()));
}

}  // namespace

std::string ClassNameOf(const std::string& plugin_name) {
  std::string out;
  bool upper = true;
  for (char c : plugin_name) {
    if (c == '_') {
      upper = true;
      continue;
    }
    out += upper ? static_cast<char>(std::toupper(static_cast<unsigned char>(c))) : c;
    upper = false;
  }
  return out;
}

std::vector<fs::path> WritePluginScaffold(const ScaffoldRequest& request) {
  CheckSlot(request.slot);
  if (request.python && request.slot != "controller" && request.slot != "flow") {
    throw ConfigError(fmt::format(
        "beeloop plugin new: --python makes a controller or a flow class; found --slot {} (write "
        "a C++ plugin for it: leave out --python)",
        EchoText(request.slot)));
  }
  CheckName(request.name);
  const fs::path dir = request.output_dir.empty() ? fs::path(request.name) : request.output_dir;
  CheckFolder(dir, request.force);
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) {
    throw ConfigError(
        fmt::format("beeloop plugin new: cannot create {}: {}", dir.string(), ec.message()));
  }

  const std::string& name = request.name;
  std::string config = Fill(TemplateText("config.yaml.in"), request);
  std::vector<std::pair<fs::path, std::string>> files;
  if (request.python) {
    // Nothing to build: the class is imported from the working folder.
    config = ReplaceOnce(std::move(config),
                         "  plugin_path: [build]  # relative to this file: where `cmake -B build` "
                         "puts " +
                             name + ".so\n",
                         "");
    config = ReplaceOnce(
        std::move(config), "#   beeloop plugins --describe " + name + "  # its parameters\n",
        "#   (run from this folder: Python imports " + name + ".py from the working folder)\n");
    config = ReplaceSection(
        config, request.slot,
        fmt::format("{}:\n  plugin: python  # a class written in Python (docs/python.md)\n"
                    "  module: {}\n  class: {}\n",
                    request.slot, name, ClassNameOf(name)));
    files = {
        {name + ".py", Fill(TemplateText(request.slot + ".py.in"), request)},
        {"test_" + name + ".py", Fill(TemplateText(request.slot + "_test.py.in"), request)},
        {name + ".yaml", config},
        {".gitignore", "runs/\n__pycache__/\n"},
    };
  } else {
    config = ReplaceSection(
        config, request.slot,
        fmt::format("{}:\n  plugin: {}  # its parameters: beeloop plugins --describe {}\n",
                    request.slot, name, name));
    files = {
        {"CMakeLists.txt", Fill(TemplateText("CMakeLists.txt.in"), request)},
        {name + ".cpp", Fill(TemplateText(request.slot + ".cpp.in"), request)},
        {name + "_test.cpp", Fill(TemplateText(request.slot + "_test.cpp.in"), request)},
        {name + ".yaml", config},
        {".gitignore", "build/\nruns/\n"},
    };
  }
  std::vector<fs::path> written;
  for (const auto& [file, text] : files) {
    WriteText(dir / file, text);
    written.push_back(dir / file);
  }
  return written;
}

PluginCommand::PluginCommand(CLI::App& app) {
  plugin_ = app.add_subcommand("plugin", "Make a plugin project: `beeloop plugin new --help`");
  plugin_->require_subcommand(1);
  new_ = plugin_->add_subcommand(
      "new",
      "Write a plugin project for one slot that builds against the installed package, with a "
      "unit test and a config that runs it in the hover job");
  new_->add_option("--slot", request_->slot, "environment, sensor, flow, controller or plant")
      ->required();
  new_->add_option("name", request_->name,
                   "The plugin's name as YAML spells it (lower case, e.g. my_flow)")
      ->required();
  new_->add_option("-o,--output", request_->output_dir, "Project folder (default: ./NAME)");
  new_->add_flag("--force", request_->force,
                 "Write into a folder that is not empty (replacing files of the same names)");
  new_->add_flag("--python", request_->python,
                 "A class written in Python for the `python` plugin (controller or flow slot), "
                 "with a pytest test: nothing to build");
}

int PluginCommand::Run() const {
  const std::vector<fs::path> files = WritePluginScaffold(*request_);
  const fs::path dir = files.front().parent_path();
  // An installed beeloop knows its prefix; a build tree has no package to point at.
  const fs::path prefix = SelfDirectory().parent_path();
  std::error_code ec;
  const bool installed =
      fs::exists(prefix / "lib" / "cmake" / "beeloop" / "beeloopConfig.cmake", ec);
  std::cout << fmt::format("{} plugin '{}' written to {}:\n", request_->slot, request_->name,
                           dir.string());
  for (const fs::path& f : files) std::cout << "  " << f.filename().string() << "\n";
  if (request_->python) {
    std::cout << fmt::format(
        "next:\n"
        "  cd {}\n"
        "  python3 -m pytest\n"
        "  beeloop run {}.yaml\n",
        dir.string(), request_->name);
    return kExitOk;
  }
  std::cout << fmt::format(
      "next:\n"
      "  cd {}\n"
      "  cmake -S . -B build -G Ninja -DCMAKE_PREFIX_PATH={} && cmake --build build\n"
      "  ctest --test-dir build\n"
      "  beeloop run {}.yaml\n",
      dir.string(), installed ? prefix.string() : std::string("<beeloop install prefix>"),
      request_->name);
  return kExitOk;
}

}  // namespace beeloop::cli
