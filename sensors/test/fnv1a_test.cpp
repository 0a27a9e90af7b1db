#include "beeloop/sensors/fnv1a.hpp"

#include <gtest/gtest.h>

#include <string_view>

namespace beeloop::sensors {
namespace {

std::uint64_t HashOf(std::string_view s) {
  return Fnv1a64Of({reinterpret_cast<const std::uint8_t*>(s.data()), s.size()});
}

// Test vectors from the FNV reference implementation's test suite.
TEST(Fnv1a64, MatchesReferenceVectors) {
  EXPECT_EQ(HashOf(""), 0xcbf29ce484222325ULL);
  EXPECT_EQ(HashOf("a"), 0xaf63dc4c8601ec8cULL);
  EXPECT_EQ(HashOf("foobar"), 0x85944171f73967e8ULL);
}

TEST(Fnv1a64, IncrementalEqualsOneShot) {
  const std::string_view text = "beeloop intensity lut";
  Fnv1a64 h;
  h.Update({reinterpret_cast<const std::uint8_t*>(text.data()), 7});
  h.Update({reinterpret_cast<const std::uint8_t*>(text.data()) + 7, text.size() - 7});
  EXPECT_EQ(h.digest(), HashOf(text));
}

}  // namespace
}  // namespace beeloop::sensors
