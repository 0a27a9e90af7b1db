#include "beeloop/sensors/gyro_model.hpp"

#include <cmath>
#include <stdexcept>
#include <string>

namespace beeloop::sensors {

namespace {

void Require(bool ok, const char* what, double value) {
  if (!ok)
    throw std::invalid_argument(std::string("GyroConfig: expected ") + what + ", found " +
                                std::to_string(value));
}

}  // namespace

GyroModel::GyroModel(const GyroConfig& config, std::uint64_t seed)
    : config_(config),
      dt_(1.0 / config.sample_rate_hz),
      noise_{GaussianSampler(DeriveSeed(seed, 0)), GaussianSampler(DeriveSeed(seed, 1)),
             GaussianSampler(DeriveSeed(seed, 2))} {
  Require(std::isfinite(config.sample_rate_hz) && config.sample_rate_hz > 0, "sample_rate_hz > 0",
          config.sample_rate_hz);
  Require(config.rate_noise_density >= 0, "rate_noise_density >= 0", config.rate_noise_density);
  Require(config.bias_instability >= 0, "bias_instability >= 0", config.bias_instability);
  Require(config.rate_random_walk >= 0, "rate_random_walk >= 0", config.rate_random_walk);
  Require(config.turn_on_bias >= 0, "turn_on_bias >= 0", config.turn_on_bias);
  white_sigma_ = config.rate_noise_density / std::sqrt(dt_);
  // Correlation times 10^-0.5 ... 10^3.5 s; each process's sigma sets the
  // sum's Allan floor, read at the band's geometric centre (32 s),
  // to 0.664 B.
  std::array<double, kFlickerProcesses> correlation_s{};
  for (int i = 0; i < kFlickerProcesses; ++i) correlation_s[i] = std::pow(10.0, -0.5 + 0.5 * i);
  const double centre = std::sqrt(correlation_s.front() * correlation_s.back());
  double floor_per_unit_sigma = 0;
  for (double tc : correlation_s) {
    const double a = GaussMarkovAllanDeviation(centre / tc);
    floor_per_unit_sigma += a * a;
  }
  floor_per_unit_sigma = std::sqrt(floor_per_unit_sigma);
  const double sigma = kBiasInstabilityFloor * config.bias_instability / floor_per_unit_sigma;
  for (int i = 0; i < kFlickerProcesses; ++i) {
    phi_[i] = std::exp(-dt_ / correlation_s[i]);
    drive_[i] = sigma * std::sqrt(1 - phi_[i] * phi_[i]);
  }
  rw_step_ = config.rate_random_walk * std::sqrt(dt_);
  for (int axis = 0; axis < 3; ++axis) {
    // The processes start in their stationary state: a record has no
    // warm-up transient. The turn-on bias is drawn once.
    for (double& b : flicker_[axis]) b = sigma * noise_[axis].Next();
    turn_on_[axis] = config.turn_on_bias * noise_[axis].Next();
  }
}

std::array<double, 3> GyroModel::Sample(const std::array<double, 3>& true_radps) {
  std::array<double, 3> out{};
  for (int axis = 0; axis < 3; ++axis) {
    GaussianSampler& n = noise_[axis];
    // The same draws per axis and sample whatever the settings, so the
    // sequence depends only on the seed and the sample count.
    const double white = n.Next();
    double flicker = 0;
    for (int i = 0; i < kFlickerProcesses; ++i) {
      double& b = flicker_[axis][i];
      b = phi_[i] * b + drive_[i] * n.Next();
      flicker += b;
    }
    rw_[axis] += rw_step_ * n.Next();
    bias_[axis] = flicker + rw_[axis] + turn_on_[axis];
    out[axis] =
        (1 + config_.scale_factor_error) * true_radps[axis] + bias_[axis] + white_sigma_ * white;
  }
  return out;
}

double GaussMarkovAllanDeviation(double x) {
  if (!(x > 0)) throw std::invalid_argument("GaussMarkovAllanDeviation: expected x > 0");
  return std::sqrt((2 / x) * (1 - (3 - 4 * std::exp(-x) + std::exp(-2 * x)) / (2 * x)));
}

double OverlappingAllanDeviation(std::span<const double> rate, double sample_rate_hz,
                                 std::size_t m) {
  const std::size_t n = rate.size();
  if (m == 0 || n <= 2 * m) {
    throw std::invalid_argument("OverlappingAllanDeviation: expected 0 < 2 m < n, found m = " +
                                std::to_string(m) + ", n = " + std::to_string(n));
  }
  const double dt = 1.0 / sample_rate_hz;
  // theta[k] = dt * sum of the first k samples, accumulated in long double
  // so that second differences of a long record keep their digits.
  std::vector<long double> theta(n + 1, 0.0L);
  for (std::size_t k = 0; k < n; ++k)
    theta[k + 1] = theta[k] + static_cast<long double>(rate[k]) * dt;
  const double tau = static_cast<double>(m) * dt;
  long double sum = 0;
  const std::size_t terms = n + 1 - 2 * m;
  for (std::size_t k = 0; k < terms; ++k) {
    const long double d = theta[k + 2 * m] - 2 * theta[k + m] + theta[k];
    sum += d * d;
  }
  return std::sqrt(static_cast<double>(sum / (2.0L * tau * tau * static_cast<long double>(terms))));
}

}  // namespace beeloop::sensors
