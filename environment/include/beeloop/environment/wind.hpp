#pragma once
/// Discrete gust wind model of the 1 - cos family (paper Section II-A, Fig. 5).
///
/// Each gust rises as v(t) = (V/2) (1 - cos(pi (t - t0) / L)) for t0 <= t < t0 + L.
/// An impulse then falls back with the mirrored shape over [t0 + L, t0 + 2L) and is
/// zero afterwards; a step holds V for all t >= t0 + L. A WindModel sums any
/// number of gusts. Only the velocity is modelled here: the drag force
/// F = 1/2 rho C A v|v| is applied by the physics part (paper eqs. 1-2).

#include <Eigen/Core>
#include <string>
#include <vector>

namespace beeloop::environment {

/// The shape of one gust.
enum class GustKind {
  kNone,      ///< no wind at any time
  kConstant,  ///< peak speed at all times (t0 and L are ignored)
  kImpulse,   ///< 1 - cos rise over L, mirrored fall over the next L, then 0
  kStep,      ///< 1 - cos rise over L, then holds the peak speed
};

/// Parses "none", "constant", "impulse" or "step"; throws std::invalid_argument
/// naming the accepted spellings otherwise.
[[nodiscard]] GustKind ParseGustKind(const std::string& name);
/// The spelling ParseGustKind accepts for `kind`.
[[nodiscard]] std::string ToString(GustKind kind);

/// Parameters of one gust.
struct GustSpec {
  GustKind kind = GustKind::kNone;
  double start_s = 0.0;   ///< t0: when the rise begins
  double rise_s = 1.0;    ///< L: duration of the rise (and of an impulse's fall), > 0
  double peak_mps = 0.0;  ///< V: peak speed along `direction_world` (may be negative)
  /// Direction in the world frame (X, Y, Z); normalised by WindModel; default +X.
  Eigen::Vector3d direction_world = Eigen::Vector3d::UnitX();

  /// The direction at `azimuth_deg` from +X towards +Y in the horizontal plane and
  /// `elevation_deg` above it (towards +Z): (cos e cos a, cos e sin a, sin e). With azimuth 0
  /// the elevation is the angle in the X-Z plane from +X towards +Z.
  static Eigen::Vector3d DirectionFromAzimuthElevation(double azimuth_deg, double elevation_deg);
};

/// The sum of a list of gusts, evaluated in world coordinates.
class WindModel final {
 public:
  /// Zero wind.
  WindModel() = default;
  /// Throws std::invalid_argument for rise_s <= 0, a non-finite value, or a zero
  /// direction (for kinds other than kNone).
  explicit WindModel(std::vector<GustSpec> gusts);
  explicit WindModel(const GustSpec& gust) : WindModel(std::vector<GustSpec>{gust}) {}

  /// Speed along one gust's own direction at time `t_s` (m/s).
  [[nodiscard]] static double GustSpeedMps(const GustSpec& gust, double t_s);
  /// Wind velocity in the world frame at time `t_s` (X, Y, Z), m/s.
  [[nodiscard]] Eigen::Vector3d WindVelocityWorld(double t_s) const;
  [[nodiscard]] const std::vector<GustSpec>& gusts() const { return gusts_; }

 private:
  std::vector<GustSpec> gusts_;
};

}  // namespace beeloop::environment
