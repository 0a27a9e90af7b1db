#pragma once
/// Shared by the libFuzzer targets in tests/fuzz (docs/fuzzing.md): a private
/// scratch folder for the parsers that only take a path, and the one way a
/// target reports a finding that is not a crash (an exception the parser does
/// not document, or a broken round trip).

#include <cxxabi.h>
#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <fstream>
#include <memory>
#include <string>
#include <string_view>
#include <system_error>
#include <typeinfo>

namespace beeloop::fuzz {

/// The fuzzer's bytes as text (the parsers take std::string).
inline std::string Text(const std::uint8_t* data, std::size_t size) {
  return std::string(reinterpret_cast<const char*>(data), size);
}

/// Prints why and aborts: libFuzzer keeps the input as crash-<sha1> and the
/// runner fails. Used for everything that is not a documented outcome.
[[noreturn]] inline void Finding(const std::string& what) {
  std::fprintf(stderr, "==beeloop-fuzz== FINDING: %s\n", what.c_str());
  std::fflush(stderr);
  std::abort();
}

/// Finding() for an exception the parser does not document, naming its type.
[[noreturn]] inline void UndocumentedException(const std::exception& e) {
  int status = 0;
  const char* mangled = typeid(e).name();
  std::unique_ptr<char, void (*)(void*)> name(
      ::abi::__cxa_demangle(mangled, nullptr, nullptr, &status), std::free);
  Finding(std::string("undocumented exception ") + (status == 0 ? name.get() : mangled) + ": " +
          e.what());
}

/// A folder of its own under TMPDIR for the whole fuzzing process, removed at
/// exit; several targets (or several jobs of one) never share files.
class ScratchDir {
 public:
  ScratchDir() {
    std::string pattern = (std::filesystem::temp_directory_path() / "beeloop-fuzz-XXXXXX").string();
    if (::mkdtemp(pattern.data()) == nullptr) Finding("mkdtemp failed under TMPDIR");
    path_ = pattern;
  }
  ~ScratchDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  ScratchDir(const ScratchDir&) = delete;
  ScratchDir& operator=(const ScratchDir&) = delete;

  [[nodiscard]] const std::filesystem::path& path() const { return path_; }

  /// Writes `bytes` to `name` below the folder (replacing it) and returns its path.
  std::filesystem::path Write(const std::filesystem::path& name, std::string_view bytes) const {
    const std::filesystem::path file = path_ / name;
    std::ofstream out(file, std::ios::binary | std::ios::trunc);
    out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
    out.close();
    if (!out) Finding("cannot write the scratch file " + file.string());
    return file;
  }

 private:
  std::filesystem::path path_;
};

}  // namespace beeloop::fuzz
