#include "beeloop/flow/image_interpolation.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include "lanczos3.hpp"

namespace beeloop::flow {

ImageInterpolation::ImageInterpolation(const ImageInterpolationOptions& options)
    : options_(options) {
  if (options.shift_px < 1 || options.shift_px > 4) {
    throw std::invalid_argument("ImageInterpolation: expected shift_px in 1..4, found " +
                                std::to_string(options.shift_px));
  }
  if (options.border_px < 0) {
    throw std::invalid_argument("ImageInterpolation: expected border_px >= 0, found " +
                                std::to_string(options.border_px));
  }
  if (!(options.min_eigenvalue > 0.0) || !std::isfinite(options.min_eigenvalue)) {
    throw std::invalid_argument(
        "ImageInterpolation: expected min_eigenvalue > 0 (levels/px)^2, found " +
        std::to_string(options.min_eigenvalue));
  }
  if (options.iterations < 1 || options.iterations > 10) {
    throw std::invalid_argument("ImageInterpolation: expected iterations in 1..10, found " +
                                std::to_string(options.iterations));
  }
}

namespace {

// Normal-equation sums of one solve over the pixel rectangle [x0, x1) x [y0, y1),
// in the un-halved differences A2 = f1 - f2, B2 = f3 - f4 and the residual E.
struct NormalSums {
  double aa = 0;
  double ab = 0;
  double bb = 0;
  double ae = 0;
  double be = 0;
  int x0 = 0;
  int x1 = 0;
  int y0 = 0;
  int y1 = 0;
  [[nodiscard]] double count() const {
    return std::max(0.0, static_cast<double>(x1 - x0)) *
           std::max(0.0, static_cast<double>(y1 - y0));
  }
};

// Coordinate-weighted moments of the regressors over the sums' rectangle, for
// the rotational response: sum A2^2 y, A2 B2 y, A2 B2 x, B2^2 x (int64: |A2 B2 x|
// reaches 2^24 a pixel at 256 px).
struct RotationMoments {
  double aa_y = 0;
  double ab_y = 0;
  double ab_x = 0;
  double bb_x = 0;
};

// The arithmetic of the sums per kind of input. 8-bit frames: integer
// differences and sums, exact. Float responses: the same loops in doubles.
template <typename View>
struct SumTypes;
template <>
struct SumTypes<ImageView> {
  using Difference = std::int32_t;
  using Row = std::int32_t;  ///< a row's sums of products
  using Total = std::int64_t;
};
template <>
struct SumTypes<ResponseView> {
  using Difference = double;
  using Row = double;
  using Total = double;
};

// A difference of two pixels as the warp's float arithmetic takes it: for
// 8-bit pixels the exact integer difference.
inline float FloatDifference(std::uint8_t a, std::uint8_t b) {
  return static_cast<float>(static_cast<int>(a) - b);
}
inline float FloatDifference(float a, float b) { return a - b; }

// The classic one-shot sums against the raw current frame, E = I2 - I1. For
// 8-bit frames integer sums: exact, and |A2 E| <= 255^2 so a row fits int32 for
// widths below 33000; rows are added in int64.
// The moments for the rotational response are taken in the same pass
// (`moments`): the one-shot default needs no second one.
template <typename View>
NormalSums ClassicSums(View previous, View current, int s, int x0, int x1, int y0, int y1,
                       RotationMoments* moments) {
  using D = typename SumTypes<View>::Difference;
  using Row = typename SumTypes<View>::Row;
  using Total = typename SumTypes<View>::Total;
  Total aa_y = 0;
  Total ab_y = 0;
  Total ab_x = 0;
  Total bb_x = 0;
  Total aa = 0;
  Total ab = 0;
  Total bb = 0;
  Total ae = 0;
  Total be = 0;
  for (int y = y0; y < y1; ++y) {
    const auto* p = previous.row(y);
    const auto* up = previous.row(y - s);
    const auto* down = previous.row(y + s);
    const auto* c = current.row(y);
    Row raa = 0;
    Row rab = 0;
    Row rbb = 0;
    Row rae = 0;
    Row rbe = 0;
    Total rab_x = 0;
    Total rbb_x = 0;
    for (int x = x0; x < x1; ++x) {
      // f1 = I1(x - s), f2 = I1(x + s), f3 = I1(y - s), f4 = I1(y + s).
      const D a2 = static_cast<D>(p[x - s]) - static_cast<D>(p[x + s]);
      const D b2 = static_cast<D>(up[x]) - static_cast<D>(down[x]);
      const D e = static_cast<D>(c[x]) - static_cast<D>(p[x]);
      raa += a2 * a2;
      rab += a2 * b2;
      rbb += b2 * b2;
      rae += a2 * e;
      rbe += b2 * e;
      rab_x += static_cast<Total>(a2 * b2) * x;
      rbb_x += static_cast<Total>(b2 * b2) * x;
    }
    aa_y += static_cast<Total>(raa) * y;
    ab_y += static_cast<Total>(rab) * y;
    ab_x += rab_x;
    bb_x += rbb_x;
    aa += raa;
    ab += rab;
    bb += rbb;
    ae += rae;
    be += rbe;
  }
  *moments = {static_cast<double>(aa_y), static_cast<double>(ab_y), static_cast<double>(ab_x),
              static_cast<double>(bb_x)};
  return {static_cast<double>(aa),
          static_cast<double>(ab),
          static_cast<double>(bb),
          static_cast<double>(ae),
          static_cast<double>(be),
          x0,
          x1,
          y0,
          y1};
}

using detail::kFirstTap;
using detail::kTaps;

template <typename View>
RotationMoments MomentsOf(View previous, int s, const NormalSums& region) {
  using D = typename SumTypes<View>::Difference;
  using Total = typename SumTypes<View>::Total;
  Total aa_y = 0;
  Total ab_y = 0;
  Total ab_x = 0;
  Total bb_x = 0;
  for (int y = region.y0; y < region.y1; ++y) {
    const auto* p = previous.row(y);
    const auto* up = previous.row(y - s);
    const auto* down = previous.row(y + s);
    Total raa = 0;
    Total rab = 0;
    for (int x = region.x0; x < region.x1; ++x) {
      const D a2 = static_cast<D>(p[x - s]) - static_cast<D>(p[x + s]);
      const D b2 = static_cast<D>(up[x]) - static_cast<D>(down[x]);
      raa += a2 * a2;
      rab += a2 * b2;
      ab_x += static_cast<Total>(a2 * b2) * x;
      bb_x += static_cast<Total>(b2 * b2) * x;
    }
    aa_y += raa * y;
    ab_y += rab * y;
  }
  return {static_cast<double>(aa_y), static_cast<double>(ab_y), static_cast<double>(ab_x),
          static_cast<double>(bb_x)};
}

// Target pixel p = (x, y) samples I2 at (x + dx + a (y - cy), y + dy + b (x - cx)),
// a = q turn, b = -turn / q (RotationalField), as two shears like
// LucasKanade::WarpTurned: pass 1 shifts each source row y' by
// dx - a dy + a (y' - cy), pass 2 samples each column x at y + dy + b (x - cx);
// together they sample the target up to a b (x - cx) (second order in the
// turn). With turn 0 both shifts are uniform and this is the plain warp by d.
// The region keeps the same border on both sides, so that it stays centred
// (a rotation about the centre then still averages to zero).
// `horizontal` is the caller's buffer, kept across frames.
template <typename View>
NormalSums WarpedSums(View previous, View current, int s, int margin, double dx_px, double dy_px,
                      double turn_rad, const RotationalField& field,
                      std::vector<float>& horizontal) {
  // Per-column weights and first-tap rows: scratch kept per thread, so that
  // ImageInterpolation's layout (an installed header) stays as it is.
  thread_local std::vector<float> column_weights;
  thread_local std::vector<int> column_rows;
  const int width = previous.width;
  const int height = previous.height;
  const double a = field.focal_ratio * turn_rad;
  const double b = -turn_rad / field.focal_ratio;
  auto column_shift = [&](int x) { return dy_px + b * (x - field.centre_x_px); };
  auto row_shift = [&](int row) { return dx_px - a * dy_px + a * (row - field.centre_y_px); };
  // Taps floor(shift) - 2 .. floor(shift) + 3 must stay inside the frame.
  const int v_lo = static_cast<int>(std::floor(std::min(column_shift(0), column_shift(width - 1))));
  const int v_hi = static_cast<int>(std::floor(std::max(column_shift(0), column_shift(width - 1))));
  const int extent_y = std::max(-v_lo - kFirstTap, v_hi + kFirstTap + kTaps - 1);
  const int y0 = std::max(margin, extent_y);
  const int y1 = std::min(height - margin, height - extent_y);
  const int first_row = y0 + v_lo + kFirstTap;
  const int last_row = y1 - 1 + v_hi + kFirstTap + kTaps - 1;  // inclusive
  const int u_lo =
      static_cast<int>(std::floor(std::min(row_shift(first_row), row_shift(last_row))));
  const int u_hi =
      static_cast<int>(std::floor(std::max(row_shift(first_row), row_shift(last_row))));
  const int extent_x = std::max(-u_lo - kFirstTap, u_hi + kFirstTap + kTaps - 1);
  const int x0 = std::max(margin, extent_x);
  const int x1 = std::min(width - margin, width - extent_x);
  NormalSums out{0, 0, 0, 0, 0, x0, x1, y0, y1};
  if (x1 <= x0 || y1 <= y0 || first_row < 0 || last_row >= height) {
    out.x1 = out.x0;
    return out;
  }
  const int columns = x1 - x0;
  const int rows = last_row - first_row + 1;
  // Horizontally interpolated source rows first_row .. last_row, columns x0 .. x1.
  horizontal.resize(static_cast<std::size_t>(rows) * columns);
  float wx[kTaps];
  for (int r = 0; r < rows; ++r) {
    const double shift = row_shift(first_row + r);
    const int ix = static_cast<int>(std::floor(shift));
    detail::Lanczos3Weights(shift - ix, wx);
    const auto* src = current.row(first_row + r) + x0 + ix + kFirstTap;
    float* dst = horizontal.data() + static_cast<std::ptrdiff_t>(r) * columns;
    for (int x = 0; x < columns; ++x) {
      dst[x] = wx[0] * src[x] + wx[1] * src[x + 1] + wx[2] * src[x + 2] + wx[3] * src[x + 3] +
               wx[4] * src[x + 4] + wx[5] * src[x + 5];
    }
  }
  // Per column: the first tap's row in the buffer and the six vertical weights.
  column_weights.resize(static_cast<std::size_t>(columns) * kTaps);
  column_rows.resize(static_cast<std::size_t>(columns));
  for (int c = 0; c < columns; ++c) {
    const double shift = column_shift(x0 + c);
    const int iy = static_cast<int>(std::floor(shift));
    detail::Lanczos3Weights(shift - iy, column_weights.data() + c * kTaps);
    column_rows[static_cast<std::size_t>(c)] = iy + kFirstTap - (first_row - y0);
  }
  for (int y = y0; y < y1; ++y) {
    const auto* p = previous.row(y);
    const auto* up = previous.row(y - s);
    const auto* down = previous.row(y + s);
    float raa = 0.0F;
    float rab = 0.0F;
    float rbb = 0.0F;
    float rae = 0.0F;
    float rbe = 0.0F;
    for (int x = x0; x < x1; ++x) {
      const int c = x - x0;
      const float* wy = column_weights.data() + c * kTaps;
      // Row y + iy - 2 of the frame is buffer row y - y0 + column_rows[c].
      const float* h =
          horizontal.data() +
          static_cast<std::ptrdiff_t>(y - y0 + column_rows[static_cast<std::size_t>(c)]) * columns +
          c;
      const float warped = wy[0] * h[0] + wy[1] * h[columns] + wy[2] * h[2 * columns] +
                           wy[3] * h[3 * columns] + wy[4] * h[4 * columns] + wy[5] * h[5 * columns];
      const float a2 = FloatDifference(p[x - s], p[x + s]);
      const float b2 = FloatDifference(up[x], down[x]);
      const float e = warped - static_cast<float>(p[x]);
      raa += a2 * a2;
      rab += a2 * b2;
      rbb += b2 * b2;
      rae += a2 * e;
      rbe += b2 * e;
    }
    out.aa += raa;
    out.ab += rab;
    out.bb += rbb;
    out.ae += rae;
    out.be += rbe;
  }
  return out;
}

}  // namespace

// Iteration 1 is Srinivasan's solve. Each further one samples I2 at p + d
// (separable Lanczos-3), which undoes the estimate d so far, and solves the same
// model for the residual shift: d += residual. The linearisation error of one
// step (the gain below 1 at large shifts, above 1 for fine texture at small
// ones) shrinks geometrically; the fixed point is I2(p + d) = I1(p).
//
// With a turn prior (SetTurnPrior), every solve, the first included, samples
// I2 at p + d + turn r(p) instead, r the rotational field: the solve then sees
// the translation alone, however far the turn moves the frame's edge. The
// result is d + turn R, R the solve's rotational response: the whole flow, as
// without the prior, to first order (docs/flow-algorithms.md).
template <typename View>
FlowResult ImageInterpolation::Solve(View previous, View current) {
  const int s = options_.shift_px;
  const int margin = s + options_.border_px;
  const int width = previous.width;
  const int height = previous.height;
  const double turn = turn_prior();
  const auto field = RotationalField::For(width, height, focal_ratio());
  FlowResult result;
  // The first solve: Srinivasan's, against the raw current frame (for 8-bit
  // frames exact integer sums, with the rotational moments taken in the same pass), or,
  // with a turn prior, against I2 sampled at p + turn r(p).
  RotationMoments classic_moments;
  NormalSums sums =
      turn == 0.0 ? ClassicSums(previous, current, s, margin, width - margin, margin,
                                height - margin, &classic_moments)
                  : WarpedSums(previous, current, s, margin, 0.0, 0.0, turn, field, horizontal_);
  const NormalSums classic = sums;
  if (sums.count() <= 0.0) return result;
  // Model: E = (dx / 2s) A2 + (dy / 2s) B2. Normal matrix of the halved
  // regressors A = A2 / 2s, per pixel, for the threshold and the confidence.
  auto eigenvalues = [s](const NormalSums& n) {
    const double scale = 1.0 / (4.0 * s * s * n.count());
    const double maa = n.aa * scale;
    const double mab = n.ab * scale;
    const double mbb = n.bb * scale;
    const double half_trace = 0.5 * (maa + mbb);
    const double root = std::hypot(0.5 * (maa - mbb), mab);
    return std::pair{half_trace - root, half_trace + root};
  };
  // Solves [aa ab; ab bb] c = [ae; be] in doubles; the shift is 2 s c.
  auto solve = [s](const NormalSums& n, double* dx, double* dy) {
    const double det = n.aa * n.bb - n.ab * n.ab;
    *dx = 2.0 * s * (n.bb * n.ae - n.ab * n.be) / det;
    *dy = 2.0 * s * (n.aa * n.be - n.ab * n.ae) / det;
  };
  auto [lambda_min, lambda_max] = eigenvalues(sums);
  if (!(lambda_min >= options_.min_eigenvalue)) return result;
  double dx_px = 0.0;
  double dy_px = 0.0;
  solve(sums, &dx_px, &dy_px);

  for (int it = 1; it < options_.iterations; ++it) {
    // An estimate beyond a quarter of the frame leaves too little overlap to refine.
    if (!(std::abs(dx_px) < 0.25 * width && std::abs(dy_px) < 0.25 * height)) break;
    const NormalSums next =
        WarpedSums(previous, current, s, margin, dx_px, dy_px, turn, field, horizontal_);
    if (next.count() <= 0.0) break;
    if (!(eigenvalues(next).first >= options_.min_eigenvalue)) break;
    double rx = 0.0;
    double ry = 0.0;
    solve(next, &rx, &ry);
    dx_px += rx;
    dy_px += ry;
    sums = next;
  }
  std::tie(lambda_min, lambda_max) = eigenvalues(sums);
  result.dx_px = dx_px;
  result.dy_px = dy_px;
  result.confidence = lambda_min / lambda_max;
  result.valid_pixels = static_cast<int>(sums.count());
  // Rotational response: the last solve applied to the residual E_rot =
  // (A2 r_x + B2 r_y) / 2s that the rotational field r (RotationalField) makes
  // over the last solve's pixels, r_x = q (y - cy), r_y = -(x - cx) / q; the
  // shift 2 s c cancels the 1 / 2s. The regressors come from the previous
  // frame alone, so every iteration's normal matrix is this one's region's.
  // An iteration that solved over a smaller region needs that region's moments.
  const bool same_region = turn == 0.0 && sums.x0 == classic.x0 && sums.x1 == classic.x1 &&
                           sums.y0 == classic.y0 && sums.y1 == classic.y1;
  const RotationMoments m = same_region ? classic_moments : MomentsOf(previous, s, sums);
  const double q = field.focal_ratio;
  const double rhs_a =
      q * (m.aa_y - field.centre_y_px * sums.aa) - (m.ab_x - field.centre_x_px * sums.ab) / q;
  const double rhs_b =
      q * (m.ab_y - field.centre_y_px * sums.ab) - (m.bb_x - field.centre_x_px * sums.bb) / q;
  const double det = sums.aa * sums.bb - sums.ab * sums.ab;
  result.rotation_dx_px_per_rad = (sums.bb * rhs_a - sums.ab * rhs_b) / det;
  result.rotation_dy_px_per_rad = (sums.aa * rhs_b - sums.ab * rhs_a) / det;
  // The turn the warp took out, put back as this solve reads a turn.
  result.dx_px += turn * result.rotation_dx_px_per_rad;
  result.dy_px += turn * result.rotation_dy_px_per_rad;
  return result;
}

FlowResult ImageInterpolation::DoCompute(ImageView previous, ImageView current) {
  return Solve(previous, current);
}

FlowResult ImageInterpolation::DoComputeResponse(ResponseView previous, ResponseView current) {
  return Solve(previous, current);
}

// Per pixel of the window: three differences and five multiply-adds (13);
// per row five adds into the totals; the 2 x 2 solve at the end is constant.
// (The rotational response's moments, for per-pixel de-rotation only, are not
// counted: a target that does not de-rotate leaves them out.) Each further iteration: the separable
// 6 + 6 tap warp (22), the difference and the two regressors (3), five multiply-adds (10); the same
// per row and solve. Its region is a few pixels smaller: an upper bound.
// With a turn prior the first solve is a warped one too: the 6 + 6 tap warp,
// 22 more a pixel.
double ImageInterpolation::TurnPriorOperationsPerFrame(int width, int height) const {
  const int margin = options_.shift_px + options_.border_px;
  return 22.0 * std::max(0, width - 2 * margin) * std::max(0, height - 2 * margin);
}

double ImageInterpolation::OperationsPerFrame(int width, int height) const {
  const int margin = options_.shift_px + options_.border_px;
  const double w = std::max(0, width - 2 * margin), h = std::max(0, height - 2 * margin);
  return 13.0 * w * h + 5.0 * h + 30.0 +
         (options_.iterations - 1) * (35.0 * w * h + 5.0 * h + 30.0);
}

}  // namespace beeloop::flow
