// The vehicle's attitude sources (the imu slot): the true attitude, a MEMS
// rate gyro (sensors::GyroModel) integrated into an attitude, and none (the
// attitude from the flow's fitted rates).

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

/// A MEMS rate gyro and strapdown integration: the reading's body rates are
/// the mean of the gyro's samples over the loop period (the true rate held
/// over it), and its attitude integrates the previous reading's rates from
/// the true attitude at the first read (an initial alignment). A planar body
/// keeps a planar attitude: psi integrates the rate about z.
class MemsGyro final : public beeloop::IImu {
 private:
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
    const long samples = samples_per_tick_;
    const std::array<double, 3> truth_radps = {truth.angular_velocity_body_radps.x,
                                               truth.angular_velocity_body_radps.y,
                                               truth.angular_velocity_body_radps.z};
    std::array<double, 3> sum{};
    for (long k = 0; k < samples; ++k) {
      const std::array<double, 3> s = gyro_->Sample(truth_radps);
      for (int i = 0; i < 3; ++i) sum[i] += s[i];
    }
    const double n = static_cast<double>(samples);
    rates_ = {sum[0] / n, sum[1] / n, sum[2] / n};
    if (planar) return beeloop::Attitude::Planar(psi_, rates_.z);
    return {orientation_, rates_, kNaN};
  }
  beeloop::CostEstimate DoCost() const override { return cost_; }

  beeloop::sensors::GyroConfig config_;
  std::optional<beeloop::sensors::GyroModel> gyro_;
  beeloop::CostEstimate cost_;
  long samples_per_tick_ = 1;
  bool started_ = false;
  beeloop::Quaternion orientation_;
  double psi_ = 0;
  beeloop::Vec3 rates_;
};
BEELOOP_REGISTER_CLASS(beeloop::IImu, MemsGyro, "mems_gyro",
                       "A MEMS rate gyro (ICM-42688-P noise) integrated into an attitude",
                       kGyroParams)

}  // namespace
