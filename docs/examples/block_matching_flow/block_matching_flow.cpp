// Global block matching: the whole-frame shift (within +-max_shift_px) that
// minimises the mean squared difference between the previous and current
// frame, refined to subpixel precision by a parabola through the cost at the
// best integer shift and its two neighbours, per axis.
//
// A worked example for docs/writing-plugins.md: one class, two parameters,
// registered with one macro, loaded by `beeloop run` through BEELOOP_PLUGIN_PATH.

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <vector>

#include "beeloop/core/plugin.hpp"

namespace {

constexpr beeloop::ParamSpec kParams[] = {
    {"max_shift_px", beeloop::ParamType::kInt, "px", "2", 1, 8, nullptr,
     "Largest shift searched along each axis"},
    {"min_contrast", beeloop::ParamType::kDouble, "ADC codes", "2", 0, 255, nullptr,
     "Frames whose mean absolute gradient is below this carry no flow (confidence 0)"},
};

class BlockMatchingFlow final : public beeloop::IFlow {
 private:
  void DoConfigure(const beeloop::ParameterSet& params) override {
    max_shift_ = static_cast<int>(params.GetInt("max_shift_px"));
    min_contrast_ = params.GetDouble("min_contrast");
  }

  void DoStart() override { previous_ = beeloop::Image(); }

  /// Mean squared difference between previous(x, y) and current(x + dx, y + dy).
  /// Squared, not absolute: near its minimum the cost is then close to a
  /// parabola, so the subpixel fit below is unbiased for smooth images.
  double Cost(const beeloop::Image& current, int dx, int dy) const {
    const int m = max_shift_;
    double sum = 0;
    for (int y = m; y < current.height() - m; ++y) {
      for (int x = m; x < current.width() - m; ++x) {
        const double d = double(previous_.at(x, y)) - double(current.at(x + dx, y + dy));
        sum += d * d;
      }
    }
    return sum / double((current.width() - 2 * m) * (current.height() - 2 * m));
  }

  beeloop::FlowEstimate DoStep(const beeloop::SensorFrame& frame) override {
    beeloop::FlowEstimate out;
    const beeloop::Image& current = frame.image;
    const int m = max_shift_;
    const bool comparable = previous_.width() == current.width() &&
                            previous_.height() == current.height() && current.width() > 2 * m + 2 &&
                            current.height() > 2 * m + 2;
    if (comparable && Contrast(current) >= min_contrast_) {
      const int side = 2 * m + 1;
      std::vector<double> cost(side * side);
      int best = 0;
      for (int dy = -m; dy <= m; ++dy) {
        for (int dx = -m; dx <= m; ++dx) {
          const int i = (dy + m) * side + (dx + m);
          cost[i] = Cost(current, dx, dy);
          if (cost[i] < cost[best]) best = i;
        }
      }
      const int bx = best % side - m, by = best / side - m;
      auto at = [&](int dx, int dy) { return cost[(dy + m) * side + (dx + m)]; };
      auto vertex = [](double left, double mid, double right) {
        const double curvature = left - 2 * mid + right;
        return curvature > 0 ? 0.5 * (left - right) / curvature : 0.0;
      };
      double sx = bx, sy = by;
      if (std::abs(bx) < m) sx += vertex(at(bx - 1, by), at(bx, by), at(bx + 1, by));
      if (std::abs(by) < m) sy += vertex(at(bx, by - 1), at(bx, by), at(bx, by + 1));
      const double rate = 1.0 / context().loop_period_s;
      out.flow_x_px_per_s = sx * rate;
      out.flow_y_px_per_s = sy * rate;
      out.confidence = 1;
      out.valid_pixels = (current.width() - 2 * m) * (current.height() - 2 * m);
    }
    previous_ = current;
    return out;
  }

  static double Contrast(const beeloop::Image& image) {
    double sum = 0;
    for (int y = 0; y < image.height(); ++y) {
      for (int x = 1; x < image.width(); ++x)
        sum += std::abs(int(image.at(x, y)) - int(image.at(x - 1, y)));
    }
    return sum / double(image.height() * (image.width() - 1));
  }

  int max_shift_ = 2;
  double min_contrast_ = 2;
  beeloop::Image previous_;
};

}  // namespace

BEELOOP_REGISTER_CLASS(beeloop::IFlow, BlockMatchingFlow, "block_matching",
                       "Example out-of-tree plugin: global block matching with parabolic subpixel",
                       kParams)
