#include "beeloop/flow/lucas_kanade_opencv.hpp"

#include <algorithm>
#include <cmath>
#include <opencv2/core.hpp>
#include <opencv2/video/tracking.hpp>
#include <stdexcept>
#include <string>
#include <vector>

namespace beeloop::flow {

struct LucasKanadeOpenCv::Impl {
  int width = 0;
  int height = 0;
  std::vector<cv::Point2f> points;
  std::vector<cv::Point2f> tracked;
  std::vector<unsigned char> status;
  std::vector<float> error;
};

namespace {

cv::Mat Wrap(ImageView image) {
  // cv::Mat has no const view; the data is only read.
  return {image.height, image.width, CV_8UC1, const_cast<std::uint8_t*>(image.data),
          static_cast<std::size_t>(image.stride_bytes)};
}

void Require(bool ok, const std::string& what, double found) {
  if (!ok) {
    throw std::invalid_argument("LucasKanadeOpenCv: expected " + what + ", found " +
                                std::to_string(found));
  }
}

}  // namespace

LucasKanadeOpenCv::LucasKanadeOpenCv(const LucasKanadeOpenCvOptions& options)
    : options_(options), impl_(std::make_unique<Impl>()) {
  Require(options.window_px >= 3 && options.window_px <= 63 && options.window_px % 2 == 1,
          "window_px odd in 3..63", options.window_px);
  Require(options.pyramid_levels >= 0 && options.pyramid_levels <= 8, "pyramid_levels in 0..8",
          options.pyramid_levels);
  Require(options.grid_step_px >= 1 && options.grid_step_px <= 64, "grid_step_px in 1..64",
          options.grid_step_px);
  Require(options.grid_points >= 0 && options.grid_points <= 1024, "grid_points in 0..1024",
          options.grid_points);
  Require(options.margin_px >= 0, "margin_px >= 0", options.margin_px);
  Require(options.max_iterations >= 1 && options.max_iterations <= 100, "max_iterations in 1..100",
          options.max_iterations);
  Require(options.epsilon_px > 0.0 && std::isfinite(options.epsilon_px), "epsilon_px > 0",
          options.epsilon_px);
  Require(options.min_eigenvalue >= 0.0 && std::isfinite(options.min_eigenvalue),
          "min_eigenvalue >= 0", options.min_eigenvalue);
  Require(options.max_error_level > 0.0, "max_error_level > 0", options.max_error_level);
}

LucasKanadeOpenCv::~LucasKanadeOpenCv() = default;

int LucasKanadeOpenCv::MinimumSizePx() const { return std::max(3, 2 * options_.margin_px + 1); }

int LucasKanadeOpenCv::GridStep(int width, int height) const {
  if (options_.grid_points == 0) return options_.grid_step_px;
  return std::max(1, std::min(width, height) / options_.grid_points);
}

FlowResult LucasKanadeOpenCv::DoCompute(ImageView previous, ImageView current) {
  return Run(previous, current, nullptr);
}

FlowResult LucasKanadeOpenCv::DoComputeDense(ImageView previous, ImageView current,
                                             DenseField* field) {
  return Run(previous, current, field);
}

FlowResult LucasKanadeOpenCv::Run(ImageView previous, ImageView current, DenseField* field) {
  Impl& impl = *impl_;
  if (impl.width != previous.width || impl.height != previous.height) {
    impl.width = previous.width;
    impl.height = previous.height;
    impl.points.clear();
    const int m = options_.margin_px;
    const int step = GridStep(previous.width, previous.height);
    for (int y = m; y < previous.height - m; y += step) {
      for (int x = m; x < previous.width - m; x += step) {
        impl.points.emplace_back(static_cast<float>(x), static_cast<float>(y));
      }
    }
  }
  FlowResult result;
  if (impl.points.empty()) return result;
  const cv::TermCriteria criteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS,
                                  options_.max_iterations, options_.epsilon_px);
  const auto rotation = RotationalField::For(previous.width, previous.height, focal_ratio());
  const double turn = turn_prior();
  int flags = 0;
  // As LK: a turn that moves the edge by a quarter of the frame or more can
  // only come from a bad attitude, and is not used.
  const double edge_px = 0.5 * std::abs(turn) *
                         std::max(focal_ratio() * previous.height, previous.width / focal_ratio());
  if (turn != 0.0 && edge_px < 0.25 * std::min(previous.width, previous.height)) {
    // Start each point at its place after the turn (OpenCV scales the guess per level).
    impl.tracked.resize(impl.points.size());
    for (std::size_t i = 0; i < impl.points.size(); ++i) {
      const cv::Point2f& p = impl.points[i];
      impl.tracked[i] = {static_cast<float>(p.x + turn * rotation.dx_px(p.x, p.y)),
                         static_cast<float>(p.y + turn * rotation.dy_px(p.x, p.y))};
    }
    flags = cv::OPTFLOW_USE_INITIAL_FLOW;
  }
  cv::calcOpticalFlowPyrLK(Wrap(previous), Wrap(current), impl.points, impl.tracked, impl.status,
                           impl.error, cv::Size(options_.window_px, options_.window_px),
                           options_.pyramid_levels, criteria, flags, options_.min_eigenvalue);
  double sum_u = 0.0;
  double sum_v = 0.0;
  double sum_x = 0.0;  // the kept points' coordinates, for the rotational response
  double sum_y = 0.0;
  int kept = 0;
  for (std::size_t i = 0; i < impl.points.size(); ++i) {
    const double u = impl.tracked[i].x - impl.points[i].x;
    const double v = impl.tracked[i].y - impl.points[i].y;
    const bool ok = impl.status[i] != 0 && impl.error[i] <= options_.max_error_level &&
                    std::isfinite(u) && std::isfinite(v);
    if (!ok) continue;
    sum_u += u;
    sum_v += v;
    sum_x += impl.points[i].x;
    sum_y += impl.points[i].y;
    ++kept;
    if (field != nullptr) {
      const auto index = static_cast<std::size_t>(impl.points[i].y) * field->width +
                         static_cast<std::size_t>(impl.points[i].x);
      field->u_px[index] = static_cast<float>(u);
      field->v_px[index] = static_cast<float>(v);
      field->valid[index] = 1;
    }
  }
  if (kept == 0) return result;
  result.dx_px = sum_u / kept;
  result.dy_px = sum_v / kept;
  result.valid_pixels = kept;
  result.confidence = static_cast<double>(kept) / static_cast<double>(impl.points.size());
  // The mean over the kept points of their rotational field (linear: the field at their centroid).
  result.rotation_dx_px_per_rad = rotation.dx_px(0.0, sum_y / kept);
  result.rotation_dy_px_per_rad = rotation.dy_px(sum_x / kept, 0.0);
  return result;
}

// An upper bound from the algorithm's structure (OpenCV's loops are not ours
// to count): per grid point and pyramid level, the window's gradients and
// structure tensor (Scharr derivatives 10 and three products with their sums,
// 16, a pixel), then at most max_iterations of a bilinear patch (8) and two
// multiply-adds per pixel (4); the pyramids and derivative images 30 a pixel.
double LucasKanadeOpenCv::OperationsPerFrame(int width, int height) const {
  const double step = GridStep(width, height), m = options_.margin_px;
  const double points = std::max(0.0, std::floor((width - 2 * m + step - 1) / step)) *
                        std::max(0.0, std::floor((height - 2 * m + step - 1) / step));
  const double window = static_cast<double>(options_.window_px) * options_.window_px;
  const double levels = options_.pyramid_levels + 1;
  return 30.0 * width * height * 4.0 / 3.0 +
         points * levels * window * (26.0 + 12.0 * options_.max_iterations);
}

}  // namespace beeloop::flow
