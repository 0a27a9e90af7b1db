#include "beeloop/control/lqr.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <random>
#include <stdexcept>

#include "beeloop/control/hover_controller.hpp"
#include "beeloop/control/linearization.hpp"

namespace beeloop::control {
namespace {

using ::testing::HasSubstr;
using ::testing::ThrowsMessage;

double IndependentResidual(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B,
                           const Eigen::MatrixXd& Q, const Eigen::MatrixXd& R,
                           const Eigen::MatrixXd& P) {
  const Eigen::MatrixXd res =
      A.transpose() * P + P * A - P * B * R.inverse() * B.transpose() * P + Q;
  return res.norm() / (A.transpose() * P).norm();
}

TEST(LqrTest, ScalarClosedForm) {
  for (double a : {-2.0, 0.0, 1.5}) {
    const double b = 0.7, q = 3.0, r = 0.2;
    // 2 a p - p^2 b^2 / r + q = 0, positive root.
    const double p = (a * r + std::sqrt(a * a * r * r + b * b * q * r)) / (b * b);
    const LqrSolution s =
        SolveLqr(Eigen::MatrixXd::Constant(1, 1, a), Eigen::MatrixXd::Constant(1, 1, b),
                 Eigen::MatrixXd::Constant(1, 1, q), Eigen::MatrixXd::Constant(1, 1, r));
    EXPECT_NEAR(s.P(0, 0), p, 1e-10 * p);
    EXPECT_NEAR(s.K(0, 0), b * p / r, 1e-10 * b * p / r);
  }
}

TEST(LqrTest, DoubleIntegratorClosedForm) {
  Eigen::MatrixXd A(2, 2);
  A << 0, 1, 0, 0;
  Eigen::MatrixXd B(2, 1);
  B << 0, 1;
  const LqrSolution s =
      SolveLqr(A, B, Eigen::MatrixXd::Identity(2, 2), Eigen::MatrixXd::Identity(1, 1));
  // P = [[sqrt 3, 1], [1, sqrt 3]], K = [1, sqrt 3].
  EXPECT_NEAR(s.P(0, 0), std::sqrt(3.0), 1e-10);
  EXPECT_NEAR(s.P(0, 1), 1.0, 1e-10);
  EXPECT_NEAR(s.P(1, 1), std::sqrt(3.0), 1e-10);
  EXPECT_NEAR(s.K(0, 0), 1.0, 1e-10);
  EXPECT_NEAR(s.K(0, 1), std::sqrt(3.0), 1e-10);
}

TEST(LqrTest, RandomSystemsHaveSmallResidualAndStableLoop) {
  std::mt19937_64 rng(99);
  std::normal_distribution<double> normal(0.0, 1.0);
  for (int n = 1; n <= 7; ++n) {
    for (int m = 1; m <= std::min(n, 3); ++m) {
      Eigen::MatrixXd A(n, n), B(n, m), L(n, n), M(m, m);
      for (auto& x : A.reshaped()) x = normal(rng);
      for (auto& x : B.reshaped()) x = normal(rng);
      for (auto& x : L.reshaped()) x = normal(rng);
      for (auto& x : M.reshaped()) x = normal(rng);
      const Eigen::MatrixXd Q = L * L.transpose() + 0.1 * Eigen::MatrixXd::Identity(n, n);
      const Eigen::MatrixXd R = M * M.transpose() + 0.5 * Eigen::MatrixXd::Identity(m, m);
      const LqrSolution s = SolveLqr(A, B, Q, R);
      SCOPED_TRACE(testing::Message() << "n=" << n << " m=" << m);
      EXPECT_LT(IndependentResidual(A, B, Q, R, s.P), 1e-9);
      EXPECT_LT(s.closed_loop_poles.real().maxCoeff(), 0.0);
      EXPECT_LT((s.P - s.P.transpose()).norm(), 1e-12 * s.P.norm());
      EXPECT_GT(Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(s.P).eigenvalues().minCoeff(), 0.0);
    }
  }
}

TEST(LqrTest, BeeHoverModelWithDefaultWeights) {
  const physics::BodyParameters p;
  const LinearModel model = LinearizeHoverAnalytic(p);
  const LqrSolution s =
      SolveLqr(model.A, model.B, DefaultLqrStateWeight(), DefaultLqrInputWeight(p));
  EXPECT_LT(s.relative_residual, 1e-10);
  EXPECT_LT(
      IndependentResidual(model.A, model.B, DefaultLqrStateWeight(), DefaultLqrInputWeight(p), s.P),
      1e-8);
  EXPECT_LT(s.closed_loop_poles.real().maxCoeff(), 0.0);
}

TEST(LqrTest, LyapunovSolution) {
  Eigen::MatrixXd A(3, 3);
  A << -1, 2, 0, 0, -3, 1, 0.5, 0, -2;
  const Eigen::MatrixXd C = Eigen::MatrixXd::Identity(3, 3);
  const Eigen::MatrixXd X = SolveContinuousLyapunov(A, C);
  EXPECT_LT((A.transpose() * X + X * A + C).norm(), 1e-12);
}

TEST(LqrTest, Errors) {
  Eigen::MatrixXd A(2, 2);
  A << 1, 0, 0, -1;
  Eigen::MatrixXd B(2, 1);
  B << 0, 1;  // the unstable mode +1 is not actuated: not stabilisable
  const Eigen::MatrixXd Q = Eigen::MatrixXd::Identity(2, 2);
  const Eigen::MatrixXd R = Eigen::MatrixXd::Identity(1, 1);
  EXPECT_THROW((void)SolveLqr(A, B, Q, R), LqrError);
  EXPECT_THAT([&] { (void)SolveLqr(A, B, Q, -R); },
              ThrowsMessage<std::invalid_argument>(HasSubstr("R positive definite")));
  EXPECT_THAT([&] { (void)SolveLqr(A, B, -Q, R); },
              ThrowsMessage<std::invalid_argument>(HasSubstr("Q positive semidefinite")));
  EXPECT_THAT([&] { (void)SolveLqr(A, B, Eigen::MatrixXd::Identity(3, 3), R); },
              ThrowsMessage<std::invalid_argument>(HasSubstr("expected Q 2x2, found 3x3")));
  Eigen::MatrixXd asymmetric = Q;
  asymmetric(0, 1) = 0.5;
  EXPECT_THAT([&] { (void)SolveLqr(A, B, asymmetric, R); },
              ThrowsMessage<std::invalid_argument>(HasSubstr("symmetric Q")));
}

}  // namespace
}  // namespace beeloop::control
