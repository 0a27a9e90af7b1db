#include "beeloop/flow/rigid_motion.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include "beeloop/flow/lucas_kanade.hpp"

namespace beeloop::flow {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
/// Huber's tuning constant (95 % efficiency on Gaussian residuals).
constexpr double kHuber = 1.345;
/// A robust sigma from the median absolute residual (Gaussian consistency).
constexpr double kMadToSigma = 1.4826;

using Matrix3 = Eigen::Matrix3d;
/// Camera-axes rates per solved body rate: at most three columns, on the stack.
using RateMap = Eigen::Matrix<double, 3, Eigen::Dynamic, 0, 3, 3>;

/// Sensor axes to camera axes: c_u = y_s, c_v = -x_s, c_z = z_s.
Matrix3 SensorToCamera() {
  Matrix3 c;
  c << 0, 1, 0, -1, 0, 0, 0, 0, 1;
  return c;
}

Matrix3 SensorToBody(const RigidFlowView& view) {
  Matrix3 r;
  r << view.sensor_to_body[0], view.sensor_to_body[1], view.sensor_to_body[2],
      view.sensor_to_body[3], view.sensor_to_body[4], view.sensor_to_body[5],
      view.sensor_to_body[6], view.sensor_to_body[7], view.sensor_to_body[8];
  return r;
}

/// One pixel's two model rows: flow along u and v (px/s) per unit of each
/// camera-axes rate and of each camera-axes translation over depth.
struct PixelRows {
  Eigen::Vector3d rate_u, rate_v;
  Eigen::Vector3d translation_u, translation_v;
};

PixelRows RowsAt(const RigidFlowView& view, double u_px, double v_px) {
  const double fx = view.focal_x_px, fy = view.focal_y_px;
  const double x = (u_px - 0.5 * (view.width - 1)) / fx;
  const double y = (v_px - 0.5 * (view.height - 1)) / fy;
  const auto& n = view.plane_normal_camera;
  const double g = std::max(0.0, x * n[0] + y * n[1] + n[2]);
  PixelRows rows;
  rows.rate_u = fx * Eigen::Vector3d(x * y, -(1 + x * x), y);
  rows.rate_v = fy * Eigen::Vector3d(1 + y * y, -x * y, -x);
  rows.translation_u = fx * g * Eigen::Vector3d(-1, 0, x);
  rows.translation_v = fy * g * Eigen::Vector3d(0, -1, y);
  return rows;
}

void CheckView(const RigidFlowView& view, std::size_t index) {
  const auto pixels = static_cast<std::size_t>(view.width) * static_cast<std::size_t>(view.height);
  const std::string which = "FitRigidMotion: view " + std::to_string(index) + ": ";
  if (view.width <= 0 || view.height <= 0) throw std::invalid_argument(which + "empty field");
  if (view.u_px_per_s.size() != pixels || view.v_px_per_s.size() != pixels ||
      view.valid.size() != pixels) {
    throw std::invalid_argument(which + "expected " + std::to_string(pixels) +
                                " values in each of u, v and valid");
  }
  if (!(view.focal_x_px > 0) || !(view.focal_y_px > 0)) {
    throw std::invalid_argument(which + "expected positive focal lengths");
  }
}

}  // namespace

std::array<double, 2> RigidMotionFlow(const RigidFlowView& view, double u_px, double v_px,
                                      const std::array<double, 3>& rate_body_radps,
                                      const std::array<double, 3>& translation_over_depth_per_s) {
  const Matrix3 to_camera = SensorToCamera();
  const Eigen::Vector3d rate_camera =
      to_camera * SensorToBody(view).transpose() *
      Eigen::Vector3d(rate_body_radps[0], rate_body_radps[1], rate_body_radps[2]);
  const Eigen::Vector3d translation_camera =
      to_camera * Eigen::Vector3d(translation_over_depth_per_s[0], translation_over_depth_per_s[1],
                                  translation_over_depth_per_s[2]);
  const PixelRows rows = RowsAt(view, u_px, v_px);
  return {rows.rate_u.dot(rate_camera) + rows.translation_u.dot(translation_camera),
          rows.rate_v.dot(rate_camera) + rows.translation_v.dot(translation_camera)};
}

RigidMotionFit FitRigidMotion(std::span<const RigidFlowView> views,
                              const RigidMotionOptions& options) {
  RigidMotionFit fit;
  fit.rate_radps.fill(kNaN);
  fit.rate_sigma_radps.fill(kNaN);
  fit.translation_over_depth_per_s.assign(views.size(), {kNaN, kNaN, kNaN});
  fit.translation_sigma_per_s.assign(views.size(), {kNaN, kNaN, kNaN});
  fit.residual_rms_px_per_s = kNaN;
  if (views.empty()) return fit;
  for (std::size_t i = 0; i < views.size(); ++i) CheckView(views[i], i);

  // Unknowns: the solved body rates, then three camera-axes translations per view.
  std::array<int, 3> rate_column{-1, -1, -1};
  int rates = 0;
  for (int a = 0; a < 3; ++a) {
    if (options.solve_rate[a]) rate_column[a] = rates++;
  }
  const int unknowns = rates + 3 * static_cast<int>(views.size());
  // Per view, the camera-axes rate per body rate: C R^T, its columns the solved ones.
  std::vector<RateMap> rate_maps;
  // Per view, the camera-axes rate of the axes held at their known values.
  std::vector<Eigen::Vector3d> held_rates;
  Eigen::Vector3d held_body = Eigen::Vector3d::Zero();
  for (int a = 0; a < 3; ++a) {
    if (rate_column[a] < 0) held_body(a) = options.known_rate_body_radps[a];
  }
  if (!held_body.allFinite()) return fit;
  for (const RigidFlowView& view : views) {
    const Matrix3 full = SensorToCamera() * SensorToBody(view).transpose();
    RateMap map(3, rates);
    for (int a = 0; a < 3; ++a) {
      if (rate_column[a] >= 0) map.col(rate_column[a]) = full.col(a);
    }
    rate_maps.push_back(map);
    held_rates.push_back(full * held_body);
  }

  // Every valid pixel gives two rows, each nonzero only in the rates and its
  // view's translation. Built once; the passes below reuse them.
  std::size_t valid_pixels = 0;
  for (const RigidFlowView& view : views) {
    valid_pixels += static_cast<std::size_t>(
        std::count_if(view.valid.begin(), view.valid.end(), [](std::uint8_t k) { return k != 0; }));
  }
  // Rows are stored per view, as six coefficients (the solved rates, zero
  // padded to three, then the view's translations): a view's rows touch only
  // those columns, so each view's normal block is a fixed 6 x 6 sum.
  using Row = Eigen::Matrix<double, 6, 1>;
  struct ViewRows {
    std::size_t begin = 0, end = 0;
    std::array<int, 6> column{};  ///< the unknown of each coefficient; -1: none
  };
  std::vector<Row, Eigen::aligned_allocator<Row>> model_rows;
  std::vector<double> measured;
  std::vector<ViewRows> view_rows(views.size());
  model_rows.reserve(2 * valid_pixels);
  measured.reserve(2 * valid_pixels);
  for (std::size_t i = 0; i < views.size(); ++i) {
    const RigidFlowView& view = views[i];
    ViewRows& range = view_rows[i];
    range.begin = model_rows.size();
    const int t0 = rates + 3 * static_cast<int>(i);
    for (int k = 0; k < 3; ++k) range.column[k] = k < rates ? k : -1;
    for (int k = 0; k < 3; ++k) range.column[3 + k] = t0 + k;
    for (int v = 0; v < view.height; ++v) {
      for (int u = 0; u < view.width; ++u) {
        const std::size_t k = static_cast<std::size_t>(v) * view.width + u;
        if (!view.valid[k]) continue;
        const PixelRows rows = RowsAt(view, u, v);
        Row row = Row::Zero();
        row.head(rates) = rate_maps[i].transpose().lazyProduct(rows.rate_u);
        row.tail<3>() = rows.translation_u;
        model_rows.push_back(row);
        measured.push_back(static_cast<double>(view.u_px_per_s[k]) -
                           rows.rate_u.dot(held_rates[i]));
        row.head(rates) = rate_maps[i].transpose().lazyProduct(rows.rate_v);
        row.tail<3>() = rows.translation_v;
        model_rows.push_back(row);
        measured.push_back(static_cast<double>(view.v_px_per_s[k]) -
                           rows.rate_v.dot(held_rates[i]));
      }
    }
    range.end = model_rows.size();
  }

  std::vector<double> weights;
  std::vector<double> residuals;
  std::vector<double> magnitudes;
  residuals.reserve(model_rows.size());
  magnitudes.reserve(model_rows.size());
  Eigen::VectorXd solution;
  Eigen::MatrixXd normal(unknowns, unknowns);
  Eigen::VectorXd rhs(unknowns);
  long rows_used = static_cast<long>(model_rows.size());
  for (int pass = 0; pass <= std::max(0, options.robust_iterations); ++pass) {
    if (rows_used <= unknowns) return fit;
    normal.setZero();
    rhs.setZero();
    for (const ViewRows& range : view_rows) {
      Eigen::Matrix<double, 6, 6> block = Eigen::Matrix<double, 6, 6>::Zero();
      Row block_rhs = Row::Zero();
      for (std::size_t r = range.begin; r < range.end; ++r) {
        const double w = weights.empty() ? 1.0 : weights[r];
        const Row wa = w * model_rows[r];
        block.noalias() += wa * model_rows[r].transpose();
        block_rhs += measured[r] * wa;
      }
      for (int i = 0; i < 6; ++i) {
        if (range.column[i] < 0) continue;
        rhs(range.column[i]) += block_rhs(i);
        for (int j = 0; j < 6; ++j) {
          if (range.column[j] >= 0) normal(range.column[i], range.column[j]) += block(i, j);
        }
      }
    }
    const Eigen::LDLT<Eigen::MatrixXd> solve(normal);
    // A singular system (a rate no pixel constrains): refuse rather than guess.
    const Eigen::VectorXd d = solve.vectorD().cwiseAbs();
    if (solve.info() != Eigen::Success || d.minCoeff() <= 1e-12 * d.maxCoeff()) return fit;
    solution = solve.solve(rhs);
    residuals.clear();
    for (const ViewRows& range : view_rows) {
      Row x = Row::Zero();
      for (int i = 0; i < 6; ++i) {
        if (range.column[i] >= 0) x(i) = solution(range.column[i]);
      }
      for (std::size_t r = range.begin; r < range.end; ++r) {
        residuals.push_back(measured[r] - model_rows[r].dot(x));
      }
    }
    if (pass == options.robust_iterations) break;
    magnitudes.resize(residuals.size());
    std::transform(residuals.begin(), residuals.end(), magnitudes.begin(),
                   [](double r) { return std::abs(r); });
    auto middle = magnitudes.begin() + static_cast<std::ptrdiff_t>(magnitudes.size() / 2);
    std::nth_element(magnitudes.begin(), middle, magnitudes.end());
    const double threshold = kHuber * kMadToSigma * *middle;
    if (!(threshold > 0)) break;  // an exact fit: nothing to reweight
    weights.resize(residuals.size());
    for (std::size_t i = 0; i < residuals.size(); ++i) {
      const double r = std::abs(residuals[i]);
      weights[i] = r <= threshold ? 1.0 : threshold / r;
    }
  }

  double weighted_square_sum = 0, weight_sum = 0;
  for (std::size_t i = 0; i < residuals.size(); ++i) {
    const double w = weights.empty() ? 1.0 : weights[i];
    weighted_square_sum += w * residuals[i] * residuals[i];
    weight_sum += w;
  }
  const double variance = weighted_square_sum / static_cast<double>(rows_used - unknowns);
  const double patch = std::max(1.0, options.correlation_px * options.correlation_px);
  const Eigen::MatrixXd covariance =
      variance * patch * normal.ldlt().solve(Eigen::MatrixXd::Identity(unknowns, unknowns));

  fit.ok = true;
  fit.pixels = static_cast<int>(rows_used / 2);
  fit.residual_rms_px_per_s = std::sqrt(weighted_square_sum / weight_sum);
  for (int a = 0; a < 3; ++a) {
    if (rate_column[a] < 0) continue;
    fit.rate_radps[a] = solution(rate_column[a]);
    fit.rate_sigma_radps[a] = std::sqrt(covariance(rate_column[a], rate_column[a]));
  }
  const Matrix3 to_sensor = SensorToCamera().transpose();
  for (std::size_t i = 0; i < views.size(); ++i) {
    const int t0 = rates + 3 * static_cast<int>(i);
    const Eigen::Vector3d t = to_sensor * solution.segment<3>(t0);
    fit.translation_over_depth_per_s[i] = {t.x(), t.y(), t.z()};
    const Matrix3 c = to_sensor * covariance.block<3, 3>(t0, t0) * to_sensor.transpose();
    fit.translation_sigma_per_s[i] = {std::sqrt(c(0, 0)), std::sqrt(c(1, 1)), std::sqrt(c(2, 2))};
  }
  return fit;
}

WarpedRateFit FitRatesThroughWarp(FlowAlgorithm& algorithm, ImageView previous, ImageView current,
                                  double frame_rate_hz, double initial_turn_rad,
                                  RigidFlowView geometry, const RigidMotionOptions& options,
                                  int passes, DenseField* field,
                                  std::vector<float>* field_u_px_per_s,
                                  std::vector<float>* field_v_px_per_s) {
  if (!(frame_rate_hz > 0) || passes < 1) {
    throw std::invalid_argument("FitRatesThroughWarp: expected a positive frame rate and passes");
  }
  auto* lk = dynamic_cast<LucasKanade*>(&algorithm);
  const double warp_min_px = lk ? lk->options().turn_warp_min_px : 0.0;
  if (lk) lk->SetTurnWarpMinPx(0.0);
  WarpedRateFit out;
  double turn = std::isfinite(initial_turn_rad) ? initial_turn_rad : 0.0;
  try {
    for (out.passes = 1; out.passes <= passes; ++out.passes) {
      algorithm.SetTurnPrior(turn);
      out.flow = algorithm.ComputeDense(previous, current, field);
      field_u_px_per_s->resize(field->u_px.size());
      field_v_px_per_s->resize(field->v_px.size());
      for (std::size_t i = 0; i < field->u_px.size(); ++i) {
        (*field_u_px_per_s)[i] = static_cast<float>(field->u_px[i] * frame_rate_hz);
        (*field_v_px_per_s)[i] = static_cast<float>(field->v_px[i] * frame_rate_hz);
      }
      geometry.width = field->width;
      geometry.height = field->height;
      geometry.u_px_per_s = *field_u_px_per_s;
      geometry.v_px_per_s = *field_v_px_per_s;
      geometry.valid = field->valid;
      RigidMotionFit fit = FitRigidMotion(std::span(&geometry, 1), options);
      // A later pass that cannot fit keeps the last good one.
      if (!fit.ok && out.passes > 1) break;
      out.fit = std::move(fit);
      if (!out.fit.ok || !std::isfinite(out.fit.rate_radps[2])) break;
      // The turn about the optical axis between the frames: z_s's rate, in
      // the sensor's axes (the view's own, whatever its mount).
      const Eigen::Vector3d body(std::isfinite(out.fit.rate_radps[0]) ? out.fit.rate_radps[0] : 0.0,
                                 std::isfinite(out.fit.rate_radps[1]) ? out.fit.rate_radps[1] : 0.0,
                                 out.fit.rate_radps[2]);
      turn = (SensorToBody(geometry).transpose() * body).z() / frame_rate_hz;
    }
  } catch (...) {
    if (lk) lk->SetTurnWarpMinPx(warp_min_px);
    throw;
  }
  if (lk) lk->SetTurnWarpMinPx(warp_min_px);
  out.passes = std::min(out.passes, passes);
  return out;
}

}  // namespace beeloop::flow
