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

}  // namespace beeloop::detail
