#include "beeloop/control/pole_placement.hpp"

#include <Eigen/Dense>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <complex>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

namespace beeloop::control {
namespace {

using Complex = std::complex<double>;

std::string Format(Complex z) {
  std::ostringstream out;
  out << z.real();
  if (z.imag() != 0.0) out << (z.imag() < 0.0 ? " - " : " + ") << std::abs(z.imag()) << "i";
  return out.str();
}

void CheckShapes(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B,
                 const Eigen::VectorXcd& poles) {
  std::ostringstream message;
  if (A.rows() == 0 || A.rows() != A.cols()) {
    message << "PlacePoles: expected a non-empty square A, found " << A.rows() << "x" << A.cols();
  } else if (B.rows() != A.rows() || B.cols() == 0) {
    message << "PlacePoles: expected B with " << A.rows() << " rows and at least one column, found "
            << B.rows() << "x" << B.cols();
  } else if (poles.size() != A.rows()) {
    message << "PlacePoles: expected " << A.rows() << " poles (one per state), found "
            << poles.size();
  } else if (!A.allFinite() || !B.allFinite() || !poles.allFinite()) {
    message << "PlacePoles: A, B and the poles must be finite";
  } else {
    return;
  }
  throw std::invalid_argument(message.str());
}

// Orders the poles as reals first, then pairs (p, conj p) with Im p > 0, and checks that every
// complex pole has its conjugate. Imaginary parts below `tolerance` |p| count as zero.
Eigen::VectorXcd OrderConjugatePairs(const Eigen::VectorXcd& poles, double tolerance) {
  std::vector<Complex> reals;
  std::vector<Complex> upper;
  std::vector<Complex> lower;
  for (Complex p : poles) {
    const double scale = std::max(std::abs(p), 1.0);
    if (std::abs(p.imag()) <= tolerance * scale) {
      reals.emplace_back(p.real(), 0.0);
    } else if (p.imag() > 0.0) {
      upper.push_back(p);
    } else {
      lower.push_back(p);
    }
  }
  const auto by_value = [](Complex a, Complex b) {
    return a.real() != b.real() ? a.real() < b.real() : a.imag() < b.imag();
  };
  std::sort(reals.begin(), reals.end(), by_value);
  std::sort(upper.begin(), upper.end(), by_value);
  Eigen::VectorXcd ordered(poles.size());
  Eigen::Index k = 0;
  for (Complex p : reals) ordered(k++) = p;
  for (Complex p : upper) {
    const auto match = std::min_element(lower.begin(), lower.end(), [&](Complex a, Complex b) {
      return std::abs(a - std::conj(p)) < std::abs(b - std::conj(p));
    });
    if (match == lower.end() || std::abs(*match - std::conj(p)) > 1e3 * tolerance * std::abs(p)) {
      throw PolePlacementError("PlacePoles: complex pole " + Format(p) +
                               " has no conjugate partner " + Format(std::conj(p)) +
                               " in the requested set; complex poles must come in conjugate "
                               "pairs so that K is real");
    }
    lower.erase(match);
    ordered(k++) = p;
    ordered(k++) = std::conj(p);
  }
  if (!lower.empty()) {
    throw PolePlacementError("PlacePoles: complex pole " + Format(lower.front()) +
                             " has no conjugate partner " + Format(std::conj(lower.front())) +
                             " in the requested set");
  }
  return ordered;
}

void CheckMultiplicity(const Eigen::VectorXcd& poles, int rank_b, double tolerance) {
  for (Eigen::Index i = 0; i < poles.size(); ++i) {
    int count = 0;
    for (Eigen::Index j = 0; j < poles.size(); ++j) {
      if (std::abs(poles(i) - poles(j)) <= tolerance * std::max(std::abs(poles(i)), 1.0)) ++count;
    }
    if (count > rank_b) {
      std::ostringstream message;
      message << "PlacePoles: pole " << Format(poles(i)) << " is requested " << count
              << " times but rank(B) = " << rank_b << " allows each pole at most " << rank_b
              << " times (a pole's closed-loop eigenvectors must be independent)";
      throw PolePlacementError(message.str());
    }
  }
}

// Orthonormal basis of the null space of M (rows x n), `dimension` columns, from the right
// singular vectors belonging to the smallest singular values.
Eigen::MatrixXcd NullSpace(const Eigen::MatrixXcd& M, Eigen::Index n, Eigen::Index dimension) {
  if (M.rows() == 0) return Eigen::MatrixXcd::Identity(n, n).leftCols(dimension);
  if (M.imag().isZero(0.0)) {
    // Real pole: a real basis, so that real poles get real eigenvectors.
    Eigen::JacobiSVD<Eigen::MatrixXd> svd(M.real(), Eigen::ComputeFullV);
    return svd.matrixV().rightCols(dimension).cast<Complex>();
  }
  Eigen::JacobiSVD<Eigen::MatrixXcd> svd(M, Eigen::ComputeFullV);
  return svd.matrixV().rightCols(dimension);
}

// Unit vector orthogonal to all columns of X except column `skip`.
Eigen::VectorXcd ComplementDirection(const Eigen::MatrixXcd& X, Eigen::Index skip) {
  const Eigen::Index n = X.rows();
  Eigen::MatrixXcd others(n, n - 1);
  Eigen::Index c = 0;
  for (Eigen::Index j = 0; j < n; ++j) {
    if (j != skip) others.col(c++) = X.col(j);
  }
  Eigen::HouseholderQR<Eigen::MatrixXcd> qr(others);
  const Eigen::MatrixXcd Q = qr.householderQ() * Eigen::MatrixXcd::Identity(n, n);
  return Q.col(n - 1);
}

// Real orthonormal basis (n x 2) of the complement of all columns of X except the conjugate
// pair (pair, pair + 1). The other columns form a conjugation-closed set, so their span has a
// real basis: real parts of real columns, real and imaginary parts of the other pairs.
Eigen::MatrixXd PairComplement(const Eigen::MatrixXcd& X, const Eigen::VectorXcd& lambda,
                               Eigen::Index pair) {
  const Eigen::Index n = X.rows();
  Eigen::MatrixXd others(n, n - 2);
  Eigen::Index c = 0;
  for (Eigen::Index j = 0; j < n; ++j) {
    if (j == pair || j == pair + 1) continue;
    // Pairs are stored (p, conj p): the second member contributes the imaginary part.
    others.col(c++) = lambda(j).imag() < 0.0 ? Eigen::VectorXd(X.col(j - 1).imag())
                                             : Eigen::VectorXd(X.col(j).real());
  }
  Eigen::HouseholderQR<Eigen::MatrixXd> qr(others);
  const Eigen::MatrixXd Q = qr.householderQ() * Eigen::MatrixXd::Identity(n, n);
  return Q.rightCols(2);
}

// Rotates a vector that is real up to a global phase onto the real axis.
Eigen::VectorXcd MakeReal(const Eigen::VectorXcd& x) {
  Eigen::Index largest = 0;
  x.cwiseAbs().maxCoeff(&largest);
  const Complex phase =
      std::abs(x(largest)) > 0.0 ? std::conj(x(largest)) / std::abs(x(largest)) : Complex(1.0, 0.0);
  Eigen::VectorXcd real = (x * phase).real().cast<Complex>();
  const double norm = real.norm();
  return norm > 0.0 ? Eigen::VectorXcd(real / norm) : x;
}

double ConditionNumber(const Eigen::MatrixXcd& X) {
  Eigen::JacobiSVD<Eigen::MatrixXcd> svd(X);
  const auto& s = svd.singularValues();
  return s(s.size() - 1) > 0.0 ? s(0) / s(s.size() - 1) : std::numeric_limits<double>::infinity();
}

}  // namespace

int ControllabilityRank(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B,
                        double relative_tolerance) {
  const Eigen::Index n = A.rows();
  if (n == 0 || A.cols() != n || B.rows() != n) {
    throw std::invalid_argument("ControllabilityRank: expected square A and B with as many rows");
  }
  const double scale_a = std::max(A.norm(), std::numeric_limits<double>::min());
  Eigen::MatrixXd basis(n, 0);
  // Columns of B normalised: controllability does not depend on the scaling of the inputs,
  // and the bee's inputs differ by six orders of magnitude (1/m vs 1/I_zz).
  Eigen::MatrixXd block = B;
  for (Eigen::Index j = 0; j < block.cols(); ++j) {
    const double norm = block.col(j).norm();
    if (norm > 0.0) block.col(j) /= norm;
  }
  double threshold = relative_tolerance;
  for (Eigen::Index step = 0; step <= n && basis.cols() < n; ++step) {
    // Orthogonalise against the basis twice ("twice is enough") for numerical safety.
    for (int pass = 0; pass < 2; ++pass) block -= basis * (basis.transpose() * block);
    if (block.cols() == 0) break;
    Eigen::JacobiSVD<Eigen::MatrixXd> svd(block, Eigen::ComputeThinU);
    Eigen::Index added = 0;
    for (Eigen::Index k = 0; k < svd.singularValues().size(); ++k) {
      if (svd.singularValues()(k) > threshold) ++added;
    }
    if (added == 0) break;
    Eigen::MatrixXd grown(n, basis.cols() + added);
    grown << basis, svd.matrixU().leftCols(added);
    const Eigen::MatrixXd newest = svd.matrixU().leftCols(added);
    basis = grown;
    block = A * newest;
    threshold = relative_tolerance * scale_a;
  }
  return static_cast<int>(basis.cols());
}

Eigen::VectorXcd MatchPoles(const Eigen::VectorXcd& achieved, const Eigen::VectorXcd& requested) {
  if (achieved.size() != requested.size()) {
    throw std::invalid_argument("MatchPoles: expected vectors of equal size, found " +
                                std::to_string(achieved.size()) + " and " +
                                std::to_string(requested.size()));
  }
  const Eigen::Index n = requested.size();
  std::vector<bool> used_a(static_cast<size_t>(n), false);
  std::vector<bool> used_r(static_cast<size_t>(n), false);
  Eigen::VectorXcd matched(n);
  for (Eigen::Index round = 0; round < n; ++round) {
    double best = std::numeric_limits<double>::infinity();
    Eigen::Index best_a = -1;
    Eigen::Index best_r = -1;
    for (Eigen::Index r = 0; r < n; ++r) {
      if (used_r[static_cast<size_t>(r)]) continue;
      for (Eigen::Index a = 0; a < n; ++a) {
        if (used_a[static_cast<size_t>(a)]) continue;
        const double d = std::abs(achieved(a) - requested(r));
        if (d < best || best_a < 0) {
          best = d;
          best_a = a;
          best_r = r;
        }
      }
    }
    used_a[static_cast<size_t>(best_a)] = true;
    used_r[static_cast<size_t>(best_r)] = true;
    matched(best_r) = achieved(best_a);
  }
  return matched;
}

PolePlacement PlacePoles(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B,
                         const Eigen::VectorXcd& poles, const PolePlacementOptions& options) {
  CheckShapes(A, B, poles);
  const Eigen::Index n = A.rows();
  const double tol = options.rank_tolerance;

  // Rank of B. A rank-deficient B is reduced to B_eff = B V_r (full column rank r) and the
  // gain mapped back with K = V_r K_eff, since B V_r V_r^T = B.
  Eigen::JacobiSVD<Eigen::MatrixXd> svd_b(B, Eigen::ComputeFullV);
  const auto& sigma = svd_b.singularValues();
  Eigen::Index rank_b = 0;
  for (Eigen::Index k = 0; k < sigma.size(); ++k) {
    if (sigma(k) > tol * sigma(0)) ++rank_b;
  }
  if (rank_b == 0) throw PolePlacementError("PlacePoles: B is zero, no pole can be moved");
  const bool reduce = rank_b < B.cols();
  const Eigen::MatrixXd V_r = reduce
                                  ? Eigen::MatrixXd(svd_b.matrixV().leftCols(rank_b))
                                  : Eigen::MatrixXd(Eigen::MatrixXd::Identity(B.cols(), B.cols()));
  const Eigen::MatrixXd B_eff = reduce ? Eigen::MatrixXd(B * V_r) : B;

  PolePlacement result;
  result.requested = OrderConjugatePairs(poles, tol);
  CheckMultiplicity(result.requested, static_cast<int>(rank_b), 1e3 * tol);
  const int controllable = ControllabilityRank(A, B, tol);
  if (controllable < n) {
    std::ostringstream message;
    message << "PlacePoles: (A, B) is not controllable: the controllable subspace has dimension "
            << controllable << " < n = " << n << " (rank of the controllability matrix)";
    throw PolePlacementError(message.str());
  }

  // B_eff = [U0 U1] [Z; 0]. An eigenvector x of A - B K for pole l satisfies
  // U1^T (A - l I) x = 0: the allowed subspace S_l.
  Eigen::HouseholderQR<Eigen::MatrixXd> qr(B_eff);
  const Eigen::MatrixXd Q = qr.householderQ() * Eigen::MatrixXd::Identity(n, n);
  const Eigen::MatrixXd U0 = Q.leftCols(rank_b);
  const Eigen::MatrixXd U1 = Q.rightCols(n - rank_b);
  const Eigen::MatrixXd Z =
      qr.matrixQR().topLeftCorner(rank_b, rank_b).triangularView<Eigen::Upper>();

  const Eigen::VectorXcd& lambda = result.requested;
  std::vector<Eigen::MatrixXcd> subspaces;
  subspaces.reserve(static_cast<size_t>(n));
  Eigen::MatrixXcd X(n, n);
  for (Eigen::Index j = 0; j < n; ++j) {
    const Eigen::MatrixXcd M = U1.transpose().cast<Complex>() *
                               (A.cast<Complex>() - lambda(j) * Eigen::MatrixXcd::Identity(n, n));
    subspaces.push_back(NullSpace(M, n, rank_b));
    // Initial guess: repeated poles take different basis vectors of their common subspace.
    Eigen::Index occurrence = 0;
    for (Eigen::Index i = 0; i < j; ++i) {
      if (std::abs(lambda(i) - lambda(j)) <= 1e3 * tol * std::max(std::abs(lambda(j)), 1.0)) {
        ++occurrence;
      }
    }
    X.col(j) = subspaces.back().col((occurrence + j) % rank_b);
  }
  const auto is_real = [&](Eigen::Index j) { return lambda(j).imag() == 0.0; };
  for (Eigen::Index j = 0; j < n; ++j) {
    if (is_real(j)) {
      X.col(j) = MakeReal(X.col(j));
    } else if (lambda(j).imag() < 0.0) {
      X.col(j) = X.col(j - 1).conjugate();
    }
  }

  // Method 0: replace x_j by the unit vector of S_j closest to the normal of the other
  // eigenvectors, i.e. maximise the angle between x_j and their span.
  double condition = ConditionNumber(X);
  for (int sweep = 0; sweep < options.max_sweeps; ++sweep) {
    for (Eigen::Index j = 0; j < n; ++j) {
      if (!is_real(j) && lambda(j).imag() < 0.0) continue;  // set with its partner
      const Eigen::MatrixXcd& S = subspaces[static_cast<size_t>(j)];
      if (is_real(j)) {
        const Eigen::VectorXcd y = ComplementDirection(X, j);
        const Eigen::VectorXcd x = S * (S.adjoint() * y);
        if (!(x.norm() > 1e-14)) continue;  // y orthogonal to S_j: keep the current vector
        X.col(j) = MakeReal(x / x.norm());
        continue;
      }
      // Conjugate pair: the ideal x is orthogonal to all other columns AND to its own
      // conjugate, i.e. x = y1 + i y2 with (y1, y2) a real orthonormal basis of the complement
      // of the others (then x^T x = 0). The basis is fixed up to a rotation (a phase of x) and
      // a reflection (x <-> conj x): take whichever of z, conj z projects more onto S_j.
      const Eigen::MatrixXd Y = PairComplement(X, lambda, j);
      const Eigen::VectorXcd z =
          Y.col(0).cast<Complex>() + Complex(0.0, 1.0) * Y.col(1).cast<Complex>();
      const Eigen::VectorXcd p1 = S * (S.adjoint() * z);
      const Eigen::VectorXcd p2 = S * (S.adjoint() * z.conjugate());
      const Eigen::VectorXcd x = p1.norm() >= p2.norm() ? p1 : p2;
      if (!(x.norm() > 1e-14)) continue;
      X.col(j) = x / x.norm();
      X.col(j + 1) = X.col(j).conjugate();
    }
    result.sweeps = sweep + 1;
    const double updated = ConditionNumber(X);
    const bool converged =
        std::abs(updated - condition) <= options.convergence_tolerance * condition;
    condition = updated;
    if (converged) break;
  }
  result.eigenvector_condition = condition;
  if (!std::isfinite(condition)) {
    throw PolePlacementError(
        "PlacePoles: the closed-loop eigenvector matrix is singular; the "
        "requested poles cannot be assigned with independent eigenvectors");
  }

  // A - B K = X L X^-1  =>  Z K_eff = U0^T (A - X L X^-1).
  const Eigen::MatrixXcd XL = X * lambda.asDiagonal();
  const Eigen::MatrixXcd closed =
      X.transpose().partialPivLu().solve(XL.transpose()).transpose();  // X L X^-1
  const Eigen::MatrixXd K_eff =
      Z.triangularView<Eigen::Upper>().solve(U0.transpose() * (A - closed.real()));
  result.K = V_r * K_eff;

  const Eigen::MatrixXd A_cl = A - B * result.K;
  const Eigen::VectorXcd eig = Eigen::EigenSolver<Eigen::MatrixXd>(A_cl, false).eigenvalues();
  result.achieved = MatchPoles(eig, result.requested);
  result.max_error = 0.0;
  for (Eigen::Index j = 0; j < n; ++j) {
    const double scale = std::max(std::abs(result.requested(j)), 1e-300);
    result.max_error =
        std::max(result.max_error, std::abs(result.achieved(j) - result.requested(j)) / scale);
  }
  if (!(result.max_error <= options.accuracy_tolerance)) {
    std::ostringstream message;
    message << "PlacePoles: achieved poles differ from the requested ones by a relative error of "
            << result.max_error << " > tolerance " << options.accuracy_tolerance
            << " (eigenvector condition number " << condition
            << "); the system is close to uncontrollable or the poles are too close together";
    throw PolePlacementError(message.str());
  }
  return result;
}

}  // namespace beeloop::control
