#pragma once
/// Reference LK: OpenCV's pyramidal Lucas-Kanade (cv::calcOpticalFlowPyrLK,
/// Bouguet's implementation) tracking a dense grid of points, then averaging,
/// as the paper did. No OpenCV type appears in this header.

#include <memory>

#include "beeloop/flow/flow_algorithm.hpp"

namespace beeloop::flow {

/// Parameters of LucasKanadeOpenCv. Defaults are OpenCV's own defaults.
struct LucasKanadeOpenCvOptions {
  /// Side of the square search window (cv winSize), px; odd, 3..63.
  int window_px = 21;
  /// Pyramid levels above full resolution (cv maxLevel), 0..8.
  int pyramid_levels = 3;
  /// Spacing of the tracked grid, px; 1 tracks every pixel. 1..64.
  int grid_step_px = 1;
  /// Pixels left out along each edge of the grid, px; >= 0.
  int margin_px = 0;
  /// Iteration limit per level (cv TermCriteria COUNT), 1..100.
  int max_iterations = 30;
  /// Stop when the update is below this, px (cv TermCriteria EPS); > 0.
  double epsilon_px = 0.01;
  /// cv minEigThreshold: smaller eigenvalue of OpenCV's spatial-gradient matrix
  /// divided by the window's pixel count, in OpenCV's internal units; >= 0.
  /// Points below it get status 0 and are dropped.
  double min_eigenvalue = 1e-4;
  /// Points whose cv err (mean absolute patch difference, levels) exceeds this
  /// are dropped; > 0. Infinity keeps every point with status 1.
  double max_error_level = 1e30;
  /// When > 0, the grid's spacing follows the frame: min(width, height) /
  /// grid_points px (at least 1), about grid_points x grid_points points at
  /// every size, so that a sweep over resolution tracks as many at each;
  /// grid_step_px is then unused. 0..1024.
  int grid_points = 0;
};

/// Tracks each grid point with cv::calcOpticalFlowPyrLK and averages the
/// displacements of points with status 1 and err <= max_error_level.
/// Confidence = kept points / grid points. The dense field holds the tracked
/// grid points (valid = 1) and zeros elsewhere. OpenCV allocates its pyramids
/// inside each call; the point buffers are kept in the object.
class LucasKanadeOpenCv final : public FlowAlgorithm {
 public:
  /// @throws std::invalid_argument for out-of-range options (names the field).
  explicit LucasKanadeOpenCv(const LucasKanadeOpenCvOptions& options = {});
  ~LucasKanadeOpenCv() override;

  [[nodiscard]] bool SupportsDense() const override { return true; }
  /// 2 margin_px + 1 so the grid holds at least one point, and at least 3.
  [[nodiscard]] double OperationsPerFrame(int width, int height) const override;
  [[nodiscard]] int MinimumSizePx() const override;
  [[nodiscard]] const char* Name() const override { return "lucas_kanade_opencv"; }
  [[nodiscard]] const LucasKanadeOpenCvOptions& options() const { return options_; }

 private:
  struct Impl;
  FlowResult DoCompute(ImageView previous, ImageView current) override;
  FlowResult DoComputeDense(ImageView previous, ImageView current, DenseField* field) override;
  FlowResult Run(ImageView previous, ImageView current, DenseField* field);
  /// The grid's spacing for frames of this size (grid_points or grid_step_px).
  [[nodiscard]] int GridStep(int width, int height) const;

  LucasKanadeOpenCvOptions options_;
  std::unique_ptr<Impl> impl_;
};

}  // namespace beeloop::flow
