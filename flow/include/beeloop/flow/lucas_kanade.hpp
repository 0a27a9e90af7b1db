#pragma once
/// Fast dense Lucas-Kanade flow (Lucas & Kanade 1981), averaged to one vector.
/// Equations and the conditioning threshold: docs/flow-algorithms.md.

#include <array>
#include <vector>

#include "beeloop/flow/flow_algorithm.hpp"

namespace beeloop::flow {

/// Parameters of LucasKanade.
struct LucasKanadeOptions {
  /// Side of the square summation window, px; odd, 3..31.
  int window_px = 5;
  /// Threshold on the smaller eigenvalue of the window-averaged structure
  /// tensor (1/n) sum [Ix^2, IxIy; IxIy, Iy^2], in (levels/px)^2 where a level is
  /// one 8-bit grey step; > 0. Pixels below it (flat or edge-only windows) are
  /// left out of the mean.
  double min_eigenvalue = 1.0;
  /// Pyramid levels including full resolution, 1..6. With 2 iterations, 3
  /// levels converge to < 0.03 px at 2 px shifts (2 levels leave up to 0.1 px)
  /// for 5 % more work than 2 levels. Levels whose image would be smaller than
  /// window_px + 2 are skipped.
  int pyramid_levels = 3;
  /// Solve-and-warp iterations at each level, 1..10. After the first, the
  /// current frame is warped (Lanczos-3) by the mean flow found so far and the
  /// residual is solved, which removes the linearisation bias.
  int iterations = 2;
  /// Gaussian prefilter of both full-resolution frames before the pyramid:
  /// sigma in px, [0, 3]; 0 = none (the default, the unfiltered frames). A
  /// rendered or pixel-integrated image aliases: under sub-pixel motion its
  /// finest detail moves at speeds of its own, and per-pixel solves on it read
  /// small turns several times wrong (docs/flow-algorithms.md, "Small motions
  /// on rendered frames"); 0.7 px cuts that error 3-6x at 128-256 px.
  double presmooth_sigma_px = 0.0;
  /// A level warps by the turn prior only where the turn moves its edge by
  /// this many px or more (below it the uniform warp keeps a larger region).
  /// 0 warps by any turn: the per-pixel field then holds only the departure
  /// from the turn's field as a one-step estimate, which on fine texture reads
  /// with a gain above 1 (docs/flow-algorithms.md, "Body rates from the flow
  /// field"); the rate fit iterates through it so.
  double turn_warp_min_px = 0.5;
};

/// Dense LK: one least-squares flow per pixel over a window, gradients from the
/// mean of both frames, per-pixel 2x2 solve, eigenvalue test, mean of the
/// valid pixels. Coarse-to-fine over a pyramid with global warping.
/// Confidence = valid pixels / candidate pixels at full resolution.
class LucasKanade final : public FlowAlgorithm {
 public:
  /// @throws std::invalid_argument for out-of-range options (names the field).
  explicit LucasKanade(const LucasKanadeOptions& options = {});

  [[nodiscard]] bool SupportsDense() const override { return true; }
  /// Float responses enter the pyramid as they are (8-bit frames are converted).
  [[nodiscard]] bool SupportsResponse() const override { return true; }
  /// window_px + 2: one window plus the one-pixel gradient border.
  [[nodiscard]] double OperationsPerFrame(int width, int height) const override;
  [[nodiscard]] int MinimumSizePx() const override { return options_.window_px + 2; }
  [[nodiscard]] const char* Name() const override { return "lucas_kanade"; }
  [[nodiscard]] const LucasKanadeOptions& options() const { return options_; }
  /// Sets options().turn_warp_min_px (>= 0) for the frames that follow.
  void SetTurnWarpMinPx(double px);

 private:
  /// Convolves `image` (width x height, row-major) in place with the
  /// separable kernel presmooth_kernel_ (edges replicated).
  void Presmooth(float* image, int width, int height);

  struct Level {
    int width = 0;
    int height = 0;
    std::vector<float> previous;
    std::vector<float> current;
  };
  struct LevelSums {
    double sum_u_px = 0;
    double sum_v_px = 0;
    long long valid = 0;
    long long candidates = 0;
    double sum_x_px = 0;  ///< sums of the valid pixels' coordinates (the rotational response)
    double sum_y_px = 0;
  };

  FlowResult DoCompute(ImageView previous, ImageView current) override;
  FlowResult DoComputeDense(ImageView previous, ImageView current, DenseField* field) override;
  FlowResult DoComputeResponse(ResponseView previous, ResponseView current) override;
  /// Both kinds of input (ImageView, ResponseView).
  template <typename View>
  FlowResult Run(View previous, View current, DenseField* field);
  template <typename View>
  void BuildPyramid(View previous, View current);
  /// One solve at `level` around the prior: the uniform shift plus, when
  /// `turn_rad` is not 0, the turn's rotational field (docs/flow-algorithms.md).
  LevelSums SolveLevel(const Level& level, float prior_u_px, float prior_v_px, double turn_rad,
                       DenseField* field);
  /// Warps the current frame by the prior with the turn (two shears: per-row
  /// then per-column Lanczos-3) into sum_ and difference_; returns the region
  /// {x0, x1, y0, y1} it filled.
  std::array<int, 4> WarpTurned(const Level& level, float prior_u_px, float prior_v_px,
                                double turn_rad);

  LucasKanadeOptions options_;
  /// The prefilter's taps, -r..r (empty without one).
  std::vector<float> presmooth_kernel_;
  std::vector<Level> levels_;
  // Scratch, sized to the finest level and reused at every level and frame.
  std::vector<float> warped_;
  std::vector<float> sum_;
  std::vector<float> difference_;
  std::vector<float> products_[5];
  std::vector<float> column_sums_[5];
  std::vector<float> window_sums_[5];
  std::vector<float> row_u_;
  std::vector<float> row_v_;
  std::vector<float> row_valid_;
  std::vector<float> downsample_rows_;
  std::vector<float> column_weights_;  ///< per column, the turned warp's vertical taps
  std::vector<int> column_offsets_;
};

}  // namespace beeloop::flow
