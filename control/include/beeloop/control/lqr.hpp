#pragma once

#include <Eigen/Core>
#include <stdexcept>

namespace beeloop::control {

/// The Riccati equation has no stabilising solution (unstabilisable / undetectable system) or
/// the solver did not reach the required accuracy.
class LqrError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Result of SolveLqr for xdot = A x + B u, cost integral of x^T Q x + u^T R u.
struct LqrSolution {
  Eigen::MatrixXd K;                   ///< m x n gain, u = -K x, K = R^-1 B^T P
  Eigen::MatrixXd P;                   ///< n x n stabilising CARE solution, symmetric
  Eigen::VectorXcd closed_loop_poles;  ///< eig(A - B K)
  /// ||A^T P + P A - P B R^-1 B^T P + Q||_F / max(||Q||_F, ||A^T P||_F, ||P B R^-1 B^T P||_F).
  double relative_residual = 0.0;
};

/// Solves the continuous algebraic Riccati equation A^T P + P A - P B R^-1 B^T P + Q = 0 by the
/// matrix sign function of the Hamiltonian [[A, -B R^-1 B^T], [-Q, -A^T]] (its stable invariant
/// subspace gives P), then polishes P with Newton-Kleinman steps (each a Lyapunov solve).
/// Throws std::invalid_argument for wrong shapes, non-symmetric Q / R, Q not positive
/// semidefinite or R not positive definite; LqrError if no stabilising solution is found or
/// the relative residual exceeds `residual_tolerance`.
[[nodiscard]] LqrSolution SolveLqr(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B,
                                   const Eigen::MatrixXd& Q, const Eigen::MatrixXd& R,
                                   double residual_tolerance = 1e-8);

/// Solves A^T X + X A + C = 0 (C symmetric) through the Kronecker form; for small n (<= ~30).
[[nodiscard]] Eigen::MatrixXd SolveContinuousLyapunov(const Eigen::MatrixXd& A,
                                                      const Eigen::MatrixXd& C);

}  // namespace beeloop::control
