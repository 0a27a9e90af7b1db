#pragma once
/// CLOCK_MONOTONIC in seconds: the one wall clock of the scheduler, the
/// replay and the streamed writers (wall-clock figures only; never in the
/// time series, which runs on virtual time).

#include <time.h>

namespace beeloop::detail {

inline double MonotonicNow() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

/// Seconds this thread has spent in IEnvironment::Render so far: the scheduler
/// reads it around a capture to split a sensor's time into the environment's
/// render and the sensor's own work (metadata.json -> timing.render_mean_s).
/// A counter in core, not a member of IEnvironment: plugins' layout stays.
inline double& ThreadRenderSeconds() {
  thread_local double seconds = 0;
  return seconds;
}

}  // namespace beeloop::detail
