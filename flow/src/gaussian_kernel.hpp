#pragma once
/// The prefilter's kernel, apart from LucasKanade so that a test can hold its
/// width against the Gaussian's own moments.

#include <cmath>
#include <cstddef>
#include <vector>

namespace beeloop::flow::detail {

/// A Gaussian of `sigma_px` (> 0) sampled at the integers -r..r, r = ceil(3
/// sigma), normalised to sum 1 so that a flat image stays flat.
inline std::vector<float> SampledGaussian(double sigma_px) {
  const int r = static_cast<int>(std::ceil(3.0 * sigma_px));
  std::vector<double> taps(static_cast<std::size_t>(2 * r + 1));
  double total = 0.0;
  for (int i = -r; i <= r; ++i) {
    taps[static_cast<std::size_t>(i + r)] = std::exp(-0.5 * i * i / (sigma_px * sigma_px));
    total += taps[static_cast<std::size_t>(i + r)];
  }
  std::vector<float> kernel;
  kernel.reserve(taps.size());
  for (const double t : taps) kernel.push_back(static_cast<float>(t / total));
  return kernel;
}

}  // namespace beeloop::flow::detail
