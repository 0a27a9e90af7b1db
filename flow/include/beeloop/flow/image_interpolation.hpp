#pragma once
/// Srinivasan's Image Interpolation Algorithm (Biological Cybernetics 71,
/// 401-415, 1994), the subpixel variant of the paper. Equations:
/// docs/flow-algorithms.md.

#include <vector>

#include "beeloop/flow/flow_algorithm.hpp"

namespace beeloop::flow {

/// Parameters of ImageInterpolation.
struct ImageInterpolationOptions {
  /// Reference shift s of the shifted copies I1(x -+ s), I1(y -+ s), px; 1..4.
  /// 1 is the classic algorithm; larger s trades small-shift accuracy for range.
  int shift_px = 1;
  /// Extra border left out on each side beyond the s pixels the shifted copies
  /// need, px; >= 0 (the frame must stay at least MinimumSizePx()).
  int border_px = 0;
  /// Threshold on the smaller eigenvalue of the per-pixel mean normal matrix
  /// (1/N) sum [A^2, AB; AB, B^2], A = (I1(x-s) - I1(x+s)) / (2 s) and B likewise
  /// along y, in (levels/px)^2; > 0. Below it the frame counts as textureless.
  double min_eigenvalue = 0.05;
  /// Solves, 1..10. 1 is Srinivasan's one-shot algorithm, which reads natural
  /// textures' shifts several per cent off (its linearisation); each further
  /// solve samples the current frame at p + the estimate so far (Lanczos-3) and
  /// adds the residual shift. 3 brings shifts up to 2 px within 0.05 px
  /// (docs/flow-algorithms.md, "Accuracy on natural textures"). The default is
  /// the paper's algorithm, which Table I, the cost models and the paper's
  /// estimator's stability rest on (docs/flow-algorithms.md says why).
  int iterations = 1;
};

/// One global 2x2 least-squares fit of I2 ~ I1 + dx A + dy B over the frame.
/// Confidence = lambda_min / lambda_max of the normal matrix (1 for isotropic
/// texture, towards 0 for the aperture problem), 0 below the threshold.
class ImageInterpolation final : public FlowAlgorithm {
 public:
  /// @throws std::invalid_argument for out-of-range options (names the field).
  explicit ImageInterpolation(const ImageInterpolationOptions& options = {});

  /// 2 (shift_px + border_px) + 1: at least one pixel inside the border.
  [[nodiscard]] double OperationsPerFrame(int width, int height) const override;
  /// What a turn prior (SetTurnPrior) adds to OperationsPerFrame: the first
  /// solve becomes a warped one.
  [[nodiscard]] double TurnPriorOperationsPerFrame(int width, int height) const;
  [[nodiscard]] int MinimumSizePx() const override {
    return 2 * (options_.shift_px + options_.border_px) + 1;
  }
  [[nodiscard]] const char* Name() const override { return "image_interpolation"; }
  [[nodiscard]] const ImageInterpolationOptions& options() const { return options_; }
  /// Float responses are solved by the same code, summed in doubles.
  [[nodiscard]] bool SupportsResponse() const override { return true; }

 private:
  FlowResult DoCompute(ImageView previous, ImageView current) override;
  FlowResult DoComputeResponse(ResponseView previous, ResponseView current) override;
  /// Both kinds of input: ImageView (exact integer sums) or ResponseView.
  template <typename View>
  FlowResult Solve(View previous, View current);

  ImageInterpolationOptions options_;
  std::vector<float> horizontal_;  // horizontally interpolated rows of the warp, reused
};

}  // namespace beeloop::flow
