#pragma once
/// Position and velocity of a 6-DOF body from the translation its sensors'
/// flow fits give (FlowEstimate::translation_over_depth_per_s, each sensor's
/// velocity over the distance of its fit's depth plane), fused in a small
/// Kalman filter with the body's own dynamics (docs/control.md, "Flow-based
/// 6-DOF hover").
///
/// State: [X, Y, Z, X', Y', Z'] (world). The attitude and body rates are the
/// attitude source's (a gyro), not estimated here. Prediction: the thrust
/// along x_b over the mass (or an accelerometer's specific force), turned to
/// world by the known attitude, minus gravity, with white acceleration noise
/// for what it leaves out (the thrust model: the wind's drag; the
/// accelerometer: its noise and the attitude's error times g). Measurement: a sensor whose plane is
/// the ground under it sees V / h, h = Z - ground height; times the estimated h and turned to world
/// through its mount and the attitude, it is the world velocity, with its fit's sigma times h as
/// noise. Position is the integral of velocity: flow observes no absolute position (it drifts, as
/// the paper's estimate does).

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <limits>

namespace beeloop::control {

struct FlowStateEstimator3dOptions {
  double acceleration_noise_mps2 = 1.0;  ///< white acceleration, one sigma per axis
  double measurement_floor_mps = 0.01;   ///< the smallest measurement sigma used
  double ground_height_m = 0.0;          ///< the depth plane's height (flat ground)
  double min_height_m = 0.05;            ///< below it no measurement is taken
};

class FlowStateEstimator3d {
 public:
  explicit FlowStateEstimator3d(const FlowStateEstimator3dOptions& options = {});

  /// Starts from a known position and velocity (an initial alignment), with
  /// no uncertainty.
  void Reset(const Eigen::Vector3d& position_world_m, const Eigen::Vector3d& velocity_world_mps);

  /// Advances by dt_s under the specific force `acceleration_world_mps2`
  /// (thrust over mass, or an accelerometer's reading, in world axes;
  /// gravity is added here), with white acceleration noise of
  /// `acceleration_noise_mps2` for what it leaves out (NaN: the options').
  void Predict(double dt_s, const Eigen::Vector3d& acceleration_world_mps2,
               double acceleration_noise_mps2 = std::numeric_limits<double>::quiet_NaN());

  /// One sensor's fitted translation over depth, V / d in its own axes, and
  /// its sigma; `sensor_to_world` the sensor's orientation (attitude times
  /// mount). Returns false (and changes nothing) when the height is under
  /// min_height_m or a number is not finite.
  bool UpdateTranslation(const Eigen::Vector3d& translation_over_depth_per_s,
                         const Eigen::Vector3d& sigma_per_s,
                         const Eigen::Quaterniond& sensor_to_world);

  [[nodiscard]] Eigen::Vector3d position_world_m() const { return x_.head<3>(); }
  [[nodiscard]] Eigen::Vector3d velocity_world_mps() const { return x_.tail<3>(); }
  [[nodiscard]] const Eigen::Matrix<double, 6, 6>& covariance() const { return p_; }

 private:
  FlowStateEstimator3dOptions options_;
  Eigen::Matrix<double, 6, 1> x_ = Eigen::Matrix<double, 6, 1>::Zero();
  Eigen::Matrix<double, 6, 6> p_ = Eigen::Matrix<double, 6, 6>::Zero();
};

}  // namespace beeloop::control
