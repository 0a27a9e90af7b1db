#pragma once
/// Seeded standard-normal numbers for the sensor noise model.
///
/// std::normal_distribution's algorithm is implementation-defined, so its
/// sequence differs between libstdc++ and libc++. This sampler uses
/// std::mt19937_64 (fully specified by the standard) and its own Box-Muller
/// (polar form)
/// transform, so a seed gives the same sequence on every standard library;
/// results can differ only where the platform's libm rounds log/cos/sin
/// differently in the last bit.

#include <cstdint>
#include <random>

namespace beeloop::sensors {

/// SplitMix64 finaliser (Steele, Lea, Flood 2014): derives independent seeds
/// for separate noise streams from one user seed.
[[nodiscard]] std::uint64_t DeriveSeed(std::uint64_t seed, std::uint64_t stream);

/// Box-Muller sampler (Marsaglia polar form); caches the second value of each pair.
class GaussianSampler final {
 public:
  explicit GaussianSampler(std::uint64_t seed) { Reseed(seed); }

  /// Restarts the sequence as if newly constructed with `seed`.
  void Reseed(std::uint64_t seed);
  /// Next standard normal value (mean 0, standard deviation 1).
  [[nodiscard]] double Next();

 private:
  std::mt19937_64 engine_;
  double spare_ = 0.0;
  bool has_spare_ = false;
};

}  // namespace beeloop::sensors
