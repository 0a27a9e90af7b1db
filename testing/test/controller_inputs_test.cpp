#include "beeloop/testing/controller_inputs.hpp"

#include <gtest/gtest.h>

namespace beeloop::testing {
namespace {

TEST(ControllerInputsTest, FlowIsGTimesVelocityPlusHTimesYawRate) {
  const FlowGain gain{-30, 40, 2, -3};
  BodyMotion motion;
  motion.ydot_body_mps = 0.5;
  motion.xdot_body_mps = -0.25;
  motion.psi_rad = 0.1;
  motion.psidot_radps = 2;
  const ControlInput in = InputFor(gain, motion, 3, 0.01);
  EXPECT_DOUBLE_EQ(in.time_s, 0.03);
  EXPECT_DOUBLE_EQ(in.flow.time_s, 0.03);
  EXPECT_EQ(in.period_s, 0.01);
  EXPECT_DOUBLE_EQ(in.flow.flow_x_px_per_s, -30 * 0.5 + 2 * 2);
  EXPECT_DOUBLE_EQ(in.flow.flow_y_px_per_s, 40 * -0.25 - 3 * 2);
  EXPECT_EQ(in.flow.confidence, 1);
  EXPECT_NEAR(in.attitude.PlanarPsi(), 0.1, 1e-15);
  EXPECT_EQ(in.attitude.PlanarPsidot(), 2);
}

TEST(ControllerInputsTest, SequencesOfRestMotionAndBlindness) {
  const auto hover = HoverInputs(4, 0.02);
  ASSERT_EQ(hover.size(), 4U);
  EXPECT_DOUBLE_EQ(hover[3].time_s, 0.06);
  EXPECT_EQ(hover[3].flow.flow_x_px_per_s, 0);
  EXPECT_EQ(hover[3].flow.confidence, 1);
  BodyMotion rising;
  rising.xdot_body_mps = 1;
  const auto up = ConstantMotionInputs(TypicalFlowGain(), rising, 2, 0.01);
  EXPECT_EQ(up[1].flow.flow_y_px_per_s, 32) << "rising moves the scene down the image";
  const auto blind = BlindInputs(2, 0.01);
  EXPECT_EQ(blind[0].flow.confidence, 0);
  EXPECT_EQ(blind[1].flow.valid_pixels, 0);
}

}  // namespace
}  // namespace beeloop::testing
