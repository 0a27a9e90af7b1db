#include "beeloop/flow/lucas_kanade.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <stdexcept>
#include <string>

#include "gaussian_kernel.hpp"
#include "lanczos3.hpp"

namespace beeloop::flow {
namespace {

constexpr int kLanes = 8;  // independent partial sums so the reductions vectorise

void ResizeIfNeeded(std::vector<float>& buffer, std::size_t count) {
  if (buffer.size() != count) buffer.assign(count, 0.0F);
}

void ConvertToFloat(ImageView image, float* out) {
  for (int y = 0; y < image.height; ++y) {
    const std::uint8_t* row = image.row(y);
    float* out_row = out + static_cast<std::ptrdiff_t>(y) * image.width;
    for (int x = 0; x < image.width; ++x) out_row[x] = static_cast<float>(row[x]);
  }
}

void ConvertToFloat(ResponseView image, float* out) {
  for (int y = 0; y < image.height; ++y) {
    std::copy_n(image.row(y), image.width, out + static_cast<std::ptrdiff_t>(y) * image.width);
  }
}

// Binomial [1 4 6 4 1] / 16 low-pass, then keep every second pixel. The
// binomial strongly attenuates the periods near 2 px that would alias at the
// coarse level (response 1/4 at a 4 px period).
void Downsample(const float* in, int width, int height, float* out, int out_width, int out_height,
                float* rows) {
  auto clamp_x = [width](int x) { return std::clamp(x, 0, width - 1); };
  for (int y = 0; y < height; ++y) {
    const float* src = in + static_cast<std::ptrdiff_t>(y) * width;
    float* dst = rows + static_cast<std::ptrdiff_t>(y) * out_width;
    for (int x = 0; x < out_width; ++x) {
      const int c = 2 * x;
      if (c >= 2 && c + 2 < width) {
        dst[x] = (src[c - 2] + src[c + 2] + 4.0F * (src[c - 1] + src[c + 1]) + 6.0F * src[c]) *
                 (1.0F / 16.0F);
      } else {
        dst[x] = (src[clamp_x(c - 2)] + src[clamp_x(c + 2)] +
                  4.0F * (src[clamp_x(c - 1)] + src[clamp_x(c + 1)]) + 6.0F * src[c]) *
                 (1.0F / 16.0F);
      }
    }
  }
  for (int y = 0; y < out_height; ++y) {
    const int c = 2 * y;
    const float* r[5];
    for (int j = 0; j < 5; ++j) {
      r[j] = rows + static_cast<std::ptrdiff_t>(std::clamp(c - 2 + j, 0, height - 1)) * out_width;
    }
    float* dst = out + static_cast<std::ptrdiff_t>(y) * out_width;
    for (int x = 0; x < out_width; ++x) {
      dst[x] = (r[0][x] + r[4][x] + 4.0F * (r[1][x] + r[3][x]) + 6.0F * r[2][x]) * (1.0F / 16.0F);
    }
  }
}

// The kernels below take __restrict row pointers: with five or more streams GCC
// gives up on runtime alias checks and would leave the loops scalar.

using detail::kFirstTap;
using detail::kTaps;
// out[x] = sum_j weights[j] * row[x + shift + j - 2], j = 0..5. The shift is
// an index, not a pointer offset: row + shift may lie before the row's start.
void SixTapRow(const float* __restrict row, int shift, float* __restrict out, const float* weights,
               int x0, int x1) {
  const float* in = row;
  const float w0 = weights[0];
  const float w1 = weights[1];
  const float w2 = weights[2];
  const float w3 = weights[3];
  const float w4 = weights[4];
  const float w5 = weights[5];
  for (int x = x0; x < x1; ++x) {
    const int c = x + shift;
    out[x] = w0 * in[c - 2] + w1 * in[c - 1] + w2 * in[c] + w3 * in[c + 1] + w4 * in[c + 2] +
             w5 * in[c + 3];
  }
}

// Vertical 6-tap of the horizontally warped rows r[0..5], then S = I1 + I2w
// and D = I2w - I1.
void WarpColumnSumDifferenceRow(const float* const* r, const float* weights,
                                const float* __restrict previous, float* __restrict sum,
                                float* __restrict difference, int x0, int x1) {
  const float* __restrict r0 = r[0];
  const float* __restrict r1 = r[1];
  const float* __restrict r2 = r[2];
  const float* __restrict r3 = r[3];
  const float* __restrict r4 = r[4];
  const float* __restrict r5 = r[5];
  const float w0 = weights[0];
  const float w1 = weights[1];
  const float w2 = weights[2];
  const float w3 = weights[3];
  const float w4 = weights[4];
  const float w5 = weights[5];
  for (int x = x0; x < x1; ++x) {
    const float warped =
        w0 * r0[x] + w1 * r1[x] + w2 * r2[x] + w3 * r3[x] + w4 * r4[x] + w5 * r5[x];
    sum[x] = previous[x] + warped;
    difference[x] = warped - previous[x];
  }
}

// Mean-frame gradients (levels/px) and the five structure-tensor products.
void TensorProductsRow(const float* __restrict s, const float* __restrict s_up,
                       const float* __restrict s_down, const float* __restrict d,
                       float* __restrict pxx, float* __restrict pxy, float* __restrict pyy,
                       float* __restrict pxt, float* __restrict pyt, int x0, int x1) {
  for (int x = x0; x < x1; ++x) {
    // S = I1 + I2, so (S(x+1) - S(x-1)) / 4 is the central difference of the mean frame.
    const float gx = 0.25F * (s[x + 1] - s[x - 1]);
    const float gy = 0.25F * (s_down[x] - s_up[x]);
    const float gt = d[x];
    pxx[x] = gx * gx;
    pxy[x] = gx * gy;
    pyy[x] = gy * gy;
    pxt[x] = gx * gt;
    pyt[x] = gy * gt;
  }
}

// Horizontal box sum of width 2 R + 1. Summing the taps in registers (not
// accumulating into ws tap by tap) keeps it one load per tap and one store.
template <int R>
void HorizontalBoxRowFixed(const float* __restrict cs, float* __restrict ws, int x0, int x1) {
  for (int x = x0; x < x1; ++x) {
    float total = cs[x];
    for (int j = 1; j <= R; ++j) total += cs[x - j] + cs[x + j];
    ws[x] = total;
  }
}

void HorizontalBoxRow(const float* __restrict cs, float* __restrict ws, int x0, int x1, int r) {
  switch (r) {
    case 1:
      HorizontalBoxRowFixed<1>(cs, ws, x0, x1);
      return;
    case 2:
      HorizontalBoxRowFixed<2>(cs, ws, x0, x1);
      return;
    case 3:
      HorizontalBoxRowFixed<3>(cs, ws, x0, x1);
      return;
    case 4:
      HorizontalBoxRowFixed<4>(cs, ws, x0, x1);
      return;
    default:
      break;
  }
  for (int x = x0; x < x1; ++x) {
    float total = 0.0F;
    for (int j = -r; j <= r; ++j) total += cs[x + j];
    ws[x] = total;
  }
}

// Per-pixel 2x2 solve of [a b; b c] (u, v) = -(p, q) with the eigenvalue test.
void SolveRow(const float* __restrict a, const float* __restrict b, const float* __restrict c,
              const float* __restrict p, const float* __restrict q, float* __restrict u,
              float* __restrict v, float* __restrict valid, int x0, int x1, float threshold) {
  for (int x = x0; x < x1; ++x) {
    const float half_trace = 0.5F * (a[x] + c[x]);
    const float half_diff = 0.5F * (a[x] - c[x]);
    const float min_eigenvalue = half_trace - std::sqrt(half_diff * half_diff + b[x] * b[x]);
    const bool ok = min_eigenvalue >= threshold;
    const float det = a[x] * c[x] - b[x] * b[x];
    // ok implies det >= threshold^2 > 0. Selecting the operands (not the
    // division) keeps the loop branch-free, so it vectorises, and leaves
    // rejected pixels at exactly 0.
    const float mask = ok ? 1.0F : 0.0F;
    const float inverse = mask / (ok ? det : 1.0F);
    u[x] = (b[x] * q[x] - c[x] * p[x]) * inverse;
    v[x] = (b[x] * p[x] - a[x] * q[x]) * inverse;
    valid[x] = mask;
  }
}

}  // namespace

LucasKanade::LucasKanade(const LucasKanadeOptions& options) : options_(options) {
  if (options.window_px < 3 || options.window_px > 31 || options.window_px % 2 == 0) {
    throw std::invalid_argument("LucasKanade: expected window_px odd in 3..31, found " +
                                std::to_string(options.window_px));
  }
  if (!(options.min_eigenvalue > 0.0) || !std::isfinite(options.min_eigenvalue)) {
    throw std::invalid_argument("LucasKanade: expected min_eigenvalue > 0 (levels/px)^2, found " +
                                std::to_string(options.min_eigenvalue));
  }
  if (options.pyramid_levels < 1 || options.pyramid_levels > 6) {
    throw std::invalid_argument("LucasKanade: expected pyramid_levels in 1..6, found " +
                                std::to_string(options.pyramid_levels));
  }
  if (options.iterations < 1 || options.iterations > 10) {
    throw std::invalid_argument("LucasKanade: expected iterations in 1..10, found " +
                                std::to_string(options.iterations));
  }
  const double sigma = options.presmooth_sigma_px;
  if (!(sigma >= 0.0 && sigma <= 3.0)) {
    throw std::invalid_argument("LucasKanade: expected presmooth_sigma_px in [0, 3] px, found " +
                                std::to_string(sigma));
  }
  if (sigma > 0.0) presmooth_kernel_ = detail::SampledGaussian(sigma);
  SetTurnWarpMinPx(options.turn_warp_min_px);
}

void LucasKanade::Presmooth(float* image, int width, int height) {
  const int r = static_cast<int>(presmooth_kernel_.size() / 2);
  const float* k = presmooth_kernel_.data() + r;  // k[-r..r]
  float* rows = warped_.data();                   // free until the first warp
  // Along rows, into `rows`; columns beyond the edge repeat the edge pixel.
  // Tap by tap over the row's interior, so that the loop over x vectorises;
  // every sum adds its taps from -r to r, the order of the edge columns' loop,
  // so a pixel's value does not depend on which loop made it.
  const int x0 = std::min(r, width);
  const int x1 = std::max(x0, width - r);
  for (int y = 0; y < height; ++y) {
    const float* __restrict in = image + static_cast<std::ptrdiff_t>(y) * width;
    float* __restrict out = rows + static_cast<std::ptrdiff_t>(y) * width;
    for (int x = x0; x < x1; ++x) out[x] = 0.0F;
    for (int i = -r; i <= r; ++i) {
      const float weight = k[i];
      for (int x = x0; x < x1; ++x) out[x] += weight * in[x + i];
    }
    const auto edge = [&](int x) {
      float acc = 0.0F;
      for (int i = -r; i <= r; ++i) acc += k[i] * in[std::clamp(x + i, 0, width - 1)];
      out[x] = acc;
    };
    for (int x = 0; x < x0; ++x) edge(x);
    for (int x = x1; x < width; ++x) edge(x);
  }
  // Down the columns, back into `image`, a whole row at a time (vectorises).
  for (int y = 0; y < height; ++y) {
    float* __restrict out = image + static_cast<std::ptrdiff_t>(y) * width;
    for (int x = 0; x < width; ++x) out[x] = 0.0F;
    for (int i = -r; i <= r; ++i) {
      const float* __restrict in =
          rows + static_cast<std::ptrdiff_t>(std::clamp(y + i, 0, height - 1)) * width;
      const float weight = k[i];
      for (int x = 0; x < width; ++x) out[x] += weight * in[x];
    }
  }
}

FlowResult LucasKanade::DoCompute(ImageView previous, ImageView current) {
  return Run(previous, current, nullptr);
}

FlowResult LucasKanade::DoComputeDense(ImageView previous, ImageView current, DenseField* field) {
  return Run(previous, current, field);
}

FlowResult LucasKanade::DoComputeResponse(ResponseView previous, ResponseView current) {
  return Run(previous, current, nullptr);
}

template <typename View>
void LucasKanade::BuildPyramid(View previous, View current) {
  int count = 1;
  {
    int w = previous.width;
    int h = previous.height;
    while (count < options_.pyramid_levels && w / 2 >= MinimumSizePx() &&
           h / 2 >= MinimumSizePx()) {
      w /= 2;
      h /= 2;
      ++count;
    }
  }
  if (static_cast<int>(levels_.size()) != count) levels_.resize(static_cast<std::size_t>(count));
  int w = previous.width;
  int h = previous.height;
  for (Level& level : levels_) {
    level.width = w;
    level.height = h;
    const auto pixels = static_cast<std::size_t>(w) * static_cast<std::size_t>(h);
    ResizeIfNeeded(level.previous, pixels);
    ResizeIfNeeded(level.current, pixels);
    w /= 2;
    h /= 2;
  }
  const auto full = static_cast<std::size_t>(previous.width) * previous.height;
  ResizeIfNeeded(warped_, full);
  ResizeIfNeeded(sum_, full);
  ResizeIfNeeded(difference_, full);
  for (int k = 0; k < 5; ++k) {
    ResizeIfNeeded(products_[k], full);
    ResizeIfNeeded(column_sums_[k], static_cast<std::size_t>(previous.width));
    ResizeIfNeeded(window_sums_[k], static_cast<std::size_t>(previous.width));
  }
  ResizeIfNeeded(row_u_, static_cast<std::size_t>(previous.width));
  ResizeIfNeeded(row_v_, static_cast<std::size_t>(previous.width));
  ResizeIfNeeded(row_valid_, static_cast<std::size_t>(previous.width));
  ResizeIfNeeded(downsample_rows_, full / 2 + static_cast<std::size_t>(previous.height));

  ConvertToFloat(previous, levels_[0].previous.data());
  ConvertToFloat(current, levels_[0].current.data());
  if (!presmooth_kernel_.empty()) {
    Presmooth(levels_[0].previous.data(), previous.width, previous.height);
    Presmooth(levels_[0].current.data(), current.width, current.height);
  }
  for (std::size_t l = 1; l < levels_.size(); ++l) {
    const Level& fine = levels_[l - 1];
    Level& coarse = levels_[l];
    Downsample(fine.previous.data(), fine.width, fine.height, coarse.previous.data(), coarse.width,
               coarse.height, downsample_rows_.data());
    Downsample(fine.current.data(), fine.width, fine.height, coarse.current.data(), coarse.width,
               coarse.height, downsample_rows_.data());
  }
}

std::array<int, 4> LucasKanade::WarpTurned(const Level& level, float prior_u_px, float prior_v_px,
                                           double turn_rad) {
  // Target pixel (x, y) samples I2 at (x + u + a (y - cy), y + v + b (x - cx)),
  // the prior plus the turn's field (RotationalField: a = q turn, b = -turn / q).
  // Pass 1 shifts each source row y' by u - a v + a (y' - cy); pass 2 samples
  // each column x at y + v + b (x - cx). Together they sample at the target up
  // to a b (x - cx), second order in the turn (0.04 px at a 256 px edge for
  // 0.017 rad, against 2 px of field).
  const int w = level.width;
  const int h = level.height;
  const auto rotation = RotationalField::For(w, h, focal_ratio());
  const double a = rotation.focal_ratio * turn_rad;
  const double b = -turn_rad / rotation.focal_ratio;
  auto column_shift = [&](int x) { return prior_v_px + b * (x - rotation.centre_x_px); };
  auto row_shift = [&](int row) {
    return prior_u_px - a * prior_v_px + a * (row - rotation.centre_y_px);
  };
  // Taps j = -2 .. 3 around floor(shift) must stay inside the frame.
  const int v_lo = static_cast<int>(std::floor(std::min(column_shift(0), column_shift(w - 1))));
  const int v_hi = static_cast<int>(std::floor(std::max(column_shift(0), column_shift(w - 1))));
  const int y0 = std::max(0, -v_lo - kFirstTap);
  const int y1 = std::min(h, h - v_hi - (kFirstTap + kTaps - 1));
  const int first_row = y0 + v_lo + kFirstTap;
  const int last_row = y1 - 1 + v_hi + kFirstTap + kTaps - 1;  // inclusive
  const int u_lo =
      static_cast<int>(std::floor(std::min(row_shift(first_row), row_shift(last_row))));
  const int u_hi =
      static_cast<int>(std::floor(std::max(row_shift(first_row), row_shift(last_row))));
  const int x0 = std::max(0, -u_lo - kFirstTap);
  const int x1 = std::min(w, w - u_hi - (kFirstTap + kTaps - 1));
  if (x1 <= x0 || y1 <= y0) return {0, 0, 0, 0};

  const float* cur = level.current.data();
  float* rows = warped_.data();  // horizontally warped rows, indexed by source row
  float weights[kTaps];
  for (int row = first_row; row <= last_row; ++row) {
    const double shift = row_shift(row);
    const int ix = static_cast<int>(std::floor(shift));
    detail::Lanczos3Weights(static_cast<float>(shift - ix), weights);
    const std::ptrdiff_t o = static_cast<std::ptrdiff_t>(row) * w;
    SixTapRow(cur + o, ix, rows + o, weights, x0, x1);
  }
  ResizeIfNeeded(column_weights_, static_cast<std::size_t>(w) * kTaps);
  column_offsets_.resize(static_cast<std::size_t>(w));
  for (int x = x0; x < x1; ++x) {
    const double shift = column_shift(x);
    const int iy = static_cast<int>(std::floor(shift));
    detail::Lanczos3Weights(static_cast<float>(shift - iy), column_weights_.data() + x * kTaps);
    column_offsets_[static_cast<std::size_t>(x)] = (iy + kFirstTap) * w;
  }
  const float* prev = level.previous.data();
  const float* cw = column_weights_.data();
  const int* offsets = column_offsets_.data();
  for (int y = y0; y < y1; ++y) {
    const std::ptrdiff_t o = static_cast<std::ptrdiff_t>(y) * w;
    const float* base = rows + o;
    float* sum = sum_.data() + o;
    float* diff = difference_.data() + o;
    for (int x = x0; x < x1; ++x) {
      const float* tap = base + offsets[x] + x;
      const float* wt = cw + x * kTaps;
      const float warped = wt[0] * tap[0] + wt[1] * tap[w] + wt[2] * tap[2 * w] +
                           wt[3] * tap[3 * w] + wt[4] * tap[4 * w] + wt[5] * tap[5 * w];
      sum[x] = prev[o + x] + warped;
      diff[x] = warped - prev[o + x];
    }
  }
  return {x0, x1, y0, y1};
}

LucasKanade::LevelSums LucasKanade::SolveLevel(const Level& level, float prior_u_px,
                                               float prior_v_px, double turn_rad,
                                               DenseField* field) {
  const int w = level.width;
  const int h = level.height;
  const int r = options_.window_px / 2;
  const float* prev = level.previous.data();
  float* sum = sum_.data();
  float* diff = difference_.data();
  // 1. Warp the current frame by the prior and form S = I1 + I2w (for the
  //    mean-of-both-frames gradient), It = I2w - I1, over [wx0, wx1) x [wy0, wy1).
  int wx0 = 0;
  int wx1 = 0;
  int wy0 = 0;
  int wy1 = 0;
  if (turn_rad != 0.0) {
    const std::array<int, 4> region = WarpTurned(level, prior_u_px, prior_v_px, turn_rad);
    wx0 = region[0];
    wx1 = region[1];
    wy0 = region[2];
    wy1 = region[3];
  } else {
    // A uniform shift: separable Lanczos-3 with constant weights.
    const int ix = static_cast<int>(std::floor(prior_u_px));
    const int iy = static_cast<int>(std::floor(prior_v_px));
    const float fx = prior_u_px - static_cast<float>(ix);
    const float fy = prior_v_px - static_cast<float>(iy);
    // Pixels whose interpolation taps (x + ix - 2 .. x + ix + 3) lie inside the
    // frame; with a zero fraction only the centre tap is used.
    const int lo_x = fx == 0.0F ? 0 : kFirstTap;
    const int hi_x = fx == 0.0F ? 0 : kFirstTap + kTaps - 1;
    const int lo_y = fy == 0.0F ? 0 : kFirstTap;
    const int hi_y = fy == 0.0F ? 0 : kFirstTap + kTaps - 1;
    wx0 = std::max(0, -ix - lo_x);
    wx1 = std::min(w, w - ix - hi_x);
    wy0 = std::max(0, -iy - lo_y);
    wy1 = std::min(h, h - iy - hi_y);
    float weights_x[kTaps];
    float weights_y[kTaps];
    detail::Lanczos3Weights(fx, weights_x);
    detail::Lanczos3Weights(fy, weights_y);
    const float* cur = level.current.data();
    float* rows = warped_.data();  // horizontally warped rows, indexed by source row
    for (int row = wy0 + iy + lo_y; row < wy1 + iy + hi_y; ++row) {
      const std::ptrdiff_t o = static_cast<std::ptrdiff_t>(row) * w;
      if (fx == 0.0F) {
        // Integer shift: a copy, and no reads outside the source taps.
        std::copy(cur + o + ix + wx0, cur + o + ix + wx1, rows + o + wx0);
      } else {
        SixTapRow(cur + o, ix, rows + o, weights_x, wx0, wx1);
      }
    }
    for (int y = wy0; y < wy1; ++y) {
      const std::ptrdiff_t o = static_cast<std::ptrdiff_t>(y) * w;
      const float* centre = rows + static_cast<std::ptrdiff_t>(y + iy) * w;
      // With a zero fraction the weights are (0, 0, 1, 0, 0, 0): pass the centre
      // row six times rather than rows that may lie outside the frame.
      const float* taps[kTaps];
      for (int j = 0; j < kTaps; ++j) taps[j] = fy == 0.0F ? centre : centre + (j + kFirstTap) * w;
      WarpColumnSumDifferenceRow(taps, weights_y, prev + o, sum + o, diff + o, wx0, wx1);
    }
  }
  // Central differences need one more pixel on each side; the window r more.
  const int gx0 = wx0 + 1;
  const int gx1 = wx1 - 1;
  const int gy0 = wy0 + 1;
  const int gy1 = wy1 - 1;
  const int sx0 = gx0 + r;
  const int sx1 = gx1 - r;
  const int sy0 = gy0 + r;
  const int sy1 = gy1 - r;
  LevelSums sums;
  if (sx1 <= sx0 || sy1 <= sy0) return sums;
  sums.candidates = static_cast<long long>(sx1 - sx0) * (sy1 - sy0);

  // 2. Gradients and the five structure-tensor products.
  for (int y = gy0; y < gy1; ++y) {
    const std::ptrdiff_t o = static_cast<std::ptrdiff_t>(y) * w;
    TensorProductsRow(sum + o, sum + o - w, sum + o + w, diff + o, products_[0].data() + o,
                      products_[1].data() + o, products_[2].data() + o, products_[3].data() + o,
                      products_[4].data() + o, gx0, gx1);
  }

  // 3. Box sums: running column sums down the rows, direct sums along a row;
  //    4. per-pixel 2x2 solve with the eigenvalue test; 5. mean of valid pixels.
  const auto n = static_cast<float>(options_.window_px * options_.window_px);
  const float threshold = static_cast<float>(options_.min_eigenvalue) * n;
  for (int k = 0; k < 5; ++k) {
    float* cs = column_sums_[k].data();
    const float* pk = products_[k].data();
    for (int x = gx0; x < gx1; ++x) cs[x] = 0.0F;
    for (int j = sy0 - r; j <= sy0 + r; ++j) {
      const float* row = pk + static_cast<std::ptrdiff_t>(j) * w;
      for (int x = gx0; x < gx1; ++x) cs[x] += row[x];
    }
  }
  const bool write_field = field != nullptr;
  double total_u = 0.0;
  double total_v = 0.0;
  double total_valid = 0.0;
  double total_x = 0.0;
  double total_y = 0.0;
  for (int y = sy0; y < sy1; ++y) {
    if (y > sy0) {
      for (int k = 0; k < 5; ++k) {
        float* cs = column_sums_[k].data();
        const float* add = products_[k].data() + static_cast<std::ptrdiff_t>(y + r) * w;
        const float* sub = products_[k].data() + static_cast<std::ptrdiff_t>(y - r - 1) * w;
        for (int x = gx0; x < gx1; ++x) cs[x] += add[x] - sub[x];
      }
    }
    for (int k = 0; k < 5; ++k) {
      HorizontalBoxRow(column_sums_[k].data(), window_sums_[k].data(), sx0, sx1, r);
    }
    SolveRow(window_sums_[0].data(), window_sums_[1].data(), window_sums_[2].data(),
             window_sums_[3].data(), window_sums_[4].data(), row_u_.data(), row_v_.data(),
             row_valid_.data(), sx0, sx1, threshold);
    const float* ru = row_u_.data();
    const float* rv = row_v_.data();
    const float* rk = row_valid_.data();
    float acc_u[kLanes] = {};
    float acc_v[kLanes] = {};
    float acc_k[kLanes] = {};
    float acc_kx[kLanes] = {};  // the valid pixels' column indices (exact in float below 2^24)
    int x = sx0;
    for (; x + kLanes <= sx1; x += kLanes) {
      for (int j = 0; j < kLanes; ++j) {
        acc_u[j] += ru[x + j];
        acc_v[j] += rv[x + j];
        acc_k[j] += rk[x + j];
        acc_kx[j] += rk[x + j] * static_cast<float>(x + j);
      }
    }
    for (; x < sx1; ++x) {
      acc_u[0] += ru[x];
      acc_v[0] += rv[x];
      acc_k[0] += rk[x];
      acc_kx[0] += rk[x] * static_cast<float>(x);
    }
    double row_valid = 0.0;
    for (int j = 0; j < kLanes; ++j) {
      total_u += acc_u[j];
      total_v += acc_v[j];
      row_valid += acc_k[j];
      total_x += acc_kx[j];
    }
    total_valid += row_valid;
    total_y += row_valid * y;
    if (write_field) {
      const std::ptrdiff_t o = static_cast<std::ptrdiff_t>(y) * w;
      float* fu = field->u_px.data() + o;
      float* fv = field->v_px.data() + o;
      std::uint8_t* fk = field->valid.data() + o;
      // The prior at each pixel: the shift plus the turn's field.
      const auto rotation = RotationalField::For(w, h, focal_ratio());
      const auto prior_u_row = static_cast<float>(prior_u_px + turn_rad * rotation.dx_px(0.0, y));
      for (int xx = sx0; xx < sx1; ++xx) {
        // ru, rv are already 0 where the pixel was rejected.
        const auto prior_v = static_cast<float>(prior_v_px + turn_rad * rotation.dy_px(xx, 0.0));
        fu[xx] = rk[xx] * prior_u_row + ru[xx];
        fv[xx] = rk[xx] * prior_v + rv[xx];
        fk[xx] = static_cast<std::uint8_t>(rk[xx]);
      }
    }
  }
  sums.sum_u_px = total_u;
  sums.sum_v_px = total_v;
  sums.valid = static_cast<long long>(std::llround(total_valid));
  sums.sum_x_px = total_x;
  sums.sum_y_px = total_y;
  return sums;
}

void LucasKanade::SetTurnWarpMinPx(double px) {
  if (!(px >= 0)) throw std::invalid_argument("LucasKanade: turn_warp_min_px must be >= 0");
  options_.turn_warp_min_px = px;
}

template <typename View>
FlowResult LucasKanade::Run(View previous, View current, DenseField* field) {
  BuildPyramid(previous, current);
  // A turn is an angle: the same at every level of the pyramid. A level warps
  // by it only where it moves the level's edge by turn_warp_min_px or more:
  // below that the uniform warp is as good, and keeps its larger region (the
  // turned warp always needs all six taps).
  const double turn = turn_prior();
  double warped_turn = 0.0;  // the turn the last solve's warp held
  double u_px = 0.0;
  double v_px = 0.0;
  LevelSums last;
  for (int l = static_cast<int>(levels_.size()) - 1; l >= 0; --l) {
    const Level& level = levels_[static_cast<std::size_t>(l)];
    if (l + 1 < static_cast<int>(levels_.size())) {
      u_px *= 2.0;
      v_px *= 2.0;
    }
    // A prior beyond half the frame leaves no overlap to measure; such a
    // prior can only come from a bad coarse estimate, so restart from zero.
    if (std::abs(u_px) > 0.5 * level.width || std::abs(v_px) > 0.5 * level.height) {
      u_px = 0.0;
      v_px = 0.0;
    }
    for (int it = 0; it < options_.iterations; ++it) {
      const bool finest_last = l == 0 && it + 1 == options_.iterations;
      // The field's largest displacement: q (h / 2) along u, (w / 2) / q along v.
      const double q = focal_ratio();
      const double edge_px = 0.5 * std::abs(turn) * std::max(q * level.height, level.width / q);
      // A turn that moves the edge by a quarter of the frame or more can only
      // come from a bad attitude: the level then solves without it.
      warped_turn = edge_px >= options_.turn_warp_min_px && edge_px > 0 &&
                            edge_px < 0.25 * std::min(level.width, level.height)
                        ? turn
                        : 0.0;
      last = SolveLevel(level, static_cast<float>(u_px), static_cast<float>(v_px), warped_turn,
                        finest_last ? field : nullptr);
      if (last.valid == 0) break;
      u_px += last.sum_u_px / static_cast<double>(last.valid);
      v_px += last.sum_v_px / static_cast<double>(last.valid);
    }
  }
  FlowResult result;
  if (last.valid == 0 || last.candidates == 0) return result;
  result.dx_px = u_px;
  result.dy_px = v_px;
  result.valid_pixels = static_cast<int>(last.valid);
  result.confidence = static_cast<double>(last.valid) / static_cast<double>(last.candidates);
  // The estimate is the mean of the final dense field (the prior is uniform),
  // so its rotational response is the mean rotational field over the same
  // valid pixels: the field is linear, so that is the field at their centroid.
  const double count = static_cast<double>(last.valid);
  const Level& finest = levels_.front();
  const auto field_of_rotation = RotationalField::For(finest.width, finest.height, focal_ratio());
  result.rotation_dx_px_per_rad = field_of_rotation.dx_px(0.0, last.sum_y_px / count);
  result.rotation_dy_px_per_rad = field_of_rotation.dy_px(last.sum_x_px / count, 0.0);
  // The shift u, v was solved around the turn's field: the whole mean flow
  // adds the field's mean over the same pixels.
  result.dx_px += warped_turn * result.rotation_dx_px_per_rad;
  result.dy_px += warped_turn * result.rotation_dy_px_per_rad;
  return result;
}

// Operations per loop body, counted from the code above (a multiply-add is
// two): ConvertToFloat 1 a pixel, both images; Downsample 7 an output pixel
// of each pass (two adds, two sums, two scales, one normalise), both images;
// per level and iteration, over the level's pixels: SixTapRow 11, the
// vertical warp with sum and difference 13, TensorProductsRow 9, the running
// column sums 2 a product (10), the horizontal box 2r a product (10r),
// SolveRow 16 (a square root and a divide among them), the reductions 3 (the
// rotational response's column sum, for per-pixel de-rotation only, is not counted).
// Border effects (a few rows and columns) are ignored: an upper bound.
double LucasKanade::OperationsPerFrame(int width, int height) const {
  const double r = options_.window_px / 2;
  const double per_pixel_iteration = 11 + 13 + 9 + 10 + 10 * r + 16 + 3;
  double ops = 2.0 * width * height;  // ConvertToFloat
  // The prefilter: two passes of 2r + 1 multiply-adds per pixel, two frames.
  ops += 2.0 * 2.0 * static_cast<double>(presmooth_kernel_.size()) * width * height;
  int w = width, h = height;
  for (int level = 0; level < options_.pyramid_levels; ++level) {
    if (level > 0) {
      if (w / 2 < MinimumSizePx() || h / 2 < MinimumSizePx()) break;
      // Horizontal pass over h rows of w/2 outputs, vertical over h/2 x w/2; two images.
      ops += 2.0 * 7.0 * (static_cast<double>(h) * (w / 2) + static_cast<double>(h / 2) * (w / 2));
      w /= 2;
      h /= 2;
    }
    ops += options_.iterations * per_pixel_iteration * w * h;
  }
  return ops;
}

}  // namespace beeloop::flow
