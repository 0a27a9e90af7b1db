#pragma once
/// The mean flow of a calibration pan (paper Section II-E), shared by the
/// loop's calibration and `beeloop replay`, so that both give the same gain.
///
/// Every fresh frame after the first counts. With a simulated sensor (no
/// exposure times) it is the plain mean of the flow. With a device's exposure
/// times it is the flow weighted by each frame's measured interval, i.e. the
/// pan's whole image displacement over its whole measured time: a flow plugin
/// divides each frame's displacement by that frame's interval, and the plain
/// mean of d / dt over jittery intervals reads high (the mean of 1 / dt
/// exceeds 1 / the mean of dt); the weighted mean does not.

#include <cmath>
#include <utility>

#include "beeloop/core/types.hpp"

namespace beeloop::detail {

class PanAverage {
 public:
  /// One fresh frame's flow; `exposure_time_s` is the frame's (NaN if unknown).
  void Add(const FlowEstimate& flow, double exposure_time_s) {
    const bool first = !have_frame_;
    have_frame_ = true;
    const double dt = exposure_time_s - last_exposure_s_;
    last_exposure_s_ = exposure_time_s;
    if (first) return;  // the first frame has no predecessor
    sum_u_ += flow.flow_x_px_per_s;
    sum_v_ += flow.flow_y_px_per_s;
    ++count_;
    if (std::isfinite(dt) && dt > 0) {
      weighted_u_ += flow.flow_x_px_per_s * dt;
      weighted_v_ += flow.flow_y_px_per_s * dt;
      time_s_ += dt;
    } else {
      all_timed_ = false;
    }
  }
  [[nodiscard]] int count() const { return count_; }
  /// Mean (u, v) in px/s; call when count() > 0.
  [[nodiscard]] std::pair<double, double> Mean() const {
    if (all_timed_ && time_s_ > 0) return {weighted_u_ / time_s_, weighted_v_ / time_s_};
    return {sum_u_ / count_, sum_v_ / count_};
  }

 private:
  bool have_frame_ = false;
  bool all_timed_ = true;
  double last_exposure_s_ = std::nan("");
  double sum_u_ = 0, sum_v_ = 0;
  double weighted_u_ = 0, weighted_v_ = 0, time_s_ = 0;
  int count_ = 0;
};

}  // namespace beeloop::detail
