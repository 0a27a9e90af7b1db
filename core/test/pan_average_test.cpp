// The calibration pan's mean flow (core/src/pan_average.hpp): with measured
// frame intervals it must give the pan's true image speed however the
// intervals jitter, which the plain mean of per-frame flows does not.

#include "pan_average.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

namespace {

using beeloop::FlowEstimate;
using beeloop::detail::PanAverage;

TEST(PanAverageTest, WithMeasuredIntervalsItIsTheDisplacementOverTheTime) {
  // The scene moves 0.5 px per frame; the device's intervals jitter by up to
  // +-40 % around 10 ms. A flow plugin reports 0.5 px / interval per frame.
  const std::vector<double> intervals = {0.010, 0.006, 0.014, 0.009, 0.012, 0.007, 0.013, 0.009};
  PanAverage average;
  double t = 1.0, plain = 0, total_time = 0;
  average.Add(FlowEstimate{}, t);  // the first frame: no predecessor, no flow
  for (double dt : intervals) {
    t += dt;
    const double u = 0.5 / dt;
    average.Add(FlowEstimate{t, u, -2 * u, 1, 100}, t);
    plain += u;
    total_time += dt;
  }
  ASSERT_EQ(average.count(), static_cast<int>(intervals.size()));
  const double truth = 0.5 * intervals.size() / total_time;  // px/s
  EXPECT_NEAR(average.Mean().first, truth, 1e-9 * truth);
  EXPECT_NEAR(average.Mean().second, -2 * truth, 1e-9 * truth);
  // The plain mean reads high by the jitter (mean of 1/dt > 1/mean of dt).
  EXPECT_GT(plain / intervals.size(), 1.05 * truth);
}

TEST(PanAverageTest, WithoutExposureTimesItIsThePlainMeanAfterTheFirstFrame) {
  PanAverage average;
  average.Add(FlowEstimate{0, 100, 0, 1, 1}, std::nan(""));  // first: not counted
  average.Add(FlowEstimate{0, 1, 4, 1, 1}, std::nan(""));
  average.Add(FlowEstimate{0, 2, 5, 1, 1}, std::nan(""));
  average.Add(FlowEstimate{0, 6, 0, 1, 1}, std::nan(""));
  ASSERT_EQ(average.count(), 3);
  EXPECT_EQ(average.Mean().first, 3.0);
  EXPECT_EQ(average.Mean().second, 3.0);
}

}  // namespace
