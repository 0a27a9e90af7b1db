#pragma once
/// The whole content of a file, for tests that compare what a program wrote.

#include <filesystem>
#include <fstream>
#include <iterator>
#include <stdexcept>
#include <string>

namespace beeloop::test_utilities {

/// Every byte of `path`, unchanged (binary mode, so CSV and JSON outputs can be
/// compared byte for byte). Throws std::runtime_error naming the path if it
/// cannot be opened, so that a missing output fails the test with that name
/// rather than reading as "" (two missing files would compare equal).
inline std::string ReadFile(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error("cannot open " + path.string() + " for reading");
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

}  // namespace beeloop::test_utilities
