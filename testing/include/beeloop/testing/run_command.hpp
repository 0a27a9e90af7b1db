#pragma once
/// Runs a program through the shell the way a user types it, for tests of the
/// command-line tools (exit codes and messages are their interface).

#include <sys/wait.h>

#include <array>
#include <cerrno>
#include <cstddef>
#include <cstdio>  // also declares POSIX popen and pclose
#include <cstring>
#include <filesystem>
#include <stdexcept>
#include <string>

namespace beeloop::testing {

/// Which of the program's output streams RunCommand returns; the other goes to
/// /dev/null.
enum class Capture {
  kStdoutAndStderr,  ///< both, interleaved as a terminal would show them
  kStderr,           ///< only the diagnostics, so the checks do not see normal output
};

struct CommandResult {
  int exit_code;       ///< the program's exit status; -1 if it did not exit (a signal)
  std::string output;  ///< the captured stream(s), see Capture
};

/// Runs `'program' args` with /bin/sh and waits for it. `args` is shell text:
/// quote paths in it that may hold spaces. The program's path is quoted here.
inline CommandResult RunCommand(const std::filesystem::path& program, const std::string& args,
                                Capture capture = Capture::kStdoutAndStderr) {
  // "2>&1 >/dev/null" points stderr at the pipe first, then stdout at /dev/null.
  const char* redirect = capture == Capture::kStderr ? " 2>&1 >/dev/null" : " 2>&1";
  // Appended piece by piece: GCC 12 warns falsely (-Wrestrict) on "'" + string.
  std::string command = "'";
  command.append(program.string()).append("' ").append(args).append(redirect);
  FILE* pipe = ::popen(command.c_str(), "r");
  if (pipe == nullptr) {
    throw std::runtime_error("cannot run " + command + ": " + std::strerror(errno));
  }
  CommandResult result{-1, {}};
  std::array<char, 4096> buffer{};
  std::size_t count = 0;
  while ((count = std::fread(buffer.data(), 1, buffer.size(), pipe)) > 0) {
    result.output.append(buffer.data(), count);
  }
  const int status = ::pclose(pipe);
  if (status != -1 && WIFEXITED(status)) result.exit_code = WEXITSTATUS(status);
  return result;
}

}  // namespace beeloop::testing
