#pragma once
/// Whole-file reads and writes, for tests that compare what a program wrote
/// or hand it an input file.

#include <filesystem>
#include <fstream>
#include <iterator>
#include <stdexcept>
#include <string>
#include <string_view>

namespace beeloop::testing {

/// Every byte of `path`, unchanged (binary mode, so CSV and JSON outputs can be
/// compared byte for byte). Throws std::runtime_error naming the path if it
/// cannot be opened, so that a missing output fails the test with that name
/// rather than reading as "" (two missing files would compare equal).
inline std::string ReadFile(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error("cannot open " + path.string() + " for reading");
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

/// Writes `bytes` to `path` exactly (binary mode, replacing what was there) and
/// returns `path`. Throws std::runtime_error naming the path if the file cannot
/// be written, so that a test never goes on to read an input that is not there.
inline std::filesystem::path WriteFile(const std::filesystem::path& path, std::string_view bytes) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  out.close();
  if (!out) throw std::runtime_error("cannot write " + path.string());
  return path;
}

}  // namespace beeloop::testing
