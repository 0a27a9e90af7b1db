// The vehicle's attitude sources (the imu slot): the true attitude, a MEMS
// rate gyro (sensors::GyroModel) integrated into an attitude, the same with
// the part's accelerometer, and none (the attitude from the flow's fitted
// rates).

#include <array>
#include <cmath>
#include <limits>
#include <memory>
#include <numbers>
#include <optional>
#include <sstream>

#include "beeloop/core/imu.hpp"
#include "beeloop/core/plugin.hpp"
#include "beeloop/sensors/gyro_model.hpp"

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kRadPerDeg = std::numbers::pi / 180;

constexpr beeloop::ParamSpec kIdealParams[] = {
    {"cost_mass_mg", beeloop::ParamType::kDouble, "mg", "0", 0, 1e6, nullptr,
     "Cost model: the attitude source's mass (0: the paper's set-up counts none)"},
    {"cost_power_mW", beeloop::ParamType::kDouble, "mW", "0", 0, 1e6, nullptr,
     "Cost model: its power"},
};

/// The true attitude: the paper's set-up, where the estimator and the flow
/// read psi and psi' without error (its noise, if any, is the controller's).
class IdealImu final : public beeloop::IImu {
 private:
  void DoConfigure(const beeloop::ParameterSet& p) override {
    cost_ = {p.GetDouble("cost_mass_mg"), p.GetDouble("cost_power_mW")};
  }
  beeloop::Attitude DoRead(double, double, const beeloop::BodyState& truth) override {
    return beeloop::Attitude::Of(truth);
  }
  beeloop::CostEstimate DoCost() const override { return cost_; }
  beeloop::CostEstimate cost_;
};
BEELOOP_REGISTER_CLASS(beeloop::IImu, IdealImu, "ideal",
                       "The true attitude and body rates (the paper's set-up)", kIdealParams)

/// No attitude source: the vehicle knows its attitude only from the body
/// rates its flow plugin fits to the dense field, which the scheduler
/// integrates (beeloop/core/imu.hpp). The flow gets no turn prior.
class NoImu final : public beeloop::IImu {
 private:
  void DoConfigure(const beeloop::ParameterSet&) override {}
  beeloop::Attitude DoRead(double, double, const beeloop::BodyState&) override {
    return beeloop::Attitude::Unknown();
  }
  beeloop::CostEstimate DoCost() const override { return {0, 0}; }
};
BEELOOP_REGISTER_CLASS(beeloop::IImu, NoImu, "none",
                       "No attitude sensor: the attitude is integrated from the body rates the "
                       "flow fits to its field (flow.rate_fit)",
                       nullptr)

constexpr beeloop::ParamSpec kGyroParams[] = {
    {"sample_rate_hz", beeloop::ParamType::kDouble, "Hz", "1000", 1, 1e5, nullptr,
     "Gyro output data rate, a whole multiple of the loop rate; a reading is the mean of the "
     "samples of one loop period"},
    {"rate_noise_density_dps", beeloop::ParamType::kDouble, "deg/s/sqrt(Hz)", "0.0028", 0, 10,
     nullptr, "Angle random walk N (TDK InvenSense ICM-42688-P datasheet: 2.8 mdps/sqrt(Hz))"},
    {"bias_instability_dph", beeloop::ParamType::kDouble, "deg/h", "5", 0, 1e5, nullptr,
     "Bias instability B, the Allan floor over 0.664 (not in the ICM-42688-P datasheet: a "
     "consumer MEMS figure; docs/sensor.md)"},
    {"rate_random_walk", beeloop::ParamType::kDouble, "rad/s/sqrt(s)", "2.8e-7", 0, 1, nullptr,
     "Rate random walk K (an assumption: the Allan floor holds to about 10^4 s)"},
    {"scale_factor_error", beeloop::ParamType::kDouble, "", "0", -0.5, 0.5, nullptr,
     "Scale factor error (the ICM-42688-P's tolerance is +-0.5 %)"},
    {"turn_on_bias_dps", beeloop::ParamType::kDouble, "deg/s", "0", 0, 100, nullptr,
     "Standard deviation of the constant bias drawn per run seed"},
    {"cost_mass_mg", beeloop::ParamType::kDouble, "mg", "15", 0, 1e6, nullptr,
     "Cost model: the package's mass (estimated: the ICM-42688-P's 2.5 x 3 x 0.91 mm LGA at "
     "about 2.2 mg/mm^3)"},
    {"cost_power_mW", beeloop::ParamType::kDouble, "mW", "1.58", 0, 1e6, nullptr,
     "Cost model: its power (the datasheet's 0.88 mA 6-axis low-noise current at 1.8 V)"},
};

/// The mean of `samples` samples of `model` reading `truth` throughout: a
/// reading over one loop period.
beeloop::Vec3 MeanOfSamples(beeloop::sensors::GyroModel& model, const beeloop::Vec3& truth,
                            long samples) {
  const std::array<double, 3> value = {truth.x, truth.y, truth.z};
  std::array<double, 3> sum{};
  for (long k = 0; k < samples; ++k) {
    const std::array<double, 3> s = model.Sample(value);
    for (int i = 0; i < 3; ++i) sum[i] += s[i];
  }
  const double n = static_cast<double>(samples);
  return {sum[0] / n, sum[1] / n, sum[2] / n};
}

/// A MEMS rate gyro and strapdown integration: the reading's body rates are
/// the mean of the gyro's samples over the loop period (the true rate held
/// over it), and its attitude integrates the previous reading's rates from
/// the true attitude at the first read (an initial alignment). A planar body
/// keeps a planar attitude: psi integrates the rate about z.
class MemsGyro : public beeloop::IImu {
 protected:
  void DoConfigure(const beeloop::ParameterSet& p) override {
    config_.sample_rate_hz = p.GetDouble("sample_rate_hz");
    config_.rate_noise_density = p.GetDouble("rate_noise_density_dps") * kRadPerDeg;
    config_.bias_instability = p.GetDouble("bias_instability_dph") * kRadPerDeg / 3600;
    config_.rate_random_walk = p.GetDouble("rate_random_walk");
    config_.scale_factor_error = p.GetDouble("scale_factor_error");
    config_.turn_on_bias = p.GetDouble("turn_on_bias_dps") * kRadPerDeg;
    cost_ = {p.GetDouble("cost_mass_mg"), p.GetDouble("cost_power_mW")};
  }
  void DoStart() override {
    // The gyro's clock must tick a whole number of times a loop period, or
    // its bias processes would run on another time base than the loop's.
    const double per_tick = context().loop_period_s * config_.sample_rate_hz;
    if (per_tick < 1 - 1e-9 || std::abs(per_tick - std::round(per_tick)) > 1e-6) {
      std::ostringstream why;
      why << "expected a whole multiple of the loop rate (" << 1 / context().loop_period_s
          << " Hz), found " << config_.sample_rate_hz << " Hz";
      throw beeloop::ParameterError("sample_rate_hz", why.str());
    }
    samples_per_tick_ = std::lround(per_tick);
    gyro_.emplace(config_, context().seed);
    started_ = false;
  }
  beeloop::Attitude DoRead(double, double period_s, const beeloop::BodyState& truth) override {
    const bool planar = std::isfinite(truth.planar_psi_rad);
    if (!started_) {
      orientation_ = truth.orientation;
      psi_ = truth.planar_psi_rad;
      started_ = true;
    } else if (planar) {
      psi_ += rates_.z * period_s;
    } else {
      orientation_ =
          (orientation_ * beeloop::Quaternion::FromRotationVector(rates_ * period_s)).Normalized();
    }
    rates_ = MeanOfSamples(*gyro_, truth.angular_velocity_body_radps, samples_per_tick_);
    if (planar) return beeloop::Attitude::Planar(psi_, rates_.z);
    return {orientation_, rates_, kNaN};
  }
  beeloop::CostEstimate DoCost() const override { return cost_; }

 private:
  beeloop::sensors::GyroConfig config_;
  std::optional<beeloop::sensors::GyroModel> gyro_;
  beeloop::CostEstimate cost_;

 protected:
  long samples_per_tick_ = 1;

 private:
  bool started_ = false;
  beeloop::Quaternion orientation_;
  double psi_ = 0;
  beeloop::Vec3 rates_;
};
BEELOOP_REGISTER_CLASS(beeloop::IImu, MemsGyro, "mems_gyro",
                       "A MEMS rate gyro (ICM-42688-P noise) integrated into an attitude",
                       kGyroParams)

constexpr double kStandardGravityMps2 = 9.80665;  ///< the g of a datasheet's ug
/// The gravity the plants fly in (rigid_body, planar_body: 9.81 m/s^2).
constexpr double kPlantGravityMps2 = 9.81;

constexpr beeloop::ParamSpec kAccelerometerParams[] = {
    {"accel_noise_density_ug", beeloop::ParamType::kDouble, "ug/sqrt(Hz)", "70", 0, 1e5, nullptr,
     "Accelerometer velocity random walk (TDK InvenSense ICM-42688-P datasheet: 70 ug/sqrt(Hz))"},
    {"accel_bias_instability_ug", beeloop::ParamType::kDouble, "ug", "40", 0, 1e6, nullptr,
     "Accelerometer bias instability, the Allan floor over 0.664 (not in the ICM-42688-P "
     "datasheet: a consumer MEMS figure; docs/sensor.md)"},
    {"accel_random_walk", beeloop::ParamType::kDouble, "m/s^2/sqrt(s)", "3e-6", 0, 1, nullptr,
     "Accelerometer bias random walk (an assumption: the Allan floor holds to about 10^4 s)"},
    {"accel_scale_factor_error", beeloop::ParamType::kDouble, "", "0", -0.5, 0.5, nullptr,
     "Accelerometer scale factor error (the ICM-42688-P's sensitivity tolerance is +-0.5 %)"},
    {"accel_turn_on_bias_mg", beeloop::ParamType::kDouble, "mg", "0", 0, 1000, nullptr,
     "Standard deviation of the constant accelerometer bias drawn per run seed (the "
     "ICM-42688-P's zero-g offset is +-20 mg before calibration)"},
};
constexpr auto kImuParams = beeloop::JoinParams(kGyroParams, kAccelerometerParams);

/// mems_gyro with the accelerometer of the same 6-axis part. What an
/// accelerometer reads is the specific force; its samples over a loop period
/// average to the mean specific force over the period, which the body's
/// change of velocity gives exactly: (v_k - v_{k-1}) / T less gravity, turned
/// into body axes by the orientation at the middle of the period (the mean
/// of the turning axes to second order in the turn). Its error terms are the
/// gyro's, with their own figures and their own seed.
class MemsImu final : public MemsGyro {
 private:
  void DoConfigure(const beeloop::ParameterSet& p) override {
    MemsGyro::DoConfigure(p);
    accel_config_.sample_rate_hz = p.GetDouble("sample_rate_hz");
    accel_config_.rate_noise_density =
        p.GetDouble("accel_noise_density_ug") * 1e-6 * kStandardGravityMps2;
    accel_config_.bias_instability =
        p.GetDouble("accel_bias_instability_ug") * 1e-6 * kStandardGravityMps2;
    accel_config_.rate_random_walk = p.GetDouble("accel_random_walk");
    accel_config_.scale_factor_error = p.GetDouble("accel_scale_factor_error");
    accel_config_.turn_on_bias = p.GetDouble("accel_turn_on_bias_mg") * 1e-3 * kStandardGravityMps2;
  }
  void DoStart() override {
    MemsGyro::DoStart();
    // Its own streams: the seed turned by a constant, so that the gyro's
    // draws are those of mems_gyro with the same seed.
    accel_.emplace(accel_config_, context().seed ^ 0xacce1e7012345678ULL);
    have_previous_ = false;
    specific_force_ = {kNaN, kNaN, kNaN};
  }
  beeloop::Attitude DoRead(double time_s, double period_s,
                           const beeloop::BodyState& truth) override {
    const beeloop::Attitude a = MemsGyro::DoRead(time_s, period_s, truth);
    // Sampled every period, the first too (reading zero, then NaN), so that the
    // bias processes keep the loop's time base.
    beeloop::Vec3 mean;
    if (have_previous_) {
      const beeloop::Vec3 f_world =
          (1 / period_s) * (truth.velocity_world_mps - previous_velocity_) +
          beeloop::Vec3{0, 0, kPlantGravityMps2};
      const beeloop::Quaternion mid =
          previous_orientation_ *
          beeloop::Quaternion::FromRotationVector(
              0.5 * (previous_orientation_.Conjugate() * truth.orientation).RotationVector());
      mean = mid.Conjugate().Rotate(f_world);
    }
    specific_force_ = MeanOfSamples(*accel_, mean, samples_per_tick_);
    if (!have_previous_) specific_force_ = {kNaN, kNaN, kNaN};
    previous_velocity_ = truth.velocity_world_mps;
    previous_orientation_ = truth.orientation;
    have_previous_ = true;
    return a;
  }
  beeloop::Vec3 DoSpecificForce() const override { return specific_force_; }

  beeloop::sensors::GyroConfig accel_config_;
  std::optional<beeloop::sensors::GyroModel> accel_;
  bool have_previous_ = false;
  beeloop::Vec3 previous_velocity_;
  beeloop::Quaternion previous_orientation_;
  beeloop::Vec3 specific_force_ = {kNaN, kNaN, kNaN};
};
BEELOOP_REGISTER_CLASS(beeloop::IImu, MemsImu, "mems_imu",
                       "mems_gyro with the part's accelerometer (ICM-42688-P noise): the specific "
                       "force for the controller",
                       kImuParams)

}  // namespace
