#pragma once
/// What the command-line tools (`beeloop`, `beeloop-sweep`) share: exit codes,
/// where the running executable is, and running the bundled Python scripts.
/// Internal to the tools; not installed.

#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <iostream>
#include <string>
#include <utility>
#include <vector>

#include "beeloop/core/errors.hpp"
#include "beeloop/core/parameters.hpp"
#include "beeloop/core/plugin_loader.hpp"

extern char** environ;

namespace beeloop::cli {

/// Exit codes: success, a run or a tool that failed, bad input (a config error).
inline constexpr int kExitOk = 0;
inline constexpr int kExitFailed = 1;
inline constexpr int kExitBadInput = 2;

/// The folder of the running executable: sibling tools (`beeloop-NAME`) live there.
inline std::filesystem::path SelfDirectory() {
  std::error_code ec;
  return std::filesystem::read_symlink("/proc/self/exe", ec).parent_path();
}

/// What runs the Python scripts: $BEELOOP_PYTHON, else Debian's /usr/bin/python3
/// (it carries python3-matplotlib; a pyenv shim first on PATH may not), else
/// python3 from PATH.
inline std::string PythonInterpreter() {
  if (const char* python = std::getenv("BEELOOP_PYTHON")) return python;
  return std::filesystem::exists("/usr/bin/python3") ? "/usr/bin/python3" : "python3";
}

/// The programs' choice of llvmpipe threads (libraries never change the
/// environment): LP_NUM_THREADS=0 unless the user has set it. At the sensor's
/// frame sizes llvmpipe's worker threads cost more than they give, and with
/// none a frame's CPU time is its cost; the rendered bytes are the same either
/// way. Mesa reads the variable when the first EGL display starts, so a
/// program calls this first thing in main (docs/environment.md, "Threads").
inline void DefaultToOneRenderThread() { ::setenv("LP_NUM_THREADS", "0", /*overwrite=*/0); }

/// Runs `share/beeloop/python/<script>` with `args` and waits. An argument
/// vector, not a shell line: run folders may hold any character. Returns false
/// (and says why in `why`) if the script is missing, cannot start or fails;
/// `exit_status`, when given, receives the script's exit status (2: the
/// script said its input was bad, in one line of its own).
inline bool RunPythonScript(const std::string& script, const std::vector<std::string>& args,
                            std::string* why, int* exit_status = nullptr) {
  const std::filesystem::path path = DataDirectory() / "python" / script;
  if (!std::filesystem::exists(path)) {
    *why = "script not found at " + path.string();
    return false;
  }
  const std::string interpreter = PythonInterpreter();
  std::vector<std::string> all = {interpreter, path.string()};
  all.insert(all.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (auto& a : all) argv.push_back(a.data());
  argv.push_back(nullptr);
  pid_t pid = 0;
  if (posix_spawnp(&pid, interpreter.c_str(), nullptr, nullptr, argv.data(), environ) != 0) {
    *why = "cannot start " + interpreter;
    return false;
  }
  int status = 0;
  while (waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  if (exit_status != nullptr) *exit_status = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) {
    // The scripts say what was wrong themselves (a missing file, no matplotlib).
    *why = WIFEXITED(status) ? interpreter + " " + path.string() + " failed with exit status " +
                                   std::to_string(WEXITSTATUS(status))
                             : interpreter + " " + path.string() + " was killed by signal " +
                                   std::to_string(WTERMSIG(status));
    return false;
  }
  return true;
}

/// Flushes standard output and returns `rc`, or kExitFailed (with a message)
/// if anything written there was lost: `beeloop plugins > /dev/full` must
/// not exit 0.
inline int CheckedStdout(int rc) {
  std::cout.flush();
  errno = 0;
  if (!std::cout || std::fflush(stdout) != 0 || std::ferror(stdout) != 0) {
    const int err = errno;
    std::cerr << "error: cannot write to standard output"
              << (err != 0 ? std::string(": ") + std::strerror(err) : std::string()) << "\n";
    return rc == kExitOk ? kExitFailed : rc;
  }
  return rc;
}

/// Runs a tool's body and turns what it throws into one line on stderr and an
/// exit code: bad input (a configuration, a parameter, an unknown plugin or one
/// that refuses its parameters) is kExitBadInput, anything else kExitFailed.
template <typename Body>
int RunWithExitCodesUnchecked(Body&& body) {
  try {
    return body();
  } catch (const ConfigError& e) {
    std::cerr << "error: " << e.what() << "\n";
    return kExitBadInput;
  } catch (const ParameterError& e) {
    std::cerr << "error: parameter '" << e.key() << "': " << e.what() << "\n";
    return kExitBadInput;
  } catch (const PluginError& e) {
    std::cerr << "error: " << e.what() << "\n";
    return e.kind() == PluginError::Kind::kNotFound ||
                   e.kind() == PluginError::Kind::kConfigureFailed
               ? kExitBadInput
               : kExitFailed;
  } catch (const std::exception& e) {
    std::cerr << "error: " << e.what() << "\n";
    return kExitFailed;
  }
}

/// Runs the tool's body with the exit-code policy above and the stdout check.
template <typename Body>
int RunWithExitCodes(Body&& body) {
  return CheckedStdout(RunWithExitCodesUnchecked(std::forward<Body>(body)));
}

/// Names a tool as its users type it ("beeloop sweep", not the beeloop-sweep
/// binary that `beeloop` runs), so that its usage line says so, and starts its
/// command-line errors with "error:" as every other error of the tools.
inline void NameTool(CLI::App& app, const std::string& name) {
  app.name(name);
  app.failure_message([](const CLI::App* a, const CLI::Error& e) {
    return "error: " + CLI::FailureMessage::simple(a, e);
  });
}

}  // namespace beeloop::cli
