// The attitude sources through the plugin interface, as the scheduler calls
// them: the ideal one is the truth; the gyro integrates what it measures,
// checked against the exact integral with its noise off and against the
// angle random walk's sqrt(t) growth with its white noise on; the
// accelerometer of mems_imu against the specific force of known motions,
// sub-sampled, and against its configured figures on the Allan deviation of a
// static record.

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <numbers>
#include <vector>

#include "beeloop/core/imu.hpp"
#include "beeloop/sensors/gyro_model.hpp"
#include "beeloop/testing/parameter_error.hpp"
#include "beeloop/testing/plugin_harness.hpp"

namespace {

using beeloop::Attitude;
using beeloop::BodyState;
using beeloop::IImu;

constexpr double kPeriod = 0.01;  // the hover job's loop

beeloop::testing::LoadedPlugin<IImu> Load(const std::string& name,
                                          const std::vector<std::string>& key_values = {},
                                          std::uint64_t seed = 1) {
  auto p = beeloop::testing::LoadPlugin<IImu>(BEELOOP_PLUGIN_DIR, name, key_values);
  p.component->Configure(p.params);
  p.component->Start(beeloop::testing::HoverContext(seed));
  return p;
}

/// A planar body turning at `psidot` from psi = 0.2.
BodyState Turning(double t, double psidot) {
  beeloop::PlanarBodyState p;
  p.z_world_m = 0.5;
  p.psi_rad = 0.2 + psidot * t;
  p.psidot_radps = psidot;
  return BodyState::FromPlanar(p);
}

TEST(IdealImuTest, ReadsTheTruthAndCostsNothing) {
  auto imu = Load("ideal");
  const BodyState s = Turning(0.3, 0.7);
  const Attitude a = imu.component->Read(0.3, kPeriod, s);
  EXPECT_EQ(a.orientation, s.orientation);
  EXPECT_EQ(a.angular_velocity_radps, s.angular_velocity_body_radps);
  EXPECT_EQ(a.planar_psi_rad, s.planar_psi_rad);
  EXPECT_EQ(imu.component->Cost().mass_mg, 0);
  EXPECT_EQ(imu.component->Cost().power_mW, 0);
}

// Noise off and a scale factor error of 1 %: psi integrates 1.01 psi' from
// the true psi at the first read, exactly as a sum of rate x period.
TEST(MemsGyroTest, WithoutNoiseItIntegratesTheScaledRateFromTheFirstReading) {
  auto imu = Load("mems_gyro", {"rate_noise_density_dps=0", "bias_instability_dph=0",
                                "rate_random_walk=0", "scale_factor_error=0.01"});
  const double psidot = 0.5;
  double psi = 0;
  for (int k = 0; k <= 100; ++k) {
    const double t = k * kPeriod;
    const Attitude a = imu.component->Read(t, kPeriod, Turning(t, psidot));
    EXPECT_NEAR(a.PlanarPsidot(), 1.01 * psidot, 1e-12) << k;
    psi = a.PlanarPsi();
  }
  EXPECT_NEAR(psi, 0.2 + 1.01 * psidot * 100 * kPeriod, 1e-9);
}

// White rate noise of density N integrates to an angle error of standard
// deviation N sqrt(t) (angle random walk): over 200 seeds, within the
// estimate's own scatter (about 5 %; 15 % allowed).
TEST(MemsGyroTest, TheAngleErrorGrowsAsTheAngleRandomWalk) {
  const double n_dps = 0.0028, seconds = 10;
  double sum_sq = 0;
  const int seeds = 200;
  for (int seed = 1; seed <= seeds; ++seed) {
    auto imu =
        Load("mems_gyro", {"bias_instability_dph=0", "rate_random_walk=0", "sample_rate_hz=1000"},
             static_cast<std::uint64_t>(seed));
    double psi = 0;
    const auto ticks = static_cast<int>(std::lround(seconds / kPeriod));
    for (int k = 0; k <= ticks; ++k) {
      psi = imu.component->Read(k * kPeriod, kPeriod, Turning(0, 0)).PlanarPsi();
    }
    sum_sq += (psi - 0.2) * (psi - 0.2);
  }
  const double sigma = std::sqrt(sum_sq / seeds);
  const double expected = n_dps * std::numbers::pi / 180 * std::sqrt(seconds);
  EXPECT_NEAR(sigma / expected, 1.0, 0.15) << sigma << " rad against " << expected;
}

TEST(MemsGyroTest, TheSameSeedGivesTheSameReadingsAndItHasACost) {
  auto a = Load("mems_gyro", {}, 7), b = Load("mems_gyro", {}, 7), c = Load("mems_gyro", {}, 8);
  bool differs = false;
  for (int k = 0; k < 50; ++k) {
    const BodyState s = Turning(k * kPeriod, 0.3);
    const Attitude ra = a.component->Read(k * kPeriod, kPeriod, s);
    EXPECT_EQ(ra.angular_velocity_radps,
              b.component->Read(k * kPeriod, kPeriod, s).angular_velocity_radps);
    differs = differs || !(ra.angular_velocity_radps ==
                           c.component->Read(k * kPeriod, kPeriod, s).angular_velocity_radps);
  }
  EXPECT_TRUE(differs);
  EXPECT_GT(a.component->Cost().mass_mg, 0);
  EXPECT_GT(a.component->Cost().power_mW, 0);
}

// The gyro's clock ticks a whole number of times a loop period: 1 kHz and
// 100 Hz do, 150 Hz does not, and 50 Hz is slower than the loop.
TEST(MemsGyroTest, ASampleRateThatIsNotAMultipleOfTheLoopRateIsRefused) {
  for (const char* rate : {"sample_rate_hz=150", "sample_rate_hz=50"}) {
    auto imu = beeloop::testing::LoadPlugin<IImu>(BEELOOP_PLUGIN_DIR, "mems_gyro", {rate});
    imu.component->Configure(imu.params);
    EXPECT_THAT([&] { imu.component->Start(beeloop::testing::HoverContext()); },
                beeloop::testing::ThrowsParameterError(
                    "sample_rate_hz", ::testing::HasSubstr("expected a whole multiple of the loop "
                                                           "rate (100 Hz)")))
        << rate;
  }
}

/// A 6-DOF body at the hover attitude turned about world Z at `yaw_rate`,
/// accelerating at `a` (world) from rest.
BodyState Accelerating(double t, const beeloop::Vec3& a, double yaw_rate) {
  BodyState s;
  s.position_world_m = {0, 0, 0.5};
  s.velocity_world_mps = t * a;
  s.orientation =
      beeloop::Quaternion::FromRotationVector({0, 0, yaw_rate * t}) * beeloop::kHoverOrientation;
  // Z is x_b at hover: the turn about Z is about x_b.
  s.angular_velocity_body_radps = {yaw_rate, 0, 0};
  return s;
}

// Noise off: the reading is the mean specific force over each period, the
// acceleration less gravity in the turning body's axes, against that mean
// taken over 1000 sub-steps of the period (0.01 s at 1 rad/s: the end
// orientation's axes would be 0.01 m/s^2 off). NaN at the first read, before
// a period has passed; the gyro's part reads as mems_gyro's.
TEST(MemsImuTest, WithoutNoiseItReadsTheMeanSpecificForceOfAKnownMotion) {
  const std::vector<std::string> quiet = {"rate_noise_density_dps=0",    "bias_instability_dph=0",
                                          "rate_random_walk=0",          "accel_noise_density_ug=0",
                                          "accel_bias_instability_ug=0", "accel_random_walk=0"};
  auto imu = Load("mems_imu", quiet);
  auto gyro = Load("mems_gyro",
                   {"rate_noise_density_dps=0", "bias_instability_dph=0", "rate_random_walk=0"});
  const beeloop::Vec3 a{2.0, -0.5, 0.3};
  const double yaw_rate = 1.0;
  for (int k = 0; k <= 50; ++k) {
    const double t = k * kPeriod;
    const BodyState s = Accelerating(t, a, yaw_rate);
    const Attitude att = imu.component->Read(t, kPeriod, s);
    EXPECT_EQ(att.angular_velocity_radps,
              gyro.component->Read(t, kPeriod, s).angular_velocity_radps);
    const beeloop::Vec3 f = imu.component->SpecificForce();
    if (k == 0) {
      EXPECT_TRUE(std::isnan(f.x) && std::isnan(f.y) && std::isnan(f.z));
      continue;
    }
    beeloop::Vec3 expected;
    constexpr int kSub = 1000;
    for (int j = 0; j < kSub; ++j) {
      const double tj = t - kPeriod + (j + 0.5) * kPeriod / kSub;
      expected = expected + (1.0 / kSub) * Accelerating(tj, a, yaw_rate)
                                               .orientation.Conjugate()
                                               .Rotate(a + beeloop::Vec3{0, 0, 9.81});
    }
    EXPECT_NEAR(f.x, expected.x, 1e-4) << k;
    EXPECT_NEAR(f.y, expected.y, 1e-4) << k;
    EXPECT_NEAR(f.z, expected.z, 1e-4) << k;
  }
  // Only the accelerometer's sources differ: the same seed, the same gyro.
  auto noisy_imu = Load("mems_imu", {}, 5), noisy_gyro = Load("mems_gyro", {}, 5);
  for (int k = 0; k < 20; ++k) {
    const BodyState s = Accelerating(k * kPeriod, a, yaw_rate);
    EXPECT_EQ(noisy_imu.component->Read(k * kPeriod, kPeriod, s).angular_velocity_radps,
              noisy_gyro.component->Read(k * kPeriod, kPeriod, s).angular_velocity_radps);
  }
}

// The accelerometer's figures through the plugin: a static record of 60 hours
// read at 10 Hz (one sample a read), the reading less gravity's, gives back
// the configured noise density (on the -1/2 slope at 0.1 s) and the bias
// instability (the floor over 0.664) within 10 % on every axis.
TEST(MemsImuTest, AStaticRecordGivesBackTheAccelerometersNoiseDensityAndBiasInstability) {
  auto imu =
      beeloop::testing::LoadPlugin<IImu>(BEELOOP_PLUGIN_DIR, "mems_imu", {"sample_rate_hz=10"});
  imu.component->Configure(imu.params);
  beeloop::RunContext context = beeloop::testing::HoverContext(42);
  context.loop_period_s = 0.1;
  imu.component->Start(context);
  const BodyState still = Accelerating(0, {0, 0, 0}, 0);
  const beeloop::Vec3 gravity = still.orientation.Conjugate().Rotate({0, 0, 9.81});
  const std::size_t n = 60 * 3600 * 10;
  std::array<std::vector<double>, 3> axes;
  for (auto& axis : axes) axis.reserve(n);
  (void)imu.component->Read(0, 0.1, still);
  for (std::size_t k = 1; k <= n; ++k) {
    (void)imu.component->Read(k * 0.1, 0.1, still);
    const beeloop::Vec3 e = imu.component->SpecificForce() - gravity;
    axes[0].push_back(e.x);
    axes[1].push_back(e.y);
    axes[2].push_back(e.z);
  }
  const double g = 9.80665;
  const double density = 70e-6 * g, instability = 40e-6 * g;
  for (int i = 0; i < 3; ++i) {
    SCOPED_TRACE(i);
    const double n_est =
        beeloop::sensors::OverlappingAllanDeviation(axes[i], 10, 1) * std::sqrt(0.1);
    EXPECT_NEAR(n_est / density, 1.0, 0.10);
    double floor = 1e9;
    for (double tau = 10; tau <= 3000; tau *= 1.6) {
      const auto m = static_cast<std::size_t>(std::lround(tau * 10));
      floor = std::min(floor, beeloop::sensors::OverlappingAllanDeviation(axes[i], 10, m));
    }
    EXPECT_NEAR(floor / beeloop::sensors::kBiasInstabilityFloor / instability, 1.0, 0.10);
    std::printf("axis %d: N %.2f ug/sqrt(Hz) (configured 70), B %.2f ug (configured 40)\n", i,
                n_est / g * 1e6, floor / beeloop::sensors::kBiasInstabilityFloor / g * 1e6);
  }
}

}  // namespace
