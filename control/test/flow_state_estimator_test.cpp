#include "beeloop/control/flow_state_estimator.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>

namespace beeloop::control {
namespace {

using ::testing::HasSubstr;
using ::testing::ThrowsMessage;

TEST(FlowStateEstimatorTest, SignedGainsGiveBodyVelocities) {
  // Gains as calibrated by panning at +1 m/s (docs/frames.md): up gives flow v = +120 px/s,
  // +X gives flow u = -80 px/s.
  FlowStateEstimatorConfig config;
  config.gain_v_px_per_m = 120.0;
  config.gain_u_px_per_m = -80.0;
  FlowStateEstimator estimator(config);
  // Moving up at 0.5 m/s and towards -X at 0.25 m/s.
  const HoverState x = estimator.Update(+60.0, 60.0, 0.01, 0.1, -0.2);
  EXPECT_DOUBLE_EQ(x(kXDot), 0.5);
  EXPECT_DOUBLE_EQ(x(kYDot), -0.75);  // 60 px/s along u / (-80 px/s per m/s)
  EXPECT_DOUBLE_EQ(x(kPsi), 0.1);     // ideal attitude source
  EXPECT_DOUBLE_EQ(x(kPsiDot), -0.2);
}

TEST(FlowStateEstimatorTest, RotationGainsRemoveTheFlowOfYawAlone) {
  FlowStateEstimatorConfig config;
  config.gain_v_px_per_m = 100.0;
  config.gain_u_px_per_m = -100.0;
  config.rotation_u_px_per_rad = 12.0;  // texture centroid below the image centre
  config.rotation_v_px_per_rad = -3.0;
  FlowStateEstimator estimator(config);
  // Pure yaw at 0.5 rad/s: the flow is exactly the rotational part -> zero velocity.
  HoverState x = estimator.Update(6.0, -1.5, 0.01, 0.0, 0.5);
  EXPECT_DOUBLE_EQ(x(kXDot), 0.0);
  EXPECT_DOUBLE_EQ(x(kYDot), 0.0);
  // Yaw plus translation: only the translational part is read as velocity.
  x = estimator.Update(6.0 - 50.0, -1.5 + 20.0, 0.01, 0.0, 0.5);
  EXPECT_DOUBLE_EQ(x(kYDot), 0.5);
  EXPECT_DOUBLE_EQ(x(kXDot), 0.2);
  // With zero rotation gains (the paper's estimator) the same yaw reads as motion.
  FlowStateEstimator paper({100.0, -100.0});
  x = paper.Update(6.0, -1.5, 0.01, 0.0, 0.5);
  EXPECT_DOUBLE_EQ(x(kYDot), -0.06);
}

TEST(FlowStateEstimatorTest, PerPixelDerotationUsesThisFramesResponseAndTheMeasuredRate) {
  FlowStateEstimatorConfig config;
  config.gain_v_px_per_m = 100.0;
  config.gain_u_px_per_m = -100.0;
  config.rotation_u_px_per_rad = 50.0;  // a calibrated gain the per-frame response replaces
  config.attitude_rate_bias_radps = 0.1;
  FlowStateEstimator estimator(config);
  // Moving at 0.2 m/s along y_b (flow u -20) while turning at 0.4 rad/s measured as 0.5: this
  // frame's pixels put (8, -2) px/s per rad/s of yaw into the mean.
  const double rate = 0.5;
  const HoverState x =
      estimator.UpdateDerotated(-20.0 + 8.0 * rate, 60.0 - 2.0 * rate, 8.0, -2.0, 0.01, 0.0, 0.4);
  EXPECT_DOUBLE_EQ(x(kPsiDot), rate);
  EXPECT_NEAR(x(kYDot), 0.2, 1e-12);
  EXPECT_NEAR(x(kXDot), 0.6, 1e-12);
  EXPECT_THAT([&] { (void)estimator.UpdateDerotated(0, 0, std::nan(""), 0, 0.01, 0, 0); },
              ThrowsMessage<std::invalid_argument>(HasSubstr("rotational response")));
}

TEST(FlowStateEstimatorTest, PositionsIntegrateOverTheLoopPeriod) {
  FlowStateEstimatorConfig config;
  config.gain_v_px_per_m = 100.0;
  config.gain_u_px_per_m = -100.0;
  FlowStateEstimator estimator(config);
  // Constant 1 m/s up for 50 updates of 20 ms: x = 1 m; then 0.5 m/s along +y for 10 updates.
  for (int i = 0; i < 50; ++i) (void)estimator.Update(0.0, 100.0, 0.02, 0.0, 0.0);
  EXPECT_NEAR(estimator.estimate()(kX), 1.0, 1e-12);
  for (int i = 0; i < 10; ++i) (void)estimator.Update(-50.0, 0.0, 0.02, 0.0, 0.0);
  EXPECT_NEAR(estimator.estimate()(kX), 1.0, 1e-12);
  EXPECT_NEAR(estimator.estimate()(kY), 0.1, 1e-12);
  estimator.Reset();
  EXPECT_EQ(estimator.estimate(), HoverState::Zero());
}

TEST(FlowStateEstimatorTest, SeededNoiseIsReproducibleAndHasTheRightMoments) {
  FlowStateEstimatorConfig config;
  config.attitude_noise_std_rad = 0.02;
  config.attitude_rate_noise_std_radps = 0.5;
  config.attitude_bias_rad = 0.01;
  config.seed = 42;
  FlowStateEstimator a(config);
  FlowStateEstimator b(config);
  config.seed = 43;
  FlowStateEstimator c(config);
  const int n = 20000;
  double sum = 0.0, sum_sq = 0.0, rate_sum_sq = 0.0;
  bool differs = false;
  for (int i = 0; i < n; ++i) {
    const HoverState xa = a.Update(0.0, 0.0, 0.01, 0.3, 1.0);
    const HoverState xb = b.Update(0.0, 0.0, 0.01, 0.3, 1.0);
    const HoverState xc = c.Update(0.0, 0.0, 0.01, 0.3, 1.0);
    ASSERT_EQ(xa, xb);
    differs = differs || xa(kPsi) != xc(kPsi);
    const double e = xa(kPsi) - 0.3;
    sum += e;
    sum_sq += e * e;
    rate_sum_sq += (xa(kPsiDot) - 1.0) * (xa(kPsiDot) - 1.0);
  }
  EXPECT_TRUE(differs);
  const double mean = sum / n;
  const double std = std::sqrt(sum_sq / n - mean * mean);
  // Standard errors: 0.02 / sqrt(20000) = 1.4e-4 for the mean, ~0.5 % for the std.
  EXPECT_NEAR(mean, 0.01, 6e-4);
  EXPECT_NEAR(std, 0.02, 0.02 * 0.03);
  EXPECT_NEAR(std::sqrt(rate_sum_sq / n), 0.5, 0.5 * 0.03);
  // Reset replays the sequence.
  a.Reset();
  b.Reset();
  EXPECT_EQ(a.Update(0.0, 0.0, 0.01, 0.0, 0.0), b.Update(0.0, 0.0, 0.01, 0.0, 0.0));
}

TEST(FlowStateEstimatorTest, RejectsBadInput) {
  FlowStateEstimatorConfig config;
  config.gain_u_px_per_m = 0.0;
  EXPECT_THAT([&] { FlowStateEstimator e(config); },
              ThrowsMessage<std::invalid_argument>(HasSubstr("gain_u_px_per_m")));
  config = FlowStateEstimatorConfig{};
  config.attitude_noise_std_rad = -1.0;
  EXPECT_THAT([&] { FlowStateEstimator e(config); },
              ThrowsMessage<std::invalid_argument>(HasSubstr("attitude_noise_std_rad")));
  FlowStateEstimator ok;
  EXPECT_THAT([&] { (void)ok.Update(0.0, 0.0, 0.0, 0.0, 0.0); },
              ThrowsMessage<std::invalid_argument>(HasSubstr("period_s > 0, found 0")));
}

}  // namespace
}  // namespace beeloop::control
