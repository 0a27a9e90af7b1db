#include "beeloop/core/atomic_file.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>

#include "beeloop/core/errors.hpp"

namespace beeloop {
namespace {

namespace fs = std::filesystem;

TEST(AtomicFileTest, WritesAndReplacesWithoutLeavingTemporaries) {
  const fs::path dir = fs::temp_directory_path() / ("beeloop_atomic_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const fs::path file = dir / "out.txt";
  WriteFileAtomically(file, "first");
  WriteFileAtomically(file, "second");
  std::ifstream in(file);
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_EQ(text, "second");
  int entries = 0;
  for ([[maybe_unused]] const auto& e : fs::directory_iterator(dir)) ++entries;
  EXPECT_EQ(entries, 1);
  fs::remove_all(dir);
}

TEST(AtomicFileTest, FailsClearlyInMissingFolder) {
  EXPECT_THROW(WriteFileAtomically("/nonexistent_dir_beeloop/x.txt", "x"), Error);
}

}  // namespace
}  // namespace beeloop
