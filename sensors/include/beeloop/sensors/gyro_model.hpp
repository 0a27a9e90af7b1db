#pragma once
/// A three-axis MEMS rate gyro, sampled: the body rates it reads, with the
/// error terms IEEE Std 952 names and the Allan deviation separates.
///
/// Per axis, at each sample k (period dt = 1 / sample_rate_hz):
///
///   measured = (1 + scale_factor_error) * true + b_f[k] + b_rw[k] + b_0 + n[k]
///
/// - n[k]: angle random walk, white, standard deviation N / sqrt(dt)
///   (N = rate_noise_density, rad/s/sqrt(Hz)); Allan slope -1/2,
///   sigma(tau) = N / sqrt(tau).
/// - b_f: bias instability, flicker (1/f) noise over the band the Allan
///   deviation is read in: the sum of kFlickerProcesses first-order
///   Gauss-Markov processes of equal variance, their correlation times half
///   a decade apart from 0.32 s to 3200 s. A Gauss-Markov process's power
///   spectrum is flat below 1 / T_c and falls as 1 / f^2 above it; spaced
///   this way their sum falls as 1 / f between the ends, so the Allan
///   deviation is flat within 1 % from 10 s to 300 s and within 4 % from
///   3 s to 1000 s. A datasheet's bias instability B is that floor over
///   0.664 (IEEE 952's flicker convention), so each process's variance is
///   set for a floor of 0.664 B.
/// - b_rw: rate random walk K (rad/s/sqrt(s)), a random walk of the bias;
///   Allan slope +1/2, sigma(tau) = K sqrt(tau / 3).
/// - b_0: a constant turn-on bias per axis, drawn once per seed with the
///   standard deviation turn_on_bias (rad/s).
///
/// Every draw comes from one seeded stream per axis (GaussianSampler): the
/// same configuration and seed give the same samples everywhere.

#include <array>
#include <cstdint>
#include <span>
#include <vector>

#include "beeloop/sensors/gaussian_sampler.hpp"

namespace beeloop::sensors {

/// The Allan deviation of a first-order Gauss-Markov process of stationary
/// standard deviation 1 and correlation time T_c, at tau = x T_c:
/// sqrt((2 / x) (1 - (3 - 4 e^-x + e^-2x) / (2 x))). It peaks at 0.6174 at
/// x = 1.8926.
[[nodiscard]] double GaussMarkovAllanDeviation(double x);
/// The flat Allan floor of flicker (bias instability) noise over B, IEEE 952.
inline constexpr double kBiasInstabilityFloor = 0.6643;
inline constexpr int kFlickerProcesses = 9;

struct GyroConfig {
  double sample_rate_hz = 1000;
  /// N, rad/s/sqrt(Hz). TDK InvenSense ICM-42688-P datasheet: 2.8 mdps/sqrt(Hz).
  double rate_noise_density = 2.8e-3 * 3.14159265358979323846 / 180;
  /// B, rad/s: the Allan floor over 0.664. Not in the ICM-42688-P datasheet;
  /// 5 deg/h, a consumer MEMS gyro's figure (docs/sensor.md says so).
  double bias_instability = 5.0 / 3600 * 3.14159265358979323846 / 180;
  /// K, rad/s/sqrt(s). Not in the datasheet either: small enough that the
  /// floor holds to about 10^4 s.
  double rate_random_walk = 2.8e-7;
  double scale_factor_error = 0;  ///< fraction; the ICM-42688-P states +-0.5 % tolerance
  double turn_on_bias = 0;        ///< standard deviation of the constant bias, rad/s
};

class GyroModel final {
 public:
  GyroModel(const GyroConfig& config, std::uint64_t seed);

  /// One sample of all three axes for the true body rates (rad/s): advances
  /// the bias processes by one sample period.
  [[nodiscard]] std::array<double, 3> Sample(const std::array<double, 3>& true_radps);

  [[nodiscard]] double sample_period_s() const { return dt_; }
  [[nodiscard]] const GyroConfig& config() const { return config_; }
  /// The bias the last sample carried (flicker + random walk + turn-on).
  [[nodiscard]] const std::array<double, 3>& bias() const { return bias_; }

 private:
  GyroConfig config_;
  double dt_;
  double white_sigma_;                             // per-sample ARW
  std::array<double, kFlickerProcesses> phi_{};    // e^(-dt / T_c,i)
  std::array<double, kFlickerProcesses> drive_{};  // sigma_i sqrt(1 - phi_i^2)
  double rw_step_;                                 // K sqrt(dt)
  std::array<GaussianSampler, 3> noise_;
  std::array<std::array<double, kFlickerProcesses>, 3> flicker_{};
  std::array<double, 3> rw_{};
  std::array<double, 3> turn_on_{};
  std::array<double, 3> bias_{};
};

/// The overlapping Allan deviation (IEEE Std 952, eq. for overlapping
/// samples) of rate samples `rate` taken at `sample_rate_hz`, at cluster
/// size m samples (tau = m / sample_rate_hz), from the N = n + 1 angles
/// theta (the integrated rate, theta[0] = 0):
///   sigma^2(tau) = 1 / (2 tau^2 (N - 2m)) sum_k (theta[k+2m] - 2 theta[k+m] + theta[k])^2
/// Needs n > 2m.
[[nodiscard]] double OverlappingAllanDeviation(std::span<const double> rate, double sample_rate_hz,
                                               std::size_t m);

}  // namespace beeloop::sensors
