#pragma once
/// Inputs for testing controllers: the ControlInput the scheduler hands a
/// controller each tick, made from a known motion of the body through a known
/// flow gain, so that a test knows what the controller should estimate.

#include <vector>

#include "beeloop/core/types.hpp"

namespace beeloop::testing {

/// A gain like the one the hover job's calibration pan measures (64 px,
/// 90 deg, the meadow at hover): moving along +y_b (+X) by 1 m/s moves the
/// scene 32 px/s to the left, along +x_b (up) 32 px/s down; yaw alone adds no
/// mean flow (texture centred in the view).
inline FlowGain TypicalFlowGain() { return {-32.0, 32.0, 0.0, 0.0}; }

/// How the body moves during one tick, in body axes (docs/frames.md).
struct BodyMotion {
  double ydot_body_mps = 0;  ///< lateral, along y_b (+X at hover)
  double xdot_body_mps = 0;  ///< along the thrust axis x_b (+Z at hover)
  double psi_rad = 0;
  double psidot_radps = 0;
};

/// The input of tick `k` for a body moving at `motion`: the flow a sensor
/// with `gain` sees (u = G_lat ydot_b + H_u psidot, v = G_vert xdot_b + H_v
/// psidot) with full confidence, and the true attitude.
inline ControlInput InputFor(const FlowGain& gain, const BodyMotion& motion, int k,
                             double period_s) {
  ControlInput input;
  input.time_s = k * period_s;
  input.period_s = period_s;
  input.flow.time_s = input.time_s;
  input.flow.flow_x_px_per_s = gain.lateral_px_per_s_per_mps * motion.ydot_body_mps +
                               gain.rotation_u_px_per_s_per_radps * motion.psidot_radps;
  input.flow.flow_y_px_per_s = gain.vertical_px_per_s_per_mps * motion.xdot_body_mps +
                               gain.rotation_v_px_per_s_per_radps * motion.psidot_radps;
  input.flow.confidence = 1.0;
  input.flow.valid_pixels = 1;
  // The planar attitude: psi about z_b, rate psi' about z_b.
  input.attitude.orientation = PlanarOrientation(motion.psi_rad);
  input.attitude.angular_velocity_radps = {0, 0, motion.psidot_radps};
  return input;
}

/// `count` ticks of the same motion (InputFor for k = 0 .. count - 1).
inline std::vector<ControlInput> ConstantMotionInputs(const FlowGain& gain,
                                                      const BodyMotion& motion, int count,
                                                      double period_s) {
  std::vector<ControlInput> inputs;
  inputs.reserve(static_cast<std::size_t>(count));
  for (int k = 0; k < count; ++k) inputs.push_back(InputFor(gain, motion, k, period_s));
  return inputs;
}

/// `count` ticks of a level body at rest: zero flow, full confidence.
inline std::vector<ControlInput> HoverInputs(int count, double period_s) {
  return ConstantMotionInputs(TypicalFlowGain(), BodyMotion{}, count, period_s);
}

/// `count` ticks in which the flow carries nothing (confidence 0), as after
/// a lost frame or on a blank scene: the controller must still command something finite.
inline std::vector<ControlInput> BlindInputs(int count, double period_s) {
  std::vector<ControlInput> inputs = HoverInputs(count, period_s);
  for (ControlInput& input : inputs) {
    input.flow.confidence = 0;
    input.flow.valid_pixels = 0;
  }
  return inputs;
}

}  // namespace beeloop::testing
