#include "beeloop/firmware/fixed_flow.hpp"

namespace beeloop::firmware {

const char* ToString(FlowAlgorithmId id) {
  switch (id) {
    case FlowAlgorithmId::kNone:
      return "none";
    case FlowAlgorithmId::kImageInterpolation:
      return "image_interpolation";
    case FlowAlgorithmId::kLucasKanade:
      return "lucas_kanade";
  }
  return "unknown";
}

const char* ToString(FlowConfigStatus status) {
  switch (status) {
    case FlowConfigStatus::kOk:
      return "ok";
    case FlowConfigStatus::kUnknownAlgorithm:
      return "unknown flow algorithm";
    case FlowConfigStatus::kShift:
      return "shift_px outside 1..4";
    case FlowConfigStatus::kWindow:
      return "window_px even or outside 3..15";
    case FlowConfigStatus::kEigenvalue:
      return "min_eigenvalue is 0";
    case FlowConfigStatus::kFocalRatio:
      return "focal_ratio outside 1/16..16";
    case FlowConfigStatus::kFrameTooSmall:
      return "frame too small for the flow's border";
    case FlowConfigStatus::kFrameSize:
      return "frames differ in size or hold more than 128 x 256 pixels";
    case FlowConfigStatus::kScratch:
      return "scratch memory too small for the frame";
  }
  return "unknown";
}

FlowConfigStatus ValidateFlowConfig(const FlowConfig& c) {
  switch (c.algorithm) {
    case FlowAlgorithmId::kImageInterpolation:
      if (c.shift_px < 1 || c.shift_px > 4) return FlowConfigStatus::kShift;
      break;
    case FlowAlgorithmId::kLucasKanade:
      if (c.window_px < 3 || c.window_px > 15 || c.window_px % 2 == 0) {
        return FlowConfigStatus::kWindow;
      }
      break;
    default:
      return FlowConfigStatus::kUnknownAlgorithm;
  }
  if (c.min_eigenvalue_q16 == 0) return FlowConfigStatus::kEigenvalue;
  // 1/16 .. 16 keeps q * (a coordinate moment) inside 64 bits.
  if (c.focal_ratio_q16 < kQ16One / 16 || c.focal_ratio_q16 > 16 * kQ16One) {
    return FlowConfigStatus::kFocalRatio;
  }
  return FlowConfigStatus::kOk;
}

namespace {

int BitLength(std::uint64_t v) { return v == 0 ? 0 : 64 - __builtin_clzll(v); }
std::uint64_t Magnitude(std::int64_t v) {
  return v < 0 ? std::uint64_t{0} - static_cast<std::uint64_t>(v) : static_cast<std::uint64_t>(v);
}
/// To int32, saturated symmetrically (-INT32_MAX .. INT32_MAX).
std::int32_t Saturate(std::int64_t v) {
  if (v > INT32_MAX) return INT32_MAX;
  if (v < -INT32_MAX) return -INT32_MAX;
  return static_cast<std::int32_t>(v);
}

}  // namespace

namespace fixed {

std::int32_t DivQ16(std::int64_t num, std::uint32_t mult, std::int64_t den) {
  // The remainder times mult * 2^16 must stay below 2^62: a denominator
  // longer than that is shortened, with the numerator, by the same shift
  // (a relative error below 2^-35, far below the result's last place).
  const int excess = BitLength(static_cast<std::uint64_t>(den)) - (46 - BitLength(mult));
  if (excess > 0) {
    num >>= excess;  // arithmetic: rounds towards minus infinity, as den's shift does
    den >>= excess;
  }
  const std::int64_t whole = num / den;
  if (whole > 32767 || whole < -32767) return num < 0 ? -INT32_MAX : INT32_MAX;
  const std::int64_t rest = (num - whole * den) * static_cast<std::int64_t>(mult) * 65536;
  const std::int64_t half = den / 2;
  const std::int64_t fraction = (rest >= 0 ? rest + half : rest - half) / den;
  return Saturate(whole * static_cast<std::int64_t>(mult) * 65536 + fraction);
}

std::uint64_t Isqrt(std::uint64_t v) {
  std::uint64_t root = 0;
  std::uint64_t bit = std::uint64_t{1} << 62;
  while (bit > v) bit >>= 2;
  while (bit != 0) {
    if (v >= root + bit) {
      v -= root + bit;
      root = (root >> 1) + bit;
    } else {
      root >>= 1;
    }
    bit >>= 2;
  }
  return root;
}

}  // namespace fixed

namespace {

using fixed::DivQ16;

// round(a b / den 2^16), saturated, for |a| < 2^31, any b and den > 0: b is
// shortened to 31 bits (a relative error below 2^-30 of the term) and the
// shift comes back as DivQ16's multiplier, up to 2^10, and beyond that on
// the result.
std::int32_t ProductQ16(std::int64_t a, std::int64_t b, std::int64_t den) {
  const int k = BitLength(Magnitude(b)) > 31 ? BitLength(Magnitude(b)) - 31 : 0;
  const int into_mult = k > 10 ? 10 : k;
  const std::int64_t q = DivQ16(a * (b >> k), std::uint32_t{1} << into_mult, den);
  const int rest = k - into_mult;
  if (rest == 0) return static_cast<std::int32_t>(q);
  if (q > (std::int64_t{INT32_MAX} >> rest) || q < -(std::int64_t{INT32_MAX} >> rest)) {
    return q < 0 ? -INT32_MAX : INT32_MAX;
  }
  return static_cast<std::int32_t>(q * (std::int64_t{1} << rest));
}

// round(num / den), den > 0.
std::int64_t RoundDiv(std::int64_t num, std::int64_t den) {
  return (num >= 0 ? num + den / 2 : num - den / 2) / den;
}

// Srinivasan's one-shot solve over the frame inside the border, the host's
// ImageInterpolation::DoCompute without a turn prior, term for term:
// A2 = I1(x - s) - I1(x + s), B2 = I1(y - s) - I1(y + s), E = I2 - I1, the
// five normal sums and the four coordinate moments of the rotational
// response. Every sum is an exact integer: |A2 E| <= 255^2 and a frame holds
// at most 128 x 256 pixels, so each sum stays below 2^31 in magnitude.
FlowConfigStatus ImageInterpolation(const FlowConfig& config, GrayView previous, GrayView current,
                                    FixedFlowResult* out) {
  const int s = config.shift_px;
  const int margin = s + config.border_px;
  const int w = previous.width;
  const int h = previous.height;
  const int x0 = margin;
  const int x1 = w - margin;
  const int y0 = margin;
  const int y1 = h - margin;
  if (x1 <= x0 || y1 <= y0) return FlowConfigStatus::kFrameTooSmall;
  std::int64_t aa = 0, ab = 0, bb = 0, ae = 0, be = 0;
  std::int64_t aa_y = 0, ab_y = 0, ab_x = 0, bb_x = 0;
  for (int y = y0; y < y1; ++y) {
    const std::uint8_t* p = previous.row(y);
    const std::uint8_t* up = previous.row(y - s);
    const std::uint8_t* down = previous.row(y + s);
    const std::uint8_t* c = current.row(y);
    std::int32_t raa = 0, rab = 0, rbb = 0, rae = 0, rbe = 0;
    std::int64_t rab_x = 0, rbb_x = 0;
    for (int x = x0; x < x1; ++x) {
      const std::int32_t a2 = static_cast<std::int32_t>(p[x - s]) - p[x + s];
      const std::int32_t b2 = static_cast<std::int32_t>(up[x]) - down[x];
      const std::int32_t e = static_cast<std::int32_t>(c[x]) - p[x];
      raa += a2 * a2;
      rab += a2 * b2;
      rbb += b2 * b2;
      rae += a2 * e;
      rbe += b2 * e;
      rab_x += static_cast<std::int64_t>(a2 * b2) * x;
      rbb_x += static_cast<std::int64_t>(b2 * b2) * x;
    }
    aa += raa;
    ab += rab;
    bb += rbb;
    ae += rae;
    be += rbe;
    aa_y += static_cast<std::int64_t>(raa) * y;
    ab_y += static_cast<std::int64_t>(rab) * y;
    ab_x += rab_x;
    bb_x += rbb_x;
  }
  *out = {};
  const std::int64_t count = static_cast<std::int64_t>(x1 - x0) * (y1 - y0);
  // Eigenvalues of the per-pixel normal matrix of the halved regressors,
  // [aa ab; ab bb] / (4 s^2 N): lambda = (T -+ R) / (8 s^2 N), T = aa + bb,
  // R = sqrt((aa - bb)^2 + 4 ab^2). Taken on sums halved until below 2^30 so
  // that R's square fits 64 bits (at most one halving: the sums stay below 2^31).
  constexpr std::int64_t kLimit = std::int64_t{1} << 30;
  const int k = aa >= kLimit || bb >= kLimit || ab >= kLimit || ab <= -kLimit ? 1 : 0;
  const std::int64_t haa = aa >> k, hbb = bb >> k, hab = ab >> k;
  const std::int64_t t = haa + hbb;
  const std::uint64_t d = static_cast<std::uint64_t>((haa - hbb) * (haa - hbb)) +
                          4 * static_cast<std::uint64_t>(hab * hab);
  const auto r = static_cast<std::int64_t>(fixed::Isqrt(d));
  // lambda_min >= m  <=>  (T - R) 2^16 >= 8 s^2 N m_q16.
  const std::int64_t lhs = (t - r) << (16 + k);
  const std::int64_t rhs = 8 * s * s * count * static_cast<std::int64_t>(config.min_eigenvalue_q16);
  if (t - r <= 0 || lhs < rhs) return FlowConfigStatus::kOk;
  const std::int64_t det = aa * bb - ab * ab;
  if (det <= 0) return FlowConfigStatus::kOk;
  const auto two_s = static_cast<std::uint32_t>(2 * s);
  out->dx_q16 = DivQ16(bb * ae - ab * be, two_s, det);
  out->dy_q16 = DivQ16(aa * be - ab * ae, two_s, det);
  const std::int64_t confidence = ((t - r) << 16) / (t + r);  // lambda_min / lambda_max
  out->confidence_q16 = static_cast<std::uint16_t>(confidence > 65535 ? 65535 : confidence);
  out->valid_pixels = static_cast<std::uint32_t>(count);
  // Rotational response (the host's derivation): the solve applied to the
  // residual (A2 r_x + B2 r_y) / 2s of the field r_x = q (y - cy),
  // r_y = -(x - cx) / q, cy = (h - 1) / 2, cx = (w - 1) / 2. Twice the
  // right-hand sides, in whole units (a few bits of a 45-bit value lost):
  //   2 rhs_a = q (2 aa_y - (h - 1) aa) - (2 ab_x - (w - 1) ab) / q, and rhs_b likewise.
  const std::int64_t q = config.focal_ratio_q16;
  auto twice_rhs = [&](std::int64_t m_y, std::int64_t s_y, std::int64_t m_x, std::int64_t s_x) {
    const std::int64_t ys = 2 * m_y - static_cast<std::int64_t>(h - 1) * s_y;
    const std::int64_t xs = 2 * m_x - static_cast<std::int64_t>(w - 1) * s_x;
    return RoundDiv(q * ys, 65536) - RoundDiv(xs * 65536, q);
  };
  std::int64_t rhs_a = twice_rhs(aa_y, aa, ab_x, ab);
  std::int64_t rhs_b = twice_rhs(ab_y, ab, bb_x, bb);
  // Each term on its own (ProductQ16), so that a small right-hand side keeps
  // its bits beside a large one.
  const std::int64_t den = 2 * det;  // below 2^63: det < 2^62
  out->rotation_dx_q16 =
      Saturate(static_cast<std::int64_t>(ProductQ16(bb, rhs_a, den)) - ProductQ16(ab, rhs_b, den));
  out->rotation_dy_q16 =
      Saturate(static_cast<std::int64_t>(ProductQ16(aa, rhs_b, den)) - ProductQ16(ab, rhs_a, den));
  out->rotation_known = true;
  return FlowConfigStatus::kOk;
}

// The host's LucasKanade with one level, one solve, no prefilter and a zero
// prior (its warp is then a copy), term for term: S = I1 + I2, the gradients
// 4 gx = S(x + 1) - S(x - 1) and 4 gy likewise, gt = I2 - I1, the five
// products over a window of side 2 r + 1, each pixel's 2 x 2 solve with the
// eigenvalue test, and the mean over the pixels that pass. In the integer
// products P = 16 gx^2 (and gx gy, gy^2) and 4 gx gt (4 gy gt) a window's
// sums stay below 2^28, so the solve's products fit 64 bits.
// `column` holds five running column sums across the frame's width; the
// products of a row are formed again where they leave the window, so no
// frame-sized buffer is needed.
FlowConfigStatus LucasKanade(const FlowConfig& config, GrayView previous, GrayView current,
                             std::int32_t* column, std::size_t column_words, FixedFlowResult* out) {
  const int w = previous.width;
  const int h = previous.height;
  const int r = config.window_px / 2;
  const int gx0 = 1;
  const int gx1 = w - 1;
  const int sx0 = gx0 + r;
  const int sx1 = gx1 - r;
  const int sy0 = 1 + r;
  const int sy1 = h - 1 - r;
  if (sx1 <= sx0 || sy1 <= sy0) return FlowConfigStatus::kFrameTooSmall;
  if (column_words < FlowScratchWords(FlowAlgorithmId::kLucasKanade, w)) {
    return FlowConfigStatus::kScratch;
  }
  std::int32_t* cs[5];
  for (int k = 0; k < 5; ++k) cs[k] = column + static_cast<std::ptrdiff_t>(k) * w;
  // Adds sign times the products of row y into the column sums.
  auto add_row = [&](int y, int sign) {
    const std::uint8_t* p = previous.row(y);
    const std::uint8_t* c = current.row(y);
    const std::uint8_t* p_up = previous.row(y - 1);
    const std::uint8_t* c_up = current.row(y - 1);
    const std::uint8_t* p_down = previous.row(y + 1);
    const std::uint8_t* c_down = current.row(y + 1);
    for (int x = gx0; x < gx1; ++x) {
      const std::int32_t gx4 = (c[x + 1] + p[x + 1]) - (c[x - 1] + p[x - 1]);
      const std::int32_t gy4 = (c_down[x] + p_down[x]) - (c_up[x] + p_up[x]);
      const std::int32_t gt = static_cast<std::int32_t>(c[x]) - p[x];
      cs[0][x] += sign * gx4 * gx4;
      cs[1][x] += sign * gx4 * gy4;
      cs[2][x] += sign * gy4 * gy4;
      cs[3][x] += sign * gx4 * gt;
      cs[4][x] += sign * gy4 * gt;
    }
  };
  for (int k = 0; k < 5; ++k) {
    for (int x = 0; x < w; ++x) cs[k][x] = 0;
  }
  for (int y = sy0 - r; y <= sy0 + r; ++y) add_row(y, 1);
  // The test lambda_min >= m n, in the sums: 2 lambda_min of the true tensor
  // is ((A + C) - sqrt((A - C)^2 + 4 B^2)) / 16, so the pixel passes when
  // L = 4 (A + C) - 128 m n >= 0 and L^2 >= 16 ((A - C)^2 + 4 B^2), with the
  // threshold in quarter units (the host's 32 m n, rounded to 1/4).
  const std::int64_t n = static_cast<std::int64_t>(config.window_px) * config.window_px;
  const std::int64_t threshold_q2 =
      RoundDiv(128 * n * static_cast<std::int64_t>(config.min_eigenvalue_q16), 65536);
  std::int64_t total_u = 0, total_v = 0, total_x = 0, total_y = 0;
  std::int64_t valid = 0;
  for (int y = sy0; y < sy1; ++y) {
    if (y > sy0) {
      add_row(y + r, 1);
      add_row(y - r - 1, -1);
    }
    std::int64_t row_valid = 0;
    for (int x = sx0; x < sx1; ++x) {
      std::int64_t ws[5] = {0, 0, 0, 0, 0};
      for (int j = -r; j <= r; ++j) {
        for (int k = 0; k < 5; ++k) ws[k] += cs[k][x + j];
      }
      const std::int64_t a = ws[0], b = ws[1], c = ws[2], p = ws[3], q = ws[4];
      const std::int64_t l = 4 * (a + c) - threshold_q2;
      if (l < 0) continue;
      const std::uint64_t spread =
          static_cast<std::uint64_t>((a - c) * (a - c)) + 4 * static_cast<std::uint64_t>(b * b);
      if (static_cast<std::uint64_t>(l) * static_cast<std::uint64_t>(l) < 16 * spread) continue;
      const std::int64_t det = a * c - b * b;
      if (det <= 0) continue;
      // u = (b q - c p) / det in the true tensor's units is 4 (B Q - C P) / det here.
      total_u += DivQ16(b * q - c * p, 4, det);
      total_v += DivQ16(b * p - a * q, 4, det);
      total_x += x;
      ++row_valid;
    }
    valid += row_valid;
    total_y += row_valid * y;
  }
  *out = {};
  if (valid == 0) return FlowConfigStatus::kOk;
  const std::int64_t candidates = static_cast<std::int64_t>(sx1 - sx0) * (sy1 - sy0);
  out->dx_q16 = Saturate(RoundDiv(total_u, valid));
  out->dy_q16 = Saturate(RoundDiv(total_v, valid));
  out->valid_pixels = static_cast<std::uint32_t>(valid);
  const std::int64_t confidence = (valid << 16) / candidates;
  out->confidence_q16 = static_cast<std::uint16_t>(confidence > 65535 ? 65535 : confidence);
  // The mean of the rotational field over the valid pixels: the field at
  // their centroid, q (y_mean - cy) and -(x_mean - cx) / q.
  const std::int64_t qr = config.focal_ratio_q16;
  const std::int64_t ys = 2 * total_y - static_cast<std::int64_t>(h - 1) * valid;
  const std::int64_t xs = 2 * total_x - static_cast<std::int64_t>(w - 1) * valid;
  out->rotation_dx_q16 = Saturate(RoundDiv(qr * ys, 2 * valid));
  out->rotation_dy_q16 = Saturate(-RoundDiv(xs * (std::int64_t{1} << 32), qr * 2 * valid));
  out->rotation_known = true;
  return FlowConfigStatus::kOk;
}

}  // namespace

FlowConfigStatus ComputeFixedFlow(const FlowConfig& config, GrayView previous, GrayView current,
                                  std::int32_t* scratch, std::size_t scratch_words,
                                  FixedFlowResult* out) {
  *out = {};
  const FlowConfigStatus status = ValidateFlowConfig(config);
  if (status != FlowConfigStatus::kOk) return status;
  // Beyond 128 x 256 pixels II's sums could leave 31 bits.
  if (previous.width != current.width || previous.height != current.height ||
      static_cast<std::uint32_t>(previous.width) * previous.height > kMaxFlowPixels) {
    return FlowConfigStatus::kFrameSize;
  }
  if (config.algorithm == FlowAlgorithmId::kImageInterpolation) {
    return ImageInterpolation(config, previous, current, out);
  }
  return LucasKanade(config, previous, current, scratch, scratch_words, out);
}

}  // namespace beeloop::firmware
