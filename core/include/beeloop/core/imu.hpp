#pragma once
#include "beeloop/core/component.hpp"

namespace beeloop {

/// The vehicle's own attitude source: what a gyro (and an attitude filter on
/// it) tells the vehicle about its orientation and body rates. The scheduler
/// reads it once a tick from the true state, and hands the reading to the
/// controller (ControlInput::attitude) and, turned into each sensor's axes,
/// to the flow (SensorFrame::attitude: the turn prior and de-rotation).
/// `ideal` returns the true attitude, the paper's set-up; `mems_gyro` a
/// modelled MEMS rate gyro integrated into an attitude; `none` measures
/// nothing (Attitude::Unknown()), and the scheduler then integrates the body
/// rates the flow plugin fits to its field (FlowEstimate::rate_radps) from
/// the true attitude at the start, an initial alignment.
class IImu : public Component {
 public:
  static constexpr const char* kSlot = "imu";

  /// The attitude the vehicle knows at `time_s`, for the true state `truth`.
  /// Called once per loop tick, `period_s` apart. Either finite throughout, or
  /// Attitude::Unknown() (every component NaN) for a source that measures nothing.
  [[nodiscard]] Attitude Read(double time_s, double period_s, const BodyState& truth);

 private:
  virtual Attitude DoRead(double time_s, double period_s, const BodyState& truth) = 0;
};

}  // namespace beeloop
