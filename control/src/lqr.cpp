#include "beeloop/control/lqr.hpp"

#include <Eigen/Dense>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <sstream>

namespace beeloop::control {
namespace {

void CheckInputs(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B, const Eigen::MatrixXd& Q,
                 const Eigen::MatrixXd& R) {
  const Eigen::Index n = A.rows();
  const Eigen::Index m = B.cols();
  std::ostringstream message;
  if (n == 0 || A.cols() != n) {
    message << "SolveLqr: expected a non-empty square A, found " << A.rows() << "x" << A.cols();
  } else if (B.rows() != n || m == 0) {
    message << "SolveLqr: expected B " << n << "xm with m >= 1, found " << B.rows() << "x"
            << B.cols();
  } else if (Q.rows() != n || Q.cols() != n) {
    message << "SolveLqr: expected Q " << n << "x" << n << ", found " << Q.rows() << "x"
            << Q.cols();
  } else if (R.rows() != m || R.cols() != m) {
    message << "SolveLqr: expected R " << m << "x" << m << ", found " << R.rows() << "x"
            << R.cols();
  } else if (!A.allFinite() || !B.allFinite() || !Q.allFinite() || !R.allFinite()) {
    message << "SolveLqr: A, B, Q and R must be finite";
  } else if (!Q.isApprox(Q.transpose(), 1e-12) && !(Q - Q.transpose()).isZero(1e-300)) {
    message << "SolveLqr: expected a symmetric Q";
  } else if (!R.isApprox(R.transpose(), 1e-12) && !(R - R.transpose()).isZero(1e-300)) {
    message << "SolveLqr: expected a symmetric R";
  } else {
    const Eigen::VectorXd q_eig = Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(Q).eigenvalues();
    const Eigen::VectorXd r_eig = Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(R).eigenvalues();
    if (r_eig.minCoeff() <= 0.0) {
      message << "SolveLqr: expected R positive definite, found smallest eigenvalue "
              << r_eig.minCoeff();
    } else if (q_eig.minCoeff() < -1e-12 * std::max(1.0, q_eig.cwiseAbs().maxCoeff())) {
      message << "SolveLqr: expected Q positive semidefinite, found eigenvalue "
              << q_eig.minCoeff();
    } else {
      return;
    }
  }
  throw std::invalid_argument(message.str());
}

double RelativeResidual(const Eigen::MatrixXd& A, const Eigen::MatrixXd& G,
                        const Eigen::MatrixXd& Q, const Eigen::MatrixXd& P) {
  const Eigen::MatrixXd ATP = A.transpose() * P;
  const Eigen::MatrixXd PGP = P * G * P;
  const double scale = std::max({Q.norm(), ATP.norm(), PGP.norm(), 1e-300});
  return (ATP + ATP.transpose() - PGP + Q).norm() / scale;
}

}  // namespace

Eigen::MatrixXd SolveContinuousLyapunov(const Eigen::MatrixXd& A, const Eigen::MatrixXd& C) {
  const Eigen::Index n = A.rows();
  if (A.cols() != n || C.rows() != n || C.cols() != n) {
    throw std::invalid_argument("SolveContinuousLyapunov: expected square A and C of equal size");
  }
  // vec(A^T X + X A) = (I kron A^T + A^T kron I) vec(X), column-major vec.
  const Eigen::MatrixXd I = Eigen::MatrixXd::Identity(n, n);
  Eigen::MatrixXd L = Eigen::MatrixXd::Zero(n * n, n * n);
  for (Eigen::Index i = 0; i < n; ++i) {
    for (Eigen::Index j = 0; j < n; ++j) {
      L.block(i * n, j * n, n, n) += I(i, j) * A.transpose();
      L.block(i * n, j * n, n, n) += A(j, i) * I;
    }
  }
  const Eigen::VectorXd rhs = -Eigen::Map<const Eigen::VectorXd>(C.data(), n * n);
  const Eigen::VectorXd x = L.fullPivLu().solve(rhs);
  Eigen::MatrixXd X = Eigen::Map<const Eigen::MatrixXd>(x.data(), n, n);
  return 0.5 * (X + X.transpose());
}

LqrSolution SolveLqr(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B, const Eigen::MatrixXd& Q,
                     const Eigen::MatrixXd& R, double residual_tolerance) {
  CheckInputs(A, B, Q, R);
  const Eigen::Index n = A.rows();
  const Eigen::LLT<Eigen::MatrixXd> r_llt(R);
  const Eigen::MatrixXd R_inv_BT = r_llt.solve(B.transpose());
  const Eigen::MatrixXd G = B * R_inv_BT;

  Eigen::MatrixXd H(2 * n, 2 * n);
  H << A, -G, -Q, -A.transpose();
  // Newton iteration for sign(H) with determinant scaling (Byers 1987), which converges
  // quadratically when H has no eigenvalues on the imaginary axis.
  Eigen::MatrixXd W = H;
  bool converged = false;
  for (int iteration = 0; iteration < 100 && !converged; ++iteration) {
    const Eigen::PartialPivLU<Eigen::MatrixXd> lu(W);
    const Eigen::MatrixXd W_inv = lu.inverse();
    double log_abs_det = 0.0;
    for (Eigen::Index k = 0; k < W.rows(); ++k)
      log_abs_det += std::log(std::abs(lu.matrixLU()(k, k)));
    double c = std::exp(-log_abs_det / static_cast<double>(W.rows()));
    if (!std::isfinite(c) || c <= 0.0) c = 1.0;
    const Eigen::MatrixXd next = 0.5 * (c * W + W_inv / c);
    if (!next.allFinite()) break;
    converged = (next - W).norm() <= 1e-13 * next.norm();
    W = next;
  }
  if (!W.allFinite()) {
    throw LqrError(
        "SolveLqr: the Hamiltonian has eigenvalues on (or too near) the imaginary "
        "axis; (A, B) must be stabilisable and (Q, A) detectable");
  }
  // [W12; W22 + I] P = -[W11 + I; W21] (least squares, overdetermined 2n x n).
  Eigen::MatrixXd lhs(2 * n, n);
  Eigen::MatrixXd rhs(2 * n, n);
  const Eigen::MatrixXd I = Eigen::MatrixXd::Identity(n, n);
  lhs << W.topRightCorner(n, n), W.bottomRightCorner(n, n) + I;
  rhs << -(W.topLeftCorner(n, n) + I), -W.bottomLeftCorner(n, n);
  Eigen::MatrixXd P = lhs.colPivHouseholderQr().solve(rhs);
  P = 0.5 * (P + P.transpose());

  // Newton-Kleinman polish: (A - G P)^T P+ + P+ (A - G P) + Q + P G P = 0.
  for (int step = 0; step < 3 && P.allFinite(); ++step) {
    const Eigen::MatrixXd A_cl = A - G * P;
    const Eigen::MatrixXd candidate = SolveContinuousLyapunov(A_cl, Q + P * G * P);
    if (!candidate.allFinite() ||
        RelativeResidual(A, G, Q, candidate) >= RelativeResidual(A, G, Q, P)) {
      break;
    }
    P = candidate;
  }

  LqrSolution solution;
  solution.P = P;
  solution.K = R_inv_BT * P;
  solution.relative_residual = P.allFinite() ? RelativeResidual(A, G, Q, P) : INFINITY;
  solution.closed_loop_poles =
      Eigen::EigenSolver<Eigen::MatrixXd>(A - B * solution.K, false).eigenvalues();
  const double max_real = solution.closed_loop_poles.real().maxCoeff();
  if (!(solution.relative_residual <= residual_tolerance)) {
    std::ostringstream message;
    message << "SolveLqr: Riccati residual " << solution.relative_residual << " exceeds tolerance "
            << residual_tolerance << "; (A, B) must be stabilisable and (Q, A) detectable";
    throw LqrError(message.str());
  }
  if (!(max_real < 0.0)) {
    std::ostringstream message;
    message << "SolveLqr: the solution does not stabilise the system (closed-loop pole with real "
            << "part " << max_real << " >= 0); (A, B) must be stabilisable and (Q, A) detectable";
    throw LqrError(message.str());
  }
  return solution;
}

}  // namespace beeloop::control
