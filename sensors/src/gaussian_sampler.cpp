#include "beeloop/sensors/gaussian_sampler.hpp"

#include <cmath>

namespace beeloop::sensors {

std::uint64_t DeriveSeed(std::uint64_t seed, std::uint64_t stream) {
  std::uint64_t z = seed + (stream + 1) * 0x9e3779b97f4a7c15ULL;
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}

void GaussianSampler::Reseed(std::uint64_t seed) {
  engine_.seed(seed);
  has_spare_ = false;
  spare_ = 0.0;
}

double GaussianSampler::Next() {
  if (has_spare_) {
    has_spare_ = false;
    return spare_;
  }
  // Marsaglia's polar form of Box-Muller: a uniform point in the unit disc
  // replaces the sin/cos of the basic form (about 3x faster); 21.5 % of the
  // points are rejected, deterministically for a given engine state.
  constexpr double kScale = 1.0 / 9007199254740992.0;  // 2^-53
  double x = 0.0, y = 0.0, s = 0.0;
  do {
    x = 2.0 * (static_cast<double>(engine_() >> 11) * kScale) - 1.0;
    y = 2.0 * (static_cast<double>(engine_() >> 11) * kScale) - 1.0;
    s = x * x + y * y;
  } while (s >= 1.0 || s == 0.0);
  const double factor = std::sqrt(-2.0 * std::log(s) / s);
  spare_ = y * factor;
  has_spare_ = true;
  return x * factor;
}

}  // namespace beeloop::sensors
