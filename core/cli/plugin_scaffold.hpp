#pragma once
/// `beeloop plugin new --slot SLOT NAME [-o DIR] [--force]`: a plugin project
/// for one of the five slots that builds against the installed package and
/// passes its test as generated (docs/writing-plugins.md). The templates are
/// compiled into the binary (core/cli/templates/), so the command needs no
/// data folder. Internal to the CLI; not installed.

#include <CLI/CLI.hpp>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

namespace beeloop::cli {

/// What `plugin new` was asked for.
struct ScaffoldRequest {
  std::string slot;  ///< one of SlotNames()
  std::string name;  ///< the plugin's YAML name, also its library, target and file names
  std::filesystem::path output_dir;  ///< empty: ./NAME
  bool force = false;                ///< write into a folder that is not empty
  /// A Python class for the `python` plugin (controller and flow slots):
  /// NAME.py, test_NAME.py (pytest), NAME.yaml and .gitignore, nothing to build.
  bool python = false;
};

/// The class name made from a plugin name: "my_flow" -> "MyFlow".
[[nodiscard]] std::string ClassNameOf(const std::string& plugin_name);

/// Writes the project (CMakeLists.txt, NAME.cpp, NAME_test.cpp, NAME.yaml,
/// .gitignore; with `python`, NAME.py, test_NAME.py, NAME.yaml, .gitignore)
/// and returns the files written, in that order. Throws
/// ConfigError (exit 2) for an unknown slot (listing the five), a name that is
/// not a lower-case identifier, or a folder that is a file or, without
/// `force`, not empty; Error when a file cannot be written. The same request
/// writes the same bytes.
std::vector<std::filesystem::path> WritePluginScaffold(const ScaffoldRequest& request);

/// The `plugin` command and its `new` subcommand, registered on `app`.
class PluginCommand {
 public:
  explicit PluginCommand(CLI::App& app);
  /// Whether the command line named `plugin`.
  [[nodiscard]] bool selected() const { return plugin_->parsed(); }
  /// Runs what was parsed; returns the exit code.
  int Run() const;

 private:
  CLI::App* plugin_ = nullptr;
  CLI::App* new_ = nullptr;
  std::shared_ptr<ScaffoldRequest> request_ = std::make_shared<ScaffoldRequest>();
};

}  // namespace beeloop::cli
