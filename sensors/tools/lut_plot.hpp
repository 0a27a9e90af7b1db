#pragma once
/// Fig. 7-style plot of a LUT: response to grey, red, green and blue ramps.

#include <opencv2/core.hpp>

#include "beeloop/sensors/intensity_lut.hpp"

namespace beeloop::sensors::tools {

/// A BGR image (width x height px) with axes, ticks, labels and a legend.
[[nodiscard]] cv::Mat PlotLutRamps(const IntensityLut& lut, int width_px = 960,
                                   int height_px = 640);

}  // namespace beeloop::sensors::tools
