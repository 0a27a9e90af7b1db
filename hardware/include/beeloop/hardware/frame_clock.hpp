#pragma once
/// Puts a device's frames on the run's time axis, so that flow divides by the
/// interval between the two frames it used, and no faster or slower clock,
/// stall or step makes that interval wrong.
///
/// Each fresh frame brings three times: the tick it was taken for (the run's
/// clock: the displayed world moved by the difference of two ticks), the
/// device's timestamp of its read-out, and the host's clock when it was
/// requested. The device's interval is checked twice:
///   - against the host's clock: the offset host - device is tracked by a
///     slow exponential fit (it follows the drift between two crystals), and a
///     frame whose offset leaves the fit by more than clock_step_tolerance_s,
///     or whose timestamp does not increase, is a clock step: its interval is
///     the host's, and the fit restarts at the new offset;
///   - against the ticks': an interval outside [1 - tolerance, 1 + tolerance]
///     times the ticks' interval is not believed either (after a stall the
///     loop runs catch-up ticks back to back while the displayed world still
///     moved a whole period per tick); the ticks' interval is used and the
///     frame is counted, as a catch-up frame when it was short.
/// docs/hardware.md states the defaults and why.

#include <cstdint>

namespace beeloop::hardware {

struct FrameClockConfig {
  /// Largest relative departure of a measured interval from the ticks'.
  double interval_tolerance = 0.5;
  /// Largest departure of host - device from its fit before it is a step, s.
  double clock_step_tolerance_s = 0.005;
  /// Weight of each new offset in the fit (a time constant of 1 / gain frames).
  double drift_gain = 0.02;
};

/// What became of one frame.
struct FrameTiming {
  double exposure_s = 0;  ///< on the run's time axis
  double interval_s = 0;  ///< since the previous frame (0 for the first)
  bool clock_step = false;
  bool fallback = false;  ///< the ticks' interval was used
  bool catch_up = false;  ///< of a fallback: the measured interval was short
};

struct FrameClockCounts {
  std::uint64_t clock_steps = 0;
  std::uint64_t interval_fallbacks = 0;
  std::uint64_t catch_up_frames = 0;
};

class FrameClock {
 public:
  explicit FrameClock(const FrameClockConfig& config = {}) : config_(config) {}

  /// Forgets the previous frame (a new run; the counts start again).
  void Reset() { *this = FrameClock(config_); }

  /// The next fresh frame: the tick's time (run axis), the device's timestamp
  /// and the host's clock at its request, all in seconds.
  FrameTiming Add(double tick_s, double device_s, double host_s);

  [[nodiscard]] const FrameClockCounts& counts() const { return counts_; }
  [[nodiscard]] const FrameClockConfig& config() const { return config_; }

 private:
  FrameClockConfig config_;
  FrameClockCounts counts_;
  bool have_previous_ = false;
  double previous_tick_s_ = 0;
  double previous_device_s_ = 0;
  double previous_host_s_ = 0;
  double previous_exposure_s_ = 0;
  double offset_fit_s_ = 0;  ///< host - device, tracked
};

}  // namespace beeloop::hardware
