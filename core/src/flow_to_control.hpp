#pragma once
/// One tick's step from a sensor frame to the controller's input, shared by the
/// loop (Simulation) and `beeloop replay`, so that a replay calls the flow
/// plugin and the controller exactly as the loop did.

#include "beeloop/core/flow.hpp"
#include "beeloop/core/types.hpp"

namespace beeloop::detail {

/// The tick's flow: the plugin's Step on a fresh frame (remembered in `last`),
/// or, for a frame lost on the link, the last flow held and stamped with the
/// tick's time, rather than a repeated image read as zero motion. A blind
/// frame's flow is handed on with zero confidence, and so is the flow of the
/// first fresh frame after it: the pair it was computed from holds the blind
/// frame (`previous_blind` carries that from one fresh frame to the next).
inline FlowEstimate StepOrHoldFlow(IFlow& flow, const SensorFrame& frame, double time_s,
                                   FlowEstimate* last, bool* previous_blind) {
  if (!frame.fresh) {
    FlowEstimate held = *last;
    held.time_s = time_s;
    return held;
  }
  *last = flow.Step(frame);
  // A blind frame still becomes the plugin's previous frame, but its flow
  // carries no information: zero confidence, which estimators hold through.
  // Against the textured frame after it the "motion" is the texture
  // appearing (hundreds of px/s from a saturated frame), no information
  // either.
  if (frame.blind || *previous_blind) last->confidence = 0;
  *previous_blind = frame.blind;
  return *last;
}

/// What the controller is handed at a tick.
inline ControlInput MakeControlInput(double time_s, double period_s, const FlowEstimate& flow,
                                     const Attitude& attitude, const BodyState& true_state) {
  ControlInput input;
  input.time_s = time_s;
  input.period_s = period_s;
  input.flow = flow;
  input.attitude = attitude;
  input.true_state = true_state;
  return input;
}

}  // namespace beeloop::detail
