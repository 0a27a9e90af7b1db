#include "beeloop/flow/image_interpolation.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <stdexcept>
#include <string>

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
}

FlowResult ImageInterpolation::DoCompute(ImageView previous, ImageView current) {
  const int s = options_.shift_px;
  const int margin = s + options_.border_px;
  const int x0 = margin;
  const int x1 = previous.width - margin;
  const int y0 = margin;
  const int y1 = previous.height - margin;
  // Integer sums of the un-halved differences A2 = f1 - f2, B2 = f3 - f4 and
  // E = I2 - I1: exact, and |A2 E| <= 255^2 so a row fits int32 for widths
  // below 33000; rows are added in int64.
  std::int64_t aa = 0;
  std::int64_t ab = 0;
  std::int64_t bb = 0;
  std::int64_t ae = 0;
  std::int64_t be = 0;
  // Coordinate-weighted sums for the rotational response (x- and y-weighted
  // moments of the normal matrix): y-weighted ones per row, x-weighted ones per
  // pixel in int64 (|A2 B2 x| reaches 2^24 a pixel at 256 px).
  std::int64_t aa_y = 0;
  std::int64_t ab_y = 0;
  std::int64_t ab_x = 0;
  std::int64_t bb_x = 0;
  for (int y = y0; y < y1; ++y) {
    const std::uint8_t* p = previous.row(y);
    const std::uint8_t* up = previous.row(y - s);
    const std::uint8_t* down = previous.row(y + s);
    const std::uint8_t* c = current.row(y);
    std::int32_t raa = 0;
    std::int32_t rab = 0;
    std::int32_t rbb = 0;
    std::int32_t rae = 0;
    std::int32_t rbe = 0;
    std::int64_t rab_x = 0;
    std::int64_t rbb_x = 0;
    for (int x = x0; x < x1; ++x) {
      // f1 = I1(x - s), f2 = I1(x + s), f3 = I1(y - s), f4 = I1(y + s).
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
    aa_y += static_cast<std::int64_t>(raa) * y;
    ab_y += static_cast<std::int64_t>(rab) * y;
    ab_x += rab_x;
    bb_x += rbb_x;
    aa += raa;
    ab += rab;
    bb += rbb;
    ae += rae;
    be += rbe;
  }
  FlowResult result;
  const double count = static_cast<double>(x1 - x0) * static_cast<double>(y1 - y0);
  if (count <= 0.0) return result;
  // Model: I2 = I1 + (dx / 2s) A2 + (dy / 2s) B2. Normal matrix of the halved
  // regressors A = A2 / 2s, per pixel, for the threshold and the confidence.
  const double scale = 1.0 / (4.0 * s * s * count);
  const double maa = static_cast<double>(aa) * scale;
  const double mab = static_cast<double>(ab) * scale;
  const double mbb = static_cast<double>(bb) * scale;
  const double half_trace = 0.5 * (maa + mbb);
  const double root = std::hypot(0.5 * (maa - mbb), mab);
  const double lambda_min = half_trace - root;
  const double lambda_max = half_trace + root;
  if (!(lambda_min >= options_.min_eigenvalue)) return result;
  // Solve [aa ab; ab bb] c = [ae; be] exactly in doubles, then dx = 2 s c_x.
  const double daa = static_cast<double>(aa);
  const double dab = static_cast<double>(ab);
  const double dbb = static_cast<double>(bb);
  const double det = daa * dbb - dab * dab;
  const double cx = (dbb * static_cast<double>(ae) - dab * static_cast<double>(be)) / det;
  const double cy = (daa * static_cast<double>(be) - dab * static_cast<double>(ae)) / det;
  result.dx_px = 2.0 * s * cx;
  result.dy_px = 2.0 * s * cy;
  result.confidence = lambda_min / lambda_max;
  result.valid_pixels = static_cast<int>(count);
  // Rotational response: the same solve applied to the residual E_rot =
  // (A2 r_x + B2 r_y) / 2s that the rotational field r (RotationalField) would
  // make, r_x = q (y - cy), r_y = -(x - cx) / q; dx = 2 s c_x cancels the 1/2s.
  const auto field = RotationalField::For(previous.width, previous.height, focal_ratio());
  const double q = field.focal_ratio;
  const double rhs_a = q * (static_cast<double>(aa_y) - field.centre_y_px * daa) -
                       (static_cast<double>(ab_x) - field.centre_x_px * dab) / q;
  const double rhs_b = q * (static_cast<double>(ab_y) - field.centre_y_px * dab) -
                       (static_cast<double>(bb_x) - field.centre_x_px * dbb) / q;
  result.rotation_dx_px_per_rad = (dbb * rhs_a - dab * rhs_b) / det;
  result.rotation_dy_px_per_rad = (daa * rhs_b - dab * rhs_a) / det;
  return result;
}

// Per pixel of the window: three differences and five multiply-adds (13);
// per row five adds into the totals; the 2 x 2 solve at the end is constant.
// The rotational response's two extra multiply-adds a pixel are not counted:
// they serve per-pixel de-rotation, which a target without it leaves out.
double ImageInterpolation::OperationsPerFrame(int width, int height) const {
  const int margin = options_.shift_px + options_.border_px;
  const double w = std::max(0, width - 2 * margin), h = std::max(0, height - 2 * margin);
  return 13.0 * w * h + 5.0 * h + 30.0;
}

}  // namespace beeloop::flow
