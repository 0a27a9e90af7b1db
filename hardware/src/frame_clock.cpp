#include "beeloop/hardware/frame_clock.hpp"

#include <cmath>

namespace beeloop::hardware {

FrameTiming FrameClock::Add(double tick_s, double device_s, double host_s) {
  FrameTiming t;
  const double offset = host_s - device_s;
  if (!have_previous_) {
    have_previous_ = true;
    offset_fit_s_ = offset;
    t.exposure_s = tick_s;
  } else {
    const double ticks = tick_s - previous_tick_s_;
    double measured = device_s - previous_device_s_;
    if (measured <= 0 || std::abs(offset - offset_fit_s_) > config_.clock_step_tolerance_s) {
      t.clock_step = true;
      ++counts_.clock_steps;
      measured = host_s - previous_host_s_;
      offset_fit_s_ = offset;  // the device's clock now runs from here
    } else {
      offset_fit_s_ += config_.drift_gain * (offset - offset_fit_s_);
    }
    t.interval_s = measured;
    const double low = ticks * (1 - config_.interval_tolerance);
    const double high = ticks * (1 + config_.interval_tolerance);
    if (!(measured >= low && measured <= high)) {
      t.fallback = true;
      t.catch_up = measured < low;
      ++counts_.interval_fallbacks;
      if (t.catch_up) ++counts_.catch_up_frames;
      t.interval_s = ticks;
    }
    t.exposure_s = previous_exposure_s_ + t.interval_s;
  }
  previous_tick_s_ = tick_s;
  previous_device_s_ = device_s;
  previous_host_s_ = host_s;
  previous_exposure_s_ = t.exposure_s;
  return t;
}

}  // namespace beeloop::hardware
