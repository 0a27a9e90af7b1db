#pragma once
#include <limits>

#include "beeloop/core/component.hpp"

namespace beeloop {

/// The vehicle's own attitude source: what a gyro (and an attitude filter on
/// it) tells the vehicle about its orientation and body rates. The scheduler
/// reads it once a tick from the true state, and hands the reading to the
/// controller (ControlInput::attitude) and, turned into each sensor's axes,
/// to the flow (SensorFrame::attitude: the turn prior and de-rotation).
/// `ideal` returns the true attitude, the paper's set-up; `mems_gyro` a
/// modelled MEMS rate gyro integrated into an attitude; `mems_imu` the same
/// with the accelerometer of the same part (SpecificForce); `none` measures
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
  /// What an accelerometer beside the gyro read over the period that ended
  /// with the last Read: the specific force (the acceleration less gravity's:
  /// thrust, drag and the wind's push), m/s^2 in body axes. NaN in every
  /// component for a source without one (the default), and before a period
  /// has passed (at the first Read). The scheduler hands it to the controller
  /// (ControlInput::specific_force_body_mps2).
  [[nodiscard]] Vec3 SpecificForce() const { return DoSpecificForce(); }

 private:
  virtual Attitude DoRead(double time_s, double period_s, const BodyState& truth) = 0;
  virtual Vec3 DoSpecificForce() const {
    constexpr double n = std::numeric_limits<double>::quiet_NaN();
    return {n, n, n};
  }
};

}  // namespace beeloop
