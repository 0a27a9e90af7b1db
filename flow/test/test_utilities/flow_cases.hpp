#pragma once
/// Shared fixtures for the flow tests. The exactly shifted texture pairs and
/// the textureless images are the installed helpers (beeloop/testing/frames.hpp),
/// the same a plugin project tests its flow with; only the comparison with
/// this library's FlowResult is here.

#include <cmath>

#include "beeloop/flow/flow_algorithm.hpp"
#include "beeloop/testing/frames.hpp"

namespace beeloop::flow::testing {

using beeloop::testing::ConstantImage;
using beeloop::testing::FramePair;
using beeloop::testing::Shift;
using beeloop::testing::ShiftAt;
using beeloop::testing::ShiftedPair;
using beeloop::testing::ShiftMagnitudesPx;
using beeloop::testing::VerticalStripes;

inline double FlowErrorPx(const FlowResult& result, Shift truth) {
  return std::hypot(result.dx_px - truth.dx_px, result.dy_px - truth.dy_px);
}

}  // namespace beeloop::flow::testing
