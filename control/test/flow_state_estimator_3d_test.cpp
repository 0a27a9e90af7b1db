// FlowStateEstimator3d against a body moving on a known path: the velocity a
// sensor on any mount measures comes back in world axes, noisy measurements
// leave errors the filter's own covariance predicts, and heights under the
// minimum take no measurement.

#include "beeloop/control/flow_state_estimator_3d.hpp"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <numbers>
#include <random>

namespace beeloop::control {
namespace {

/// What a sensor at `sensor_to_world` over flat ground at height h measures
/// for the world velocity v: its velocity over the height, in its own axes.
Eigen::Vector3d Measured(const Eigen::Vector3d& v, double h,
                         const Eigen::Quaterniond& sensor_to_world) {
  return sensor_to_world.conjugate() * v / h;
}

// A ventral sensor (looking down) and a tilted one: each alone brings the
// world velocity back from its own axes, and the position integrates it.
TEST(FlowStateEstimator3dTest, ASensorOnAnyMountGivesTheWorldVelocity) {
  const Eigen::Vector3d velocity(0.2, -0.1, 0.05);
  for (const Eigen::Quaterniond& mount :
       {Eigen::Quaterniond(Eigen::AngleAxisd(-std::numbers::pi / 2, Eigen::Vector3d::UnitY())),
        Eigen::Quaterniond(Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()))}) {
    FlowStateEstimator3d estimator;
    estimator.Reset({0, 0, 0.5}, Eigen::Vector3d::Zero());
    Eigen::Vector3d position(0, 0, 0.5);
    const double dt = 0.01;
    for (int k = 0; k < 300; ++k) {
      position += velocity * dt;
      // Hovering: the thrust holds the weight.
      estimator.Predict(dt, Eigen::Vector3d(0, 0, 9.81));
      ASSERT_TRUE(estimator.UpdateTranslation(Measured(velocity, position.z(), mount),
                                              Eigen::Vector3d::Constant(1e-3), mount));
    }
    EXPECT_LT((estimator.velocity_world_mps() - velocity).norm(), 1e-3);
    EXPECT_LT((estimator.position_world_m() - position).norm(), 0.01);
  }
}

// With measurement noise of a known sigma and the true acceleration's noise,
// the velocity error's spread over a long run is what the filter's covariance
// says (within 15 %), and the filter leaves less of it than the raw measurement.
TEST(FlowStateEstimator3dTest, TheVelocityErrorIsWhatItsCovarianceSays) {
  FlowStateEstimator3dOptions options;
  options.acceleration_noise_mps2 = 0.5;
  // The body's random walk wanders far: a ground 1 km below keeps the height
  // (and so the measurement's scale) about constant wherever it goes.
  options.ground_height_m = -1000;
  FlowStateEstimator3d estimator(options);
  std::mt19937_64 rng(11);
  std::normal_distribution<double> unit(0.0, 1.0);
  const Eigen::Quaterniond down(Eigen::AngleAxisd(-std::numbers::pi / 2, Eigen::Vector3d::UnitY()));
  Eigen::Vector3d position(0, 0, 0.5), velocity = Eigen::Vector3d::Zero();
  estimator.Reset(position, velocity);
  const double dt = 0.01, sigma = 0.2 / 1000;  // 0.2 m/s at 1 km
  double square_error = 0, predicted = 0;
  int samples = 0;
  for (int k = 0; k < 20000; ++k) {
    // The body's acceleration is the white noise the filter assumes.
    const Eigen::Vector3d a(unit(rng), unit(rng), unit(rng));
    position += velocity * dt + 0.5 * options.acceleration_noise_mps2 * a * dt * dt;
    velocity += options.acceleration_noise_mps2 * a * dt;
    estimator.Predict(dt, Eigen::Vector3d(0, 0, 9.81));
    const Eigen::Vector3d noise(unit(rng), unit(rng), unit(rng));
    const Eigen::Vector3d measured =
        Measured(velocity, position.z() - options.ground_height_m, down) + sigma * noise;
    ASSERT_TRUE(estimator.UpdateTranslation(measured, Eigen::Vector3d::Constant(sigma), down));
    if (k < 1000) continue;  // past the start-up
    square_error += (estimator.velocity_world_mps() - velocity).squaredNorm() / 3;
    predicted += estimator.covariance().bottomRightCorner<3, 3>().trace() / 3;
    ++samples;
  }
  const double rms = std::sqrt(square_error / samples);
  EXPECT_NEAR(rms, std::sqrt(predicted / samples), 0.15 * rms);
  EXPECT_LT(rms, 0.5 * 0.2);  // under half the raw measurement's 0.2 m/s
}

TEST(FlowStateEstimator3dTest, UnderTheMinimumHeightNoMeasurementIsTaken) {
  FlowStateEstimator3d estimator;
  estimator.Reset({0, 0, 0.02}, Eigen::Vector3d::Zero());
  EXPECT_FALSE(
      estimator.UpdateTranslation({1, 0, 0}, {0.1, 0.1, 0.1}, Eigen::Quaterniond::Identity()));
  EXPECT_EQ(estimator.velocity_world_mps(), Eigen::Vector3d::Zero());
  estimator.Reset({0, 0, 0.5}, Eigen::Vector3d::Zero());
  EXPECT_FALSE(estimator.UpdateTranslation({std::nan(""), 0, 0}, {0.1, 0.1, 0.1},
                                           Eigen::Quaterniond::Identity()));
  EXPECT_THROW(FlowStateEstimator3d(FlowStateEstimator3dOptions{0.0}), std::invalid_argument);
}

}  // namespace
}  // namespace beeloop::control
