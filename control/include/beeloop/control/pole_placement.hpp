#pragma once

#include <Eigen/Core>
#include <stdexcept>

namespace beeloop::control {

/// The requested poles cannot be placed: uncontrollable system, a pole repeated more often than
/// rank(B), complex poles without their conjugates, or an inaccurate result.
class PolePlacementError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Knobs of PlacePoles; the defaults suit systems up to a few tens of states.
struct PolePlacementOptions {
  /// Maximum number of sweeps of the eigenvector update over all poles.
  int max_sweeps = 100;
  /// Stop when the condition number of the eigenvector matrix changes by less than this
  /// fraction over one sweep.
  double convergence_tolerance = 1e-8;
  /// Relative tolerance for ranks (B, controllability) and for telling poles apart.
  double rank_tolerance = 1e-10;
  /// Throw PolePlacementError when the achieved poles differ from the requested ones by more
  /// than this (relative error, see PolePlacement::max_error).
  double accuracy_tolerance = 1e-4;
};

/// Result of PlacePoles: A - B K has the requested spectrum.
struct PolePlacement {
  Eigen::MatrixXd K;                   ///< m x n state feedback gain, u = -K x
  Eigen::VectorXcd requested;          ///< the poles asked for, conjugate pairs adjacent
  Eigen::VectorXcd achieved;           ///< eig(A - B K), each matched to the entry of `requested`
  double max_error = 0.0;              ///< max |achieved - requested| / max(|requested|, 1e-300)
  double eigenvector_condition = 0.0;  ///< 2-norm condition number of the closed-loop eigenvectors
  int sweeps = 0;                      ///< eigenvector-update sweeps performed
};

/// Robust multi-input pole placement after Kautsky, Nichols & Van Dooren (1985), method 0, the
/// algorithm behind MATLAB's `place`: a QR of B gives, for each pole, the subspace its closed-loop
/// eigenvector may lie in; the eigenvectors are updated one at a time to be as orthogonal as
/// possible to the others (better conditioning, more robust poles); K follows from the
/// eigenvector matrix and the spectrum. Conjugate pairs keep conjugate eigenvectors, so K is real.
/// Throws std::invalid_argument for wrong shapes or non-finite entries and PolePlacementError
/// when the poles cannot be placed (see the class).
[[nodiscard]] PolePlacement PlacePoles(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B,
                                       const Eigen::VectorXcd& poles,
                                       const PolePlacementOptions& options = {});

/// Dimension of the controllable subspace of (A, B), computed by an orthogonal staircase
/// (block Krylov) iteration rather than the ill-conditioned matrix [B AB A^2B ...].
[[nodiscard]] int ControllabilityRank(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B,
                                      double relative_tolerance = 1e-10);

/// Reorders `achieved` so that entry i is the one closest to requested(i) (greedy matching on
/// the globally nearest remaining pair). Both vectors must have the same size.
[[nodiscard]] Eigen::VectorXcd MatchPoles(const Eigen::VectorXcd& achieved,
                                          const Eigen::VectorXcd& requested);

}  // namespace beeloop::control
