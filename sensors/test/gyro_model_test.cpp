// The gyro model against the Allan deviation (IEEE Std 952): a long static
// record gives back the configured noise density and bias instability; the
// Allan deviation itself against white noise's analytic answer and against a
// second, cluster-average implementation.

#include "beeloop/sensors/gyro_model.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <vector>

namespace beeloop::sensors {
namespace {

constexpr double kDegPerHour = std::numbers::pi / 180 / 3600;

/// The Allan deviation from its definition: half the mean squared difference
/// of successive overlapping cluster averages of m samples.
double AllanFromClusterAverages(const std::vector<double>& rate, std::size_t m) {
  std::vector<double> averages;
  for (std::size_t k = 0; k + m <= rate.size(); ++k) {
    double sum = 0;
    for (std::size_t j = 0; j < m; ++j) sum += rate[k + j];
    averages.push_back(sum / static_cast<double>(m));
  }
  double sum = 0;
  std::size_t terms = 0;
  for (std::size_t k = 0; k + m < averages.size(); ++k, ++terms) {
    const double d = averages[k + m] - averages[k];
    sum += d * d;
  }
  return std::sqrt(sum / (2.0 * static_cast<double>(terms)));
}

TEST(AllanDeviationTest, AgreesWithTheClusterAverageDefinition) {
  GaussianSampler n(3);
  std::vector<double> rate(5000);
  for (double& r : rate) r = 0.01 * n.Next() + 0.002;
  for (std::size_t m : {1u, 7u, 50u, 600u}) {
    EXPECT_NEAR(OverlappingAllanDeviation(rate, 100, m), AllanFromClusterAverages(rate, m),
                1e-12 * AllanFromClusterAverages(rate, m))
        << "m = " << m;
  }
  EXPECT_THROW((void)OverlappingAllanDeviation(rate, 100, 2500), std::invalid_argument);
}

// White rate noise of per-sample sigma at rate fs is angle random walk
// N = sigma / sqrt(fs): sigma(tau) = N / sqrt(tau), within the estimate's own
// scatter (about 1 / sqrt(n / m) relative).
TEST(AllanDeviationTest, WhiteNoiseFallsAsOneOverRootTau) {
  GaussianSampler n(11);
  const double fs = 100, sigma = 0.02;
  std::vector<double> rate(1'000'000);
  for (double& r : rate) r = sigma * n.Next();
  for (std::size_t m : {1u, 10u, 100u, 1000u}) {
    const double tau = static_cast<double>(m) / fs;
    const double expected = sigma / std::sqrt(fs) / std::sqrt(tau);
    EXPECT_NEAR(OverlappingAllanDeviation(rate, fs, m) / expected, 1.0,
                4.0 / std::sqrt(1e6 / static_cast<double>(m)))
        << "tau = " << tau;
  }
}

TEST(GaussMarkovAllanDeviationTest, PeaksWhereTheLiteratureSays) {
  double best = 0, at = 0;
  for (double x = 0.5; x < 5; x += 1e-4) {
    if (const double a = GaussMarkovAllanDeviation(x); a > best) best = a, at = x;
  }
  EXPECT_NEAR(at, 1.8926, 1e-3);
  EXPECT_NEAR(best, 0.6174, 1e-4);
  // Short tau: within T_c the process is a rate random walk of K^2 = 2 / T_c
  // (its driving noise), so sigma^2 = K^2 tau / 3 and sigma(x) -> sqrt(2 x / 3).
  EXPECT_NEAR(GaussMarkovAllanDeviation(1e-4) / std::sqrt(2e-4 / 3), 1.0, 1e-3);
  // Long tau: white noise of density 2 T_c, sigma^2 = 2 T_c / tau = 2 / x.
  EXPECT_NEAR(GaussMarkovAllanDeviation(1e4) / std::sqrt(2e-4), 1.0, 1e-3);
}

// The test the model is for: a static record of 60 hours at 10 Hz (the
// IEEE 952 procedure), the default (ICM-42688-P noise density, 5 deg/h bias
// instability). N is read on the -1/2 slope at 0.1 s, B as the floor over
// 0.664, each within 10 % on every axis.
TEST(GyroModelTest, AStaticRecordGivesBackTheNoiseDensityAndTheBiasInstability) {
  GyroConfig config;
  config.sample_rate_hz = 10;
  GyroModel gyro(config, 42);
  const std::size_t n = 60 * 3600 * 10;
  std::array<std::vector<double>, 3> axes;
  for (auto& a : axes) a.reserve(n);
  for (std::size_t k = 0; k < n; ++k) {
    const std::array<double, 3> s = gyro.Sample({0, 0, 0});
    for (int i = 0; i < 3; ++i) axes[i].push_back(s[i]);
  }
  for (int i = 0; i < 3; ++i) {
    SCOPED_TRACE(i);
    // On the -1/2 slope where the angle random walk dominates: at 1 s the
    // floor already adds 5 % (in quadrature), at 0.1 s 0.5 %.
    const double n_est = OverlappingAllanDeviation(axes[i], 10, 1) * std::sqrt(0.1);
    EXPECT_NEAR(n_est / config.rate_noise_density, 1.0, 0.10);
    double floor = 1e9;
    for (double tau = 10; tau <= 3000; tau *= 1.6) {
      const auto m = static_cast<std::size_t>(std::lround(tau * 10));
      floor = std::min(floor, OverlappingAllanDeviation(axes[i], 10, m));
    }
    EXPECT_NEAR(floor / kBiasInstabilityFloor / config.bias_instability, 1.0, 0.10)
        << "floor " << floor / kDegPerHour << " deg/h";
    // The figures docs/sensor.md quotes.
    std::printf("axis %d: N %.4f mdps/sqrt(Hz) (configured %.4f), B %.3f deg/h (configured %.3f)\n",
                i, n_est * 180 / std::numbers::pi * 1e3,
                config.rate_noise_density * 180 / std::numbers::pi * 1e3,
                floor / kBiasInstabilityFloor / kDegPerHour, config.bias_instability / kDegPerHour);
  }
}

// The bias random walk alone: rate random walk K gives the +1/2 slope
// sigma(tau) = K sqrt(tau / 3) (IEEE Std 952, Annex C). 10^5 s at 10 Hz; at
// tau = 10-100 s the estimate scatters by a few per cent.
TEST(GyroModelTest, ARateRandomWalkAloneRisesAsRootTauOverThree) {
  GyroConfig config;
  config.sample_rate_hz = 10;
  config.rate_noise_density = 0;
  config.bias_instability = 0;
  config.rate_random_walk = 1e-4;
  GyroModel gyro(config, 17);
  std::vector<double> rate(1'000'000);
  for (double& r : rate) r = gyro.Sample({0, 0, 0})[0];
  for (const double tau : {10.0, 30.0, 100.0}) {
    const auto m = static_cast<std::size_t>(tau * config.sample_rate_hz);
    const double expected = config.rate_random_walk * std::sqrt(tau / 3);
    EXPECT_NEAR(OverlappingAllanDeviation(rate, config.sample_rate_hz, m) / expected, 1.0, 0.10)
        << "tau = " << tau << " s";
  }
}

TEST(GyroModelTest, ScaleFactorAndTurnOnBiasAreWhatTheyAreSetTo) {
  GyroConfig config;
  config.rate_noise_density = 0;
  config.bias_instability = 0;
  config.rate_random_walk = 0;
  config.scale_factor_error = 0.005;
  config.turn_on_bias = 0.01;
  GyroModel gyro(config, 5);
  const std::array<double, 3> first = gyro.Sample({1, -2, 0});
  const std::array<double, 3> bias = gyro.bias();
  EXPECT_NE(bias[0], 0);
  EXPECT_NE(bias[0], bias[1]);  // each axis its own
  for (int k = 0; k < 100; ++k) {
    const std::array<double, 3> s = gyro.Sample({1, -2, 0});
    EXPECT_EQ(s, first) << "with no noise the reading is constant";
  }
  EXPECT_DOUBLE_EQ(first[0], 1.005 + bias[0]);
  EXPECT_DOUBLE_EQ(first[1], -2.01 + bias[1]);
  EXPECT_DOUBLE_EQ(first[2], bias[2]);
}

TEST(GyroModelTest, TheSameSeedGivesTheSameSamples) {
  GyroModel a(GyroConfig{}, 9), b(GyroConfig{}, 9), c(GyroConfig{}, 10);
  bool differs = false;
  for (int k = 0; k < 1000; ++k) {
    const auto sa = a.Sample({0.1, 0.2, 0.3});
    EXPECT_EQ(sa, b.Sample({0.1, 0.2, 0.3}));
    differs = differs || sa != c.Sample({0.1, 0.2, 0.3});
  }
  EXPECT_TRUE(differs);
}

TEST(GyroModelTest, ImpossibleSettingsAreNamed) {
  GyroConfig config;
  config.sample_rate_hz = 0;
  EXPECT_THAT([&] { GyroModel(config, 1); },
              ::testing::ThrowsMessage<std::invalid_argument>(
                  ::testing::HasSubstr("expected sample_rate_hz > 0, found 0")));
  config = GyroConfig{};
  config.rate_noise_density = -1;
  EXPECT_THROW(GyroModel(config, 1), std::invalid_argument);
}

}  // namespace
}  // namespace beeloop::sensors
