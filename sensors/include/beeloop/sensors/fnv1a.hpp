#pragma once
/// FNV-1a 64-bit hash, used as the checksum of LUT files.
///
/// Constants from the FNV reference (Fowler, Noll, Vo; IETF draft
/// draft-eastlake-fnv): offset basis 14695981039346656037, prime 2^40 + 2^8 + 0xb3.

#include <cstdint>
#include <span>

namespace beeloop::sensors {

/// Incremental FNV-1a 64 so that header and payload can be hashed in pieces.
class Fnv1a64 final {
 public:
  static constexpr std::uint64_t kOffsetBasis = 14695981039346656037ULL;
  static constexpr std::uint64_t kPrime = 1099511628211ULL;

  void Update(std::span<const std::uint8_t> bytes) {
    std::uint64_t h = state_;
    for (const std::uint8_t byte : bytes) {
      h ^= byte;
      h *= kPrime;
    }
    state_ = h;
  }
  [[nodiscard]] std::uint64_t digest() const { return state_; }

 private:
  std::uint64_t state_ = kOffsetBasis;
};

/// FNV-1a 64 of a whole buffer.
[[nodiscard]] inline std::uint64_t Fnv1a64Of(std::span<const std::uint8_t> bytes) {
  Fnv1a64 hash;
  hash.Update(bytes);
  return hash.digest();
}

}  // namespace beeloop::sensors
