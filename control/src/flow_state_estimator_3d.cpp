#include "beeloop/control/flow_state_estimator_3d.hpp"

#include <Eigen/Dense>
#include <cmath>
#include <stdexcept>

namespace beeloop::control {

namespace {
constexpr double kGravityMps2 = 9.81;
}

FlowStateEstimator3d::FlowStateEstimator3d(const FlowStateEstimator3dOptions& options)
    : options_(options) {
  if (!(options.acceleration_noise_mps2 > 0) || !(options.measurement_floor_mps > 0) ||
      !std::isfinite(options.ground_height_m) || !(options.min_height_m > 0)) {
    throw std::invalid_argument(
        "FlowStateEstimator3d: expected positive noises and minimum height, a finite ground");
  }
}

void FlowStateEstimator3d::Reset(const Eigen::Vector3d& position_world_m,
                                 const Eigen::Vector3d& velocity_world_mps) {
  x_ << position_world_m, velocity_world_mps;
  p_.setZero();
}

void FlowStateEstimator3d::Predict(double dt_s, const Eigen::Vector3d& acceleration_world_mps2,
                                   double acceleration_noise_mps2) {
  const Eigen::Vector3d a = acceleration_world_mps2 - Eigen::Vector3d(0, 0, kGravityMps2);
  x_.head<3>() += x_.tail<3>() * dt_s + 0.5 * a * dt_s * dt_s;
  x_.tail<3>() += a * dt_s;
  Eigen::Matrix<double, 6, 6> f = Eigen::Matrix<double, 6, 6>::Identity();
  f.topRightCorner<3, 3>() = Eigen::Matrix3d::Identity() * dt_s;
  // White acceleration q over dt: the discrete constant-velocity model's noise.
  const double sigma = std::isnan(acceleration_noise_mps2) ? options_.acceleration_noise_mps2
                                                           : acceleration_noise_mps2;
  const double q = sigma * sigma;
  Eigen::Matrix<double, 6, 6> noise = Eigen::Matrix<double, 6, 6>::Zero();
  noise.topLeftCorner<3, 3>() = Eigen::Matrix3d::Identity() * q * std::pow(dt_s, 4) / 4;
  noise.topRightCorner<3, 3>() = Eigen::Matrix3d::Identity() * q * std::pow(dt_s, 3) / 2;
  noise.bottomLeftCorner<3, 3>() = noise.topRightCorner<3, 3>();
  noise.bottomRightCorner<3, 3>() = Eigen::Matrix3d::Identity() * q * dt_s * dt_s;
  p_ = f * p_ * f.transpose() + noise;
}

bool FlowStateEstimator3d::UpdateTranslation(const Eigen::Vector3d& translation_over_depth_per_s,
                                             const Eigen::Vector3d& sigma_per_s,
                                             const Eigen::Quaterniond& sensor_to_world) {
  const double height = x_(2) - options_.ground_height_m;
  if (!(height >= options_.min_height_m) || !translation_over_depth_per_s.allFinite() ||
      !sigma_per_s.allFinite()) {
    return false;
  }
  // The world velocity the sensor saw, and its noise turned to world.
  const Eigen::Matrix3d r = sensor_to_world.normalized().toRotationMatrix();
  const Eigen::Vector3d z = height * (r * translation_over_depth_per_s);
  Eigen::Matrix3d noise_sensor = Eigen::Matrix3d::Zero();
  for (int a = 0; a < 3; ++a) {
    const double s = std::max(height * sigma_per_s(a), options_.measurement_floor_mps);
    noise_sensor(a, a) = s * s;
  }
  const Eigen::Matrix3d noise = r * noise_sensor * r.transpose();
  // H = [0 I]: the innovation of the velocity.
  const Eigen::Matrix3d s = p_.bottomRightCorner<3, 3>() + noise;
  const Eigen::Matrix<double, 6, 3> gain = p_.rightCols<3>() * s.inverse();
  x_ += gain * (z - x_.tail<3>());
  p_ = (Eigen::Matrix<double, 6, 6>::Identity() -
        gain *
            (Eigen::Matrix<double, 3, 6>() << Eigen::Matrix3d::Zero(), Eigen::Matrix3d::Identity())
                .finished()) *
       p_;
  p_ = 0.5 * (p_ + p_.transpose());
  return true;
}

}  // namespace beeloop::control
