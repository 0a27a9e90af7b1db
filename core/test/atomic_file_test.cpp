#include "beeloop/core/atomic_file.hpp"

#include <gtest/gtest.h>

#include <filesystem>

#include "beeloop/core/errors.hpp"
#include "beeloop/testing/files.hpp"
#include "beeloop/testing/temp_dir.hpp"

namespace beeloop {
namespace {

namespace fs = std::filesystem;

TEST(AtomicFileTest, WritesAndReplacesWithoutLeavingTemporaries) {
  const testing::TempDir dir("atomic");
  const fs::path file = dir / "out.txt";
  WriteFileAtomically(file, "first");
  WriteFileAtomically(file, "second");
  EXPECT_EQ(testing::ReadFile(file), "second");
  int entries = 0;
  for ([[maybe_unused]] const auto& e : fs::directory_iterator(dir.path())) ++entries;
  EXPECT_EQ(entries, 1);
}

TEST(AtomicFileTest, FailsClearlyInMissingFolder) {
  EXPECT_THROW(WriteFileAtomically("/nonexistent_dir_beeloop/x.txt", "x"), Error);
}

}  // namespace
}  // namespace beeloop
