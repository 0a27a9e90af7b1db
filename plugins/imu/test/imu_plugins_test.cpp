// The attitude sources through the plugin interface, as the scheduler calls
// them: the ideal one is the truth; the gyro integrates what it measures,
// checked against the exact integral with its noise off and against the
// angle random walk's sqrt(t) growth with its white noise on.

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "beeloop/core/imu.hpp"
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

}  // namespace
