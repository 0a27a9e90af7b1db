// FitRigidMotion against fields made by moving a camera through a scene and
// projecting each pixel's scene point before and after (no flow model in
// them), and its uncertainty against the spread of repeated noisy fits.

#include "beeloop/flow/rigid_motion.hpp"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <random>
#include <vector>

namespace beeloop::flow {
namespace {

/// A camera's per-pixel field, owning its buffers.
struct Field {
  int width = 0, height = 0;
  std::vector<float> u, v;
  std::vector<std::uint8_t> valid;
  RigidFlowView view;

  void Bind() {
    view.width = width;
    view.height = height;
    view.u_px_per_s = u;
    view.v_px_per_s = v;
    view.valid = valid;
  }
};

const Eigen::Matrix3d kSensorToCamera =
    (Eigen::Matrix3d() << 0, 1, 0, -1, 0, 0, 0, 0, 1).finished();

std::array<double, 9> RowMajor(const Eigen::Matrix3d& r) {
  return {r(0, 0), r(0, 1), r(0, 2), r(1, 0), r(1, 1), r(1, 2), r(2, 0), r(2, 1), r(2, 2)};
}

/// The field a camera sees while the body moves at `velocity_body` (m/s) and
/// turns at `rate_body` (rad/s) for `dt_s`, in front of the plane n . P = d
/// (camera axes): each pixel's ray meets the plane (or, above its horizon, a
/// point 1e6 d away), the point is carried into the camera's axes at dt_s by
/// the exact rotation and translation, and projected again. A central
/// difference over +-dt_s / 2 leaves an error of order dt^2.
Field ProjectedField(int width, int height, double fov_deg, const Eigen::Matrix3d& sensor_to_body,
                     const Eigen::Vector3d& normal_camera, double distance_m,
                     const Eigen::Vector3d& velocity_body, const Eigen::Vector3d& rate_body,
                     double dt_s = 1e-4) {
  Field f;
  f.width = width;
  f.height = height;
  f.u.resize(width * height);
  f.v.resize(width * height);
  f.valid.assign(width * height, 1);
  const double focal = 0.5 * width / std::tan(0.5 * fov_deg * std::numbers::pi / 180);
  const double cx = 0.5 * (width - 1), cy = 0.5 * (height - 1);
  const Eigen::Matrix3d body_to_camera = kSensorToCamera * sensor_to_body.transpose();
  const Eigen::Vector3d velocity = body_to_camera * velocity_body;
  const Eigen::Vector3d rate = body_to_camera * rate_body;
  const auto camera_at = [&](const Eigen::Vector3d& point, double t) -> Eigen::Vector2d {
    // The camera at t: at velocity * t, turned by rate * t in its own axes.
    const double angle = rate.norm() * t;
    const Eigen::Matrix3d turn =
        angle != 0 ? Eigen::AngleAxisd(angle, rate.normalized()).toRotationMatrix()
                   : Eigen::Matrix3d::Identity();
    const Eigen::Vector3d seen = turn.transpose() * (point - velocity * t);
    return {cx + focal * seen.x() / seen.z(), cy + focal * seen.y() / seen.z()};
  };
  for (int y = 0; y < height; ++y) {
    for (int x = 0; x < width; ++x) {
      const Eigen::Vector3d ray((x - cx) / focal, (y - cy) / focal, 1.0);
      const double facing = ray.dot(normal_camera);
      const Eigen::Vector3d point = ray * (facing > 0 ? distance_m / facing : 1e6 * distance_m);
      const Eigen::Vector2d later = camera_at(point, 0.5 * dt_s);
      const Eigen::Vector2d earlier = camera_at(point, -0.5 * dt_s);
      f.u[y * width + x] = static_cast<float>((later.x() - earlier.x()) / dt_s);
      f.v[y * width + x] = static_cast<float>((later.y() - earlier.y()) / dt_s);
    }
  }
  f.view.focal_x_px = focal;
  f.view.focal_y_px = focal;
  f.view.sensor_to_body = RowMajor(sensor_to_body);
  f.view.plane_normal_camera = {normal_camera.x(), normal_camera.y(), normal_camera.z()};
  f.Bind();
  return f;
}

RigidMotionOptions PlainLeastSquares() {
  RigidMotionOptions o;
  o.robust_iterations = 0;
  return o;
}

// The model's own flow equals the projected field's (the derivation's signs
// and factors, with a tilted plane, a sky and both kinds of motion).
TEST(RigidMotionTest, TheModelFlowIsTheProjectedFlow) {
  const Eigen::Vector3d normal = Eigen::Vector3d(0.2, 0.6, 0.5).normalized();
  const Eigen::Vector3d velocity(0.3, -0.2, 0.4), rate(0.7, -0.4, 1.1);
  const double distance = 0.8;
  const Field f =
      ProjectedField(33, 25, 100, Eigen::Matrix3d::Identity(), normal, distance, velocity, rate);
  const std::array<double, 3> translation = {velocity.x() / distance, velocity.y() / distance,
                                             velocity.z() / distance};
  for (int y = 0; y < f.height; y += 4) {
    for (int x = 0; x < f.width; x += 4) {
      const auto model = RigidMotionFlow(f.view, x, y, {rate.x(), rate.y(), rate.z()}, translation);
      EXPECT_NEAR(model[0], f.u[y * f.width + x], 1e-3 * (1 + std::abs(model[0]))) << x << "," << y;
      EXPECT_NEAR(model[1], f.v[y * f.width + x], 1e-3 * (1 + std::abs(model[1]))) << x << "," << y;
    }
  }
}

// A wide camera over a tilted plane: the three rates and the translation come
// back from the field alone.
TEST(RigidMotionTest, AWideCameraRecoversRotationAndTranslation) {
  const Eigen::Vector3d normal = Eigen::Vector3d(0.0, 0.7, 0.7).normalized();
  const Eigen::Vector3d velocity(0.2, 0.1, -0.15), rate(0.3, -0.5, 0.8);
  const Field f =
      ProjectedField(64, 64, 110, Eigen::Matrix3d::Identity(), normal, 0.5, velocity, rate);
  const RigidMotionFit fit = FitRigidMotion(std::span(&f.view, 1), PlainLeastSquares());
  ASSERT_TRUE(fit.ok);
  for (int a = 0; a < 3; ++a) EXPECT_NEAR(fit.rate_radps[a], rate[a], 2e-3) << a;
  for (int a = 0; a < 3; ++a) {
    EXPECT_NEAR(fit.translation_over_depth_per_s[0][a], velocity[a] / 0.5, 2e-3) << a;
  }
  EXPECT_EQ(fit.pixels, 64 * 64);
}

// A planar body turns about its optical axis only: solving for that rate
// alone, the turn comes back while the body also slides across the scene.
TEST(RigidMotionTest, OneRateAloneIsSolvedWhenTheOthersAreHeld) {
  const Eigen::Vector3d normal(0, 0, 1);
  const Eigen::Vector3d velocity(0.3, -0.2, 0.0), rate(0.0, 0.0, -0.45);
  const Field f =
      ProjectedField(48, 48, 90, Eigen::Matrix3d::Identity(), normal, 1.0, velocity, rate);
  RigidMotionOptions o = PlainLeastSquares();
  o.solve_rate = {false, false, true};
  const RigidMotionFit fit = FitRigidMotion(std::span(&f.view, 1), o);
  ASSERT_TRUE(fit.ok);
  EXPECT_TRUE(std::isnan(fit.rate_radps[0]));
  EXPECT_TRUE(std::isnan(fit.rate_sigma_radps[1]));
  EXPECT_NEAR(fit.rate_radps[2], -0.45, 1e-3);
  EXPECT_NEAR(fit.translation_over_depth_per_s[0][0], 0.3, 1e-3);
  EXPECT_NEAR(fit.translation_over_depth_per_s[0][1], -0.2, 1e-3);
}

// With the rates known (a gyro's), none is solved: the turn's flow is taken
// off and the translation alone is fitted, exactly with the right rates and
// off by the turn's share with wrong ones.
TEST(RigidMotionTest, WithTheRatesKnownTheTranslationAloneIsFitted) {
  const Eigen::Vector3d normal = Eigen::Vector3d(0.0, 0.7, 0.7).normalized();
  const Eigen::Vector3d velocity(0.2, 0.1, -0.15), rate(0.3, -0.5, 0.8);
  const Field f =
      ProjectedField(48, 48, 60, Eigen::Matrix3d::Identity(), normal, 0.5, velocity, rate);
  RigidMotionOptions o = PlainLeastSquares();
  o.solve_rate = {false, false, false};
  o.known_rate_body_radps = {rate.x(), rate.y(), rate.z()};
  const RigidMotionFit fit = FitRigidMotion(std::span(&f.view, 1), o);
  ASSERT_TRUE(fit.ok);
  for (int a = 0; a < 3; ++a) {
    EXPECT_TRUE(std::isnan(fit.rate_radps[a]));
    EXPECT_NEAR(fit.translation_over_depth_per_s[0][a], velocity[a] / 0.5, 2e-3) << a;
    EXPECT_TRUE(std::isfinite(fit.translation_sigma_per_s[0][a]));
  }
  o.known_rate_body_radps = {0, 0, 0};
  const RigidMotionFit wrong = FitRigidMotion(std::span(&f.view, 1), o);
  ASSERT_TRUE(wrong.ok);
  // A pan about y_s (image right) reads as a slide along x_s: V_x / d moves by about w_y.
  EXPECT_GT(std::abs(wrong.translation_over_depth_per_s[0][0] - velocity.x() / 0.5), 0.2);
  o.known_rate_body_radps = {std::nan(""), 0, 0};
  EXPECT_FALSE(FitRigidMotion(std::span(&f.view, 1), o).ok);
}

/// Adds independent Gaussian noise of `sigma` px/s to u and v.
void AddNoise(Field* f, double sigma, std::mt19937_64* rng) {
  std::normal_distribution<double> noise(0.0, sigma);
  for (float& u : f->u) u += static_cast<float>(noise(*rng));
  for (float& v : f->v) v += static_cast<float>(noise(*rng));
}

// With independent pixel errors the reported sigma is the spread of the
// estimate over many noisy fields (within 10 %), and the residual RMS is the
// noise's own.
TEST(RigidMotionTest, TheUncertaintyIsTheSpreadOfRepeatedFits) {
  const Eigen::Vector3d normal(0, 0, 1), velocity(0.1, 0.0, 0.05), rate(0.2, 0.1, 0.6);
  const Field clean =
      ProjectedField(32, 32, 90, Eigen::Matrix3d::Identity(), normal, 1.0, velocity, rate);
  constexpr double kNoise = 3.0;
  constexpr int kTrials = 400;
  std::mt19937_64 rng(7);
  std::array<double, 3> sum{}, square_sum{}, sigma_sum{};
  double t_sum = 0, t_square_sum = 0, t_sigma_sum = 0;  // the translation along y_s
  for (int trial = 0; trial < kTrials; ++trial) {
    Field noisy = clean;
    AddNoise(&noisy, kNoise, &rng);
    noisy.Bind();
    const RigidMotionFit fit = FitRigidMotion(std::span(&noisy.view, 1), PlainLeastSquares());
    ASSERT_TRUE(fit.ok);
    EXPECT_NEAR(fit.residual_rms_px_per_s, kNoise, 0.1 * kNoise);
    t_sum += fit.translation_over_depth_per_s[0][1];
    t_square_sum += fit.translation_over_depth_per_s[0][1] * fit.translation_over_depth_per_s[0][1];
    t_sigma_sum += fit.translation_sigma_per_s[0][1];
    for (int a = 0; a < 3; ++a) {
      sum[a] += fit.rate_radps[a];
      square_sum[a] += fit.rate_radps[a] * fit.rate_radps[a];
      sigma_sum[a] += fit.rate_sigma_radps[a];
    }
  }
  for (int a = 0; a < 3; ++a) {
    const double mean = sum[a] / kTrials;
    const double spread = std::sqrt(square_sum[a] / kTrials - mean * mean);
    const double reported = sigma_sum[a] / kTrials;
    EXPECT_NEAR(mean, rate[a], 4 * spread / std::sqrt(double(kTrials))) << a;
    EXPECT_NEAR(reported, spread, 0.1 * spread) << a;
  }
  const double t_mean = t_sum / kTrials;
  const double t_spread = std::sqrt(t_square_sum / kTrials - t_mean * t_mean);
  EXPECT_NEAR(t_sigma_sum / kTrials, t_spread, 0.1 * t_spread);
}

// The Huber passes take the weight off pixels the model does not explain: a
// block of wrong flow (an occlusion edge) moves the plain fit and not the robust one.
TEST(RigidMotionTest, RobustPassesIgnoreABlockOfWrongFlow) {
  const Eigen::Vector3d normal(0, 0, 1), velocity(0.0, 0.0, 0.0), rate(0.0, 0.0, 0.5);
  Field f = ProjectedField(48, 48, 90, Eigen::Matrix3d::Identity(), normal, 1.0, velocity, rate);
  for (int y = 0; y < 12; ++y) {
    for (int x = 36; x < 48; ++x) f.u[y * 48 + x] += 40.0f;
  }
  f.Bind();
  const RigidMotionFit plain = FitRigidMotion(std::span(&f.view, 1), PlainLeastSquares());
  const RigidMotionFit robust = FitRigidMotion(std::span(&f.view, 1), RigidMotionOptions{});
  ASSERT_TRUE(plain.ok && robust.ok);
  EXPECT_GT(std::abs(plain.rate_radps[2] - 0.5), 0.05);
  EXPECT_LT(std::abs(robust.rate_radps[2] - 0.5), 0.01);
}

// One narrow camera confuses a pan or tilt with a slide across the scene (the
// flow of w_v and of V_u / Z differ only in the small x^2 term), while the
// turn about its optical axis (the curl) stands apart. Every camera on the
// body sees the same rates, each with its own translation: the rate about
// each camera's optical axis is pinned by that camera, so three cameras
// looking along x_b, y_b and z_b pin all three.
TEST(RigidMotionTest, SeveralSensorsSeparateRotationFromTranslation) {
  const Eigen::Vector3d velocity_body(0.25, -0.15, 0.1), rate_body(0.3, -0.4, 0.2);
  // A: the body's own camera (along z_b). B: turned 90 deg about x_s, looking
  // along -y_b. C: turned -90 deg about y_s, looking along -x_b.
  const Eigen::Matrix3d a = Eigen::Matrix3d::Identity();
  const Eigen::Matrix3d b =
      Eigen::AngleAxisd(std::numbers::pi / 2, Eigen::Vector3d::UnitX()).toRotationMatrix();
  const Eigen::Matrix3d c =
      Eigen::AngleAxisd(-std::numbers::pi / 2, Eigen::Vector3d::UnitY()).toRotationMatrix();
  const Eigen::Vector3d facing(0, 0, 1);
  std::mt19937_64 rng(3);
  std::vector<Field> fields;
  fields.push_back(ProjectedField(32, 32, 40, a, facing, 0.6, velocity_body, rate_body));
  fields.push_back(ProjectedField(32, 32, 40, b, facing, 0.9, velocity_body, rate_body));
  fields.push_back(ProjectedField(32, 32, 40, c, facing, 1.2, velocity_body, rate_body));
  std::vector<RigidFlowView> views;
  for (Field& f : fields) {
    AddNoise(&f, 2.0, &rng);
    f.Bind();
    views.push_back(f.view);
  }
  const RigidMotionFit one = FitRigidMotion(std::span(views).first(1), PlainLeastSquares());
  const RigidMotionFit two = FitRigidMotion(std::span(views).first(2), PlainLeastSquares());
  const RigidMotionFit three = FitRigidMotion(views, PlainLeastSquares());
  ASSERT_TRUE(one.ok && two.ok && three.ok);
  for (int k = 0; k < 3; ++k) {
    std::printf("about %c_b: one %.4f +- %.4f, two %.4f +- %.4f, three %.4f +- %.4f (truth %.2f)\n",
                "xyz"[k], one.rate_radps[k], one.rate_sigma_radps[k], two.rate_radps[k],
                two.rate_sigma_radps[k], three.rate_radps[k], three.rate_sigma_radps[k],
                rate_body[k]);
  }
  // One camera: the curl about z_b is several times better known than the pan and tilt.
  EXPECT_GT(one.rate_sigma_radps[0], 4 * one.rate_sigma_radps[2]);
  EXPECT_GT(one.rate_sigma_radps[1], 4 * one.rate_sigma_radps[2]);
  // B pins the rate about y_b, C the one about x_b.
  EXPECT_LT(two.rate_sigma_radps[1], one.rate_sigma_radps[1] / 3);
  EXPECT_LT(three.rate_sigma_radps[0], two.rate_sigma_radps[0] / 3);
  for (int k = 0; k < 3; ++k) {
    EXPECT_NEAR(three.rate_radps[k], rate_body[k], 4 * three.rate_sigma_radps[k]) << k;
    EXPECT_LT(three.rate_sigma_radps[k], 0.006) << k;
  }
  // Each sensor's translation in its own axes: R^T v / d.
  const std::array<Eigen::Matrix3d, 3> mounts = {a, b, c};
  const std::array<double, 3> distances = {0.6, 0.9, 1.2};
  for (int i = 0; i < 3; ++i) {
    const Eigen::Vector3d expected = mounts[i].transpose() * velocity_body / distances[i];
    for (int k = 0; k < 3; ++k) {
      EXPECT_NEAR(three.translation_over_depth_per_s[i][k], expected[k], 0.03) << i << "," << k;
    }
  }
}

TEST(RigidMotionTest, TooFewPixelsOrAWrongSizeIsRefused) {
  Field f = ProjectedField(16, 16, 90, Eigen::Matrix3d::Identity(), {0, 0, 1}, 1.0, {0, 0, 0},
                           {0, 0, 0.3});
  std::fill(f.valid.begin(), f.valid.end(), 0);
  f.valid[5] = 1;
  f.Bind();
  const RigidMotionFit fit = FitRigidMotion(std::span(&f.view, 1), RigidMotionOptions{});
  EXPECT_FALSE(fit.ok);
  EXPECT_TRUE(std::isnan(fit.rate_radps[2]));
  f.u.pop_back();
  f.Bind();
  EXPECT_THROW((void)FitRigidMotion(std::span(&f.view, 1), RigidMotionOptions{}),
               std::invalid_argument);
}

}  // namespace
}  // namespace beeloop::flow
