#pragma once
/// A fresh temporary folder that a test owns and that is removed after it.

#include <stdlib.h>  // mkdtemp (POSIX)

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <stdexcept>
#include <string>
#include <string_view>
#include <system_error>

#include "beeloop/testing/files.hpp"

namespace beeloop::testing {

/// Creates `<temp>/beeloop_<tag>_XXXXXX` with mkdtemp and removes it, with
/// everything in it, on destruction. mkdtemp picks a name no one else holds:
/// ctest runs each test in its own process, and engineers sharing a machine run
/// suites side by side, so a name built from the pid or the test name alone can
/// be taken by another run, which would then read or delete this one's files.
class TempDir final {
 public:
  explicit TempDir(std::string_view tag) {
    std::string name =
        (std::filesystem::temp_directory_path() / ("beeloop_" + std::string(tag) + "_XXXXXX"))
            .string();
    if (::mkdtemp(name.data()) == nullptr) {
      throw std::runtime_error("cannot create a temporary folder " + name + ": " +
                               std::strerror(errno));
    }
    path_ = name;
  }
  ~TempDir() {
    std::error_code ignored;  // a destructor must not throw; a leftover folder is harmless
    std::filesystem::remove_all(path_, ignored);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  TempDir(TempDir&&) = delete;
  TempDir& operator=(TempDir&&) = delete;

  const std::filesystem::path& path() const { return path_; }
  /// `dir / "name"` reads like the path it stands for.
  std::filesystem::path operator/(const std::filesystem::path& name) const { return path_ / name; }
  /// Writes `bytes` to `name` in this folder (WriteFile) and returns its path.
  std::filesystem::path Write(const std::filesystem::path& name, std::string_view bytes) const {
    return WriteFile(path_ / name, bytes);
  }

 private:
  std::filesystem::path path_;
};

}  // namespace beeloop::testing
