#include "beeloop/control/pole_placement.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <Eigen/Eigenvalues>
#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <complex>
#include <limits>
#include <random>
#include <stdexcept>
#include <vector>

namespace beeloop::control {
namespace {

using ::testing::AllOf;
using ::testing::HasSubstr;
using ::testing::ThrowsMessage;
using C = std::complex<double>;

// Independent of MatchPoles: every requested pole has an eigenvalue of A - B K within
// `tolerance` relative, and every eigenvalue has a requested pole within it.
void ExpectSpectrum(const Eigen::MatrixXd& A_cl, const Eigen::VectorXcd& poles, double tolerance) {
  const Eigen::VectorXcd eig = Eigen::EigenSolver<Eigen::MatrixXd>(A_cl, false).eigenvalues();
  const auto nearest = [](C z, const Eigen::VectorXcd& set) {
    double best = 1e300;
    for (C w : set) best = std::min(best, std::abs(z - w));
    return best;
  };
  for (C p : poles) EXPECT_LT(nearest(p, eig) / std::abs(p), tolerance) << "requested " << p;
  for (C e : eig) EXPECT_LT(nearest(e, poles) / std::abs(e), tolerance) << "achieved " << e;
}

// 2-norm condition number of the eigenvector matrix of A_cl, columns of unit length (as
// EigenSolver returns them): computed here, not taken from PlacePoles, so that the error bound
// below does not rest on a figure from the code under test.
double EigenvectorCondition(const Eigen::MatrixXd& A_cl) {
  const Eigen::MatrixXcd X = Eigen::EigenSolver<Eigen::MatrixXd>(A_cl).eigenvectors();
  const Eigen::VectorXd sigma = Eigen::JacobiSVD<Eigen::MatrixXcd>(X).singularValues();
  return sigma(0) / sigma(sigma.size() - 1);
}

// Poles at least 0.3 apart: with one input the eigenvectors are fixed by the poles, and
// clustered poles make eig(A - B K) intrinsically sensitive (condition ~1e11 seen for a cluster
// 0.01 wide at n = 8), which no algorithm can beat in double precision.
Eigen::VectorXcd RandomPoles(int n, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> re(-6.0, -0.5);
  std::uniform_real_distribution<double> im(0.5, 4.0);
  std::bernoulli_distribution pair(0.5);
  Eigen::VectorXcd poles(n);
  int k = 0;
  const auto far_enough = [&](C p) {
    for (int i = 0; i < k; ++i) {
      if (std::abs(poles(i) - p) < 0.3) return false;
    }
    return true;
  };
  while (k < n) {
    if (k + 1 < n && pair(rng)) {
      const C p(re(rng), im(rng));
      if (!far_enough(p)) continue;
      poles(k++) = p;
      poles(k++) = std::conj(p);
    } else {
      const C p(re(rng), 0.0);
      if (!far_enough(p)) continue;
      poles(k++) = p;
    }
  }
  return poles;
}

TEST(PolePlacementTest, PlacesPolesOnRandomControllableSystems) {
  std::mt19937_64 rng(20240613);
  std::normal_distribution<double> normal(0.0, 1.0);
  int systems = 0;
  for (int n = 2; n <= 8; ++n) {
    for (int m = 1; m <= std::min(3, n); ++m) {
      for (int trial = 0; trial < 12; ++trial) {
        Eigen::MatrixXd A(n, n);
        Eigen::MatrixXd B(n, m);
        for (auto& a : A.reshaped()) a = normal(rng);
        for (auto& b : B.reshaped()) b = normal(rng);
        const Eigen::VectorXcd poles = RandomPoles(n, rng);
        SCOPED_TRACE(testing::Message() << "n=" << n << " m=" << m << " trial=" << trial);
        // The library refuses results worse than 1e-4; single-input systems are checked against
        // their own conditioning below instead.
        PolePlacementOptions options;
        options.accuracy_tolerance = m == 1 ? 1e-2 : 1e-6;
        const PolePlacement result = PlacePoles(A, B, poles, options);
        ASSERT_EQ(result.K.rows(), m);
        ASSERT_EQ(result.K.cols(), n);
        // Bauer-Fike: rounding A - B K (about n eps ||A - B K||) moves a pole by up to
        // cond(X) times that. With m >= 2 KNV keeps cond(X) small and 1e-6 holds outright;
        // with m = 1 the eigenvectors are fixed by the poles and cond(X) can reach 1e8
        // (scipy.signal.place_poles gives the same error on those systems).
        const Eigen::MatrixXd A_cl = A - B * result.K;
        const double condition = EigenvectorCondition(A_cl);
        const double rounding_bound =
            10.0 * n * std::numeric_limits<double>::epsilon() * condition * A_cl.norm() / 0.5;
        const double tolerance = m == 1 ? std::max(1e-6, rounding_bound) : 1e-6;
        if (m >= 2) {
          EXPECT_LT(condition, 1e6);
        }
        // The figure PlacePoles reports is the same one, up to the accuracy of the eigenvectors
        // (seen within 2e-4 relative at cond 6e7).
        EXPECT_NEAR(result.eigenvector_condition, condition, 1e-2 * condition);
        ExpectSpectrum(A_cl, poles, tolerance);
        EXPECT_LT(result.max_error, tolerance);
        ++systems;
      }
    }
  }
  EXPECT_EQ(systems, 12 * (2 + 3 * 6));  // n = 2: m = 1, 2; n = 3..8: m = 1..3
}

// Ackermann's formula K = e_n^T C^-1 phi(A), phi the desired characteristic polynomial: the
// single-input answer is unique, so KNV must reproduce it.
TEST(PolePlacementTest, SingleInputMatchesAckermann) {
  Eigen::MatrixXd A(3, 3);
  A << 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 2.0, -1.0, 0.5;
  Eigen::MatrixXd B(3, 1);
  B << 0.3, -1.0, 2.0;
  Eigen::VectorXcd poles(3);
  poles << C(-1.0, 0.0), C(-2.0, 1.5), C(-2.0, -1.5);
  // phi(s) = (s + 1)(s^2 + 4 s + 6.25) = s^3 + 5 s^2 + 10.25 s + 6.25.
  const Eigen::MatrixXd I = Eigen::MatrixXd::Identity(3, 3);
  const Eigen::MatrixXd phi = A * A * A + 5.0 * A * A + 10.25 * A + 6.25 * I;
  Eigen::MatrixXd ctrb(3, 3);
  ctrb << B, A * B, A * A * B;
  const Eigen::RowVector3d e3(0.0, 0.0, 1.0);
  const Eigen::MatrixXd K_ackermann = e3 * ctrb.inverse() * phi;
  const PolePlacement result = PlacePoles(A, B, poles);
  EXPECT_LT((result.K - K_ackermann).norm(), 1e-9 * K_ackermann.norm());
}

TEST(PolePlacementTest, RepeatedPolesUpToRankOfB) {
  Eigen::MatrixXd A(4, 4);
  A << 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, -1, 2, 0.5, -0.3;
  Eigen::MatrixXd B(4, 2);
  B << 0, 0, 1, 0, 0, 0, 0, 1;
  Eigen::VectorXcd poles(4);
  poles << C(-2, 0), C(-2, 0), C(-3, 1), C(-3, -1);
  const PolePlacement result = PlacePoles(A, B, poles);
  ExpectSpectrum(A - B * result.K, poles, 1e-6);

  Eigen::VectorXcd too_many(4);
  too_many << C(-2, 0), C(-2, 0), C(-2, 0), C(-1, 0);
  EXPECT_THAT([&] { (void)PlacePoles(A, B, too_many); },
              ThrowsMessage<PolePlacementError>(
                  AllOf(HasSubstr("pole -2 is requested 3 times"), HasSubstr("rank(B) = 2"))));
}

TEST(PolePlacementTest, RankDeficientBIsReduced) {
  Eigen::MatrixXd A(3, 3);
  A << 0, 1, 0, 0, 0, 1, 1, 1, 1;
  Eigen::MatrixXd B(3, 2);
  B << 0, 0, 0, 0, 1, 2;  // rank 1: the second input duplicates the first
  Eigen::VectorXcd poles(3);
  poles << C(-1, 0), C(-2, 0), C(-3, 0);
  const PolePlacement result = PlacePoles(A, B, poles);
  ExpectSpectrum(A - B * result.K, poles, 1e-6);
  Eigen::VectorXcd repeated(3);
  repeated << C(-1, 0), C(-1, 0), C(-3, 0);
  EXPECT_THAT([&] { (void)PlacePoles(A, B, repeated); },
              ThrowsMessage<PolePlacementError>(HasSubstr("rank(B) = 1")));
}

TEST(PolePlacementTest, RejectsUncontrollableSystem) {
  Eigen::MatrixXd A = Eigen::Vector3d(-1.0, -2.0, -3.0).asDiagonal();
  Eigen::MatrixXd B(3, 1);
  B << 1.0, 1.0, 0.0;  // the third mode is not reached
  Eigen::VectorXcd poles(3);
  poles << C(-4, 0), C(-5, 0), C(-6, 0);
  EXPECT_EQ(ControllabilityRank(A, B), 2);
  EXPECT_THAT([&] { (void)PlacePoles(A, B, poles); },
              ThrowsMessage<PolePlacementError>(
                  AllOf(HasSubstr("not controllable"), HasSubstr("dimension 2 < n = 3"))));
}

TEST(PolePlacementTest, ControllabilityRankOfKnownSystems) {
  Eigen::MatrixXd A(4, 4);
  A << 0, 1, 0, 0, 0, 0, 0, 0, 0, 0, 0, 1, 0, 0, 0, 0;  // two double integrators
  Eigen::MatrixXd B1(4, 1);
  B1 << 0, 1, 0, 0;
  EXPECT_EQ(ControllabilityRank(A, B1), 2);
  Eigen::MatrixXd B2(4, 2);
  B2 << 0, 0, 1, 0, 0, 0, 0, 1e9;  // wildly different input scales are fine
  EXPECT_EQ(ControllabilityRank(A, B2), 4);
}

TEST(PolePlacementTest, RejectsComplexPolesWithoutConjugates) {
  const Eigen::MatrixXd A = Eigen::MatrixXd::Zero(2, 2);
  const Eigen::MatrixXd B = Eigen::MatrixXd::Identity(2, 2);
  Eigen::VectorXcd poles(2);
  poles << C(-1, 1), C(-1, 2);
  EXPECT_THAT([&] { (void)PlacePoles(A, B, poles); },
              ThrowsMessage<PolePlacementError>(HasSubstr("has no conjugate partner")));
  poles << C(-1, 0), C(-1, -2);
  EXPECT_THAT([&] { (void)PlacePoles(A, B, poles); },
              ThrowsMessage<PolePlacementError>(HasSubstr("-1 - 2i has no conjugate partner")));
}

TEST(PolePlacementTest, RejectsBadShapes) {
  const Eigen::MatrixXd A = Eigen::MatrixXd::Zero(2, 2);
  Eigen::VectorXcd poles(2);
  poles << C(-1, 0), C(-2, 0);
  EXPECT_THAT(
      [&] { (void)PlacePoles(Eigen::MatrixXd::Zero(2, 3), Eigen::MatrixXd::Ones(2, 1), poles); },
      ThrowsMessage<std::invalid_argument>(HasSubstr("square A, found 2x3")));
  EXPECT_THAT([&] { (void)PlacePoles(A, Eigen::MatrixXd::Ones(3, 1), poles); },
              ThrowsMessage<std::invalid_argument>(HasSubstr("B with 2 rows")));
  EXPECT_THAT([&] { (void)PlacePoles(A, Eigen::MatrixXd::Identity(2, 2), Eigen::VectorXcd(3)); },
              ThrowsMessage<std::invalid_argument>(HasSubstr("expected 2 poles")));
  EXPECT_THAT([&] { (void)PlacePoles(A, Eigen::MatrixXd::Zero(2, 1), poles); },
              ThrowsMessage<PolePlacementError>(HasSubstr("B is zero")));
}

TEST(PolePlacementTest, FullRankBAndComplexPoles) {
  // m = n: every direction is actuated; the closed loop must still be real.
  std::mt19937_64 rng(7);
  std::normal_distribution<double> normal(0.0, 1.0);
  Eigen::MatrixXd A(3, 3);
  Eigen::MatrixXd B(3, 3);
  for (auto& a : A.reshaped()) a = normal(rng);
  for (auto& b : B.reshaped()) b = normal(rng);
  Eigen::VectorXcd poles(3);
  poles << C(-1, 2), C(-1, -2), C(-0.5, 0);
  const PolePlacement result = PlacePoles(A, B, poles);
  ExpectSpectrum(A - B * result.K, poles, 1e-8);
}

TEST(PolePlacementTest, MatchPolesPairsNearest) {
  Eigen::VectorXcd requested(3);
  requested << C(-1, 0), C(-2, 1), C(-2, -1);
  Eigen::VectorXcd achieved(3);
  achieved << C(-2, -1.01), C(-0.99, 0), C(-2, 0.99);
  const Eigen::VectorXcd matched = MatchPoles(achieved, requested);
  EXPECT_EQ(matched(0), C(-0.99, 0));
  EXPECT_EQ(matched(1), C(-2, 0.99));
  EXPECT_EQ(matched(2), C(-2, -1.01));
}

}  // namespace
}  // namespace beeloop::control
