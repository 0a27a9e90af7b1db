#pragma once
/// Common interface of the optical-flow estimators (paper Section II-C).
///
/// Every algorithm reduces a pair of consecutive 8-bit frames to one flow
/// vector for the whole sensor, in image axes (docs/frames.md): `dx_px` along
/// u (right), `dy_px` along v (down), in pixels per FRAME. The caller
/// multiplies by the frame rate to get px/s.
///
/// Sign convention: if `current` shows the content of `previous` moved right
/// by +d pixels (what was at u is now at u + d), then dx_px = +d; likewise
/// dy_px = +d for content moving down.

#include <cstdint>
#include <limits>
#include <vector>

#include "beeloop/core/image.hpp"

namespace beeloop::flow {

/// One flow vector for the whole sensor.
struct FlowResult {
  /// Mean displacement along image u (right), pixels per frame.
  double dx_px = 0;
  /// Mean displacement along image v (down), pixels per frame.
  double dy_px = 0;
  /// In [0, 1]; exactly 0 for textureless or saturated frames (flow is then 0).
  double confidence = 0;
  /// Number of pixels (or tracked points) that contributed to the mean.
  int valid_pixels = 0;
  /// Rotational response: the (dx_px, dy_px) this result would hold per radian
  /// the camera turns about its optical axis between the frames, from the same
  /// pixels and weights as the mean (px per rad). The rotational field of a
  /// turn by +1 rad is RotationalField below; since every algorithm here reduces
  /// the frame linearly, subtracting psi * (this) from the result is the same as
  /// subtracting psi * (the field) from each pixel before the mean. NaN when the
  /// algorithm does not compute it or the result is not valid.
  double rotation_dx_px_per_rad = std::numeric_limits<double>::quiet_NaN();
  double rotation_dy_px_per_rad = std::numeric_limits<double>::quiet_NaN();
};

/// Per-pixel flow of the camera turning by +1 rad about its optical axis
/// (z_b, docs/frames.md): image content at pixel (x, y) moves by
/// (ratio * (y - cy), -(x - cx) / ratio) px, where (cx, cy) is the image centre
/// ((width - 1) / 2, (height - 1) / 2 in pixel indices) and ratio is
/// focal_x / focal_y (1 for square pixels). Derivation in docs/control.md.
struct RotationalField {
  double centre_x_px = 0;
  double centre_y_px = 0;
  double focal_ratio = 1;  ///< focal_x / focal_y

  /// The field of a width x height image.
  static RotationalField For(int width, int height, double focal_ratio) {
    return {0.5 * (width - 1), 0.5 * (height - 1), focal_ratio};
  }
  [[nodiscard]] double dx_px(double /*x_px*/, double y_px) const {
    return focal_ratio * (y_px - centre_y_px);
  }
  [[nodiscard]] double dy_px(double x_px, double /*y_px*/) const {
    return -(x_px - centre_x_px) / focal_ratio;
  }
};

/// Per-pixel flow, row-major, same size as the input frames.
/// Never NaN: pixels without an estimate hold u = v = 0 and valid = 0.
struct DenseField {
  int width = 0;
  int height = 0;
  /// Displacement along u, pixels per frame, index y * width + x.
  std::vector<float> u_px;
  /// Displacement along v, pixels per frame.
  std::vector<float> v_px;
  /// 1 where the pixel has an estimate, 0 elsewhere.
  std::vector<std::uint8_t> valid;

  /// Sizes the buffers (reallocating only when the size changes) and zeroes them.
  void Reset(int new_width, int new_height);
};

/// Abstract flow estimator. One instance is meant to be reused frame after
/// frame: implementations keep their buffers and reallocate only when the
/// frame size changes. Not thread-safe (one instance per thread).
class FlowAlgorithm {
 public:
  FlowAlgorithm() = default;
  virtual ~FlowAlgorithm() = default;
  FlowAlgorithm(const FlowAlgorithm&) = delete;
  FlowAlgorithm& operator=(const FlowAlgorithm&) = delete;
  FlowAlgorithm(FlowAlgorithm&&) = delete;
  FlowAlgorithm& operator=(FlowAlgorithm&&) = delete;

  /// Mean flow from `previous` to `current`.
  /// @throws std::invalid_argument if either image is empty, the sizes differ,
  ///         a stride is smaller than the width, or the size is below MinimumSizePx().
  FlowResult Compute(ImageView previous, ImageView current);

  /// Mean flow plus the per-pixel field in `*field` (resized to the frame).
  /// @throws std::invalid_argument as Compute(), or if `field` is null;
  ///         std::logic_error if !SupportsDense().
  FlowResult ComputeDense(ImageView previous, ImageView current, DenseField* field);

  /// Mean flow from `previous` to `current` given as float responses (a
  /// sensor's pixel values before its ADC, in ADC codes: SensorFrame::response):
  /// the same computation as Compute() without the 8-bit rounding, so that a
  /// frame whose values are whole codes gives Compute()'s result.
  /// @throws std::invalid_argument as Compute(); std::logic_error if
  ///         !SupportsResponse().
  FlowResult ComputeResponse(ResponseView previous, ResponseView current);
  /// Whether ComputeResponse() is available.
  [[nodiscard]] virtual bool SupportsResponse() const { return false; }
  /// Whether ComputeDense() is available.
  [[nodiscard]] virtual bool SupportsDense() const { return false; }

  /// Smallest accepted width and height, pixels.
  [[nodiscard]] virtual int MinimumSizePx() const = 0;

  /// Arithmetic operations (adds, subtracts, multiplies, compares, one each;
  /// a square root or a divide counts as one) that one Compute() of a
  /// `width` x `height` pair costs, counted from the implementation's loops
  /// (docs/cost-models.md); NaN when the algorithm has no count. What the
  /// cost models turn into power on an embedded target.
  [[nodiscard]] virtual double OperationsPerFrame(int width, int height) const;
  /// Name as the factory and YAML spell it, e.g. "lucas_kanade".
  [[nodiscard]] virtual const char* Name() const = 0;

  /// Pixel shape of the frames that follow, focal_x / focal_y of their pinhole
  /// (1, the default, for square pixels): the shape of the rotational field
  /// behind FlowResult's rotational response.
  /// @throws std::invalid_argument unless finite and > 0.
  void SetFocalRatio(double focal_x_over_focal_y);
  [[nodiscard]] double focal_ratio() const { return focal_ratio_; }

  /// The camera's turn about its optical axis between the two frames of the
  /// next Compute, when known (e.g. from a gyro; 0 otherwise), rad. LucasKanade,
  /// LucasKanadeOpenCv and ImageInterpolation start from it, so that each
  /// pixel's residual motion stays small where the turn moves the image's edge
  /// by pixels; the result is still the whole flow, the turn's included, and
  /// is the same to first order whatever the prior. (The plugins pass it when
  /// their `turn_prior` parameter is true: by default for LK, not for II.)
  /// @throws std::invalid_argument unless finite.
  void SetTurnPrior(double turn_rad);
  [[nodiscard]] double turn_prior() const { return turn_prior_rad_; }

 private:
  void CheckInputs(ImageView previous, ImageView current) const;
  void CheckInputs(ResponseView previous, ResponseView current) const;
  double focal_ratio_ = 1.0;
  double turn_prior_rad_ = 0.0;
  virtual FlowResult DoCompute(ImageView previous, ImageView current) = 0;
  /// Only called when SupportsDense(); `field` is already Reset() to the frame size.
  virtual FlowResult DoComputeDense(ImageView previous, ImageView current, DenseField* field);
  /// Only called when SupportsResponse().
  virtual FlowResult DoComputeResponse(ResponseView previous, ResponseView current);
};

}  // namespace beeloop::flow
