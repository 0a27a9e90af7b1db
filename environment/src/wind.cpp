#include "beeloop/environment/wind.hpp"

#include <cmath>
#include <numbers>
#include <stdexcept>

namespace beeloop::environment {

GustKind ParseGustKind(const std::string& name) {
  if (name == "none") return GustKind::kNone;
  if (name == "constant") return GustKind::kConstant;
  if (name == "impulse") return GustKind::kImpulse;
  if (name == "step") return GustKind::kStep;
  throw std::invalid_argument("wind: expected kind one of none, constant, impulse, step; found '" +
                              name + "'");
}

std::string ToString(GustKind kind) {
  switch (kind) {
    case GustKind::kNone:
      return "none";
    case GustKind::kConstant:
      return "constant";
    case GustKind::kImpulse:
      return "impulse";
    case GustKind::kStep:
      return "step";
  }
  return "unknown";
}

Eigen::Vector3d GustSpec::DirectionFromAzimuthElevation(double azimuth_deg, double elevation_deg) {
  const double a = azimuth_deg * std::numbers::pi / 180.0;
  const double e = elevation_deg * std::numbers::pi / 180.0;
  // cos(0) and sin(0) are exact, so azimuth 0 gives (cos e, 0, sin e) to the bit.
  return {std::cos(e) * std::cos(a), std::cos(e) * std::sin(a), std::sin(e)};
}

WindModel::WindModel(std::vector<GustSpec> gusts) : gusts_(std::move(gusts)) {
  for (std::size_t i = 0; i < gusts_.size(); ++i) {
    GustSpec& g = gusts_[i];
    const std::string where = "wind gust " + std::to_string(i) + ": ";
    if (!std::isfinite(g.start_s) || !std::isfinite(g.rise_s) || !std::isfinite(g.peak_mps)) {
      throw std::invalid_argument(where + "expected finite start_s, rise_s, peak_mps");
    }
    if (g.kind == GustKind::kNone) continue;
    if ((g.kind == GustKind::kImpulse || g.kind == GustKind::kStep) && !(g.rise_s > 0.0)) {
      throw std::invalid_argument(where + "expected rise_s > 0, found " + std::to_string(g.rise_s));
    }
    const double n = g.direction_world.norm();
    if (!std::isfinite(n) || n == 0.0) {
      throw std::invalid_argument(where + "expected a non-zero finite direction_world");
    }
    g.direction_world /= n;
  }
}

double WindModel::GustSpeedMps(const GustSpec& g, double t_s) {
  const double tau = t_s - g.start_s;
  switch (g.kind) {
    case GustKind::kNone:
      return 0.0;
    case GustKind::kConstant:
      return g.peak_mps;
    case GustKind::kImpulse:
      if (tau < 0.0 || tau >= 2.0 * g.rise_s) return 0.0;
      // Over [0, 2L) the rise and its mirror form one full 1 - cos period.
      return 0.5 * g.peak_mps * (1.0 - std::cos(std::numbers::pi * tau / g.rise_s));
    case GustKind::kStep:
      if (tau < 0.0) return 0.0;
      if (tau >= g.rise_s) return g.peak_mps;
      return 0.5 * g.peak_mps * (1.0 - std::cos(std::numbers::pi * tau / g.rise_s));
  }
  return 0.0;
}

Eigen::Vector3d WindModel::WindVelocityWorld(double t_s) const {
  Eigen::Vector3d v = Eigen::Vector3d::Zero();
  for (const GustSpec& g : gusts_) v += GustSpeedMps(g, t_s) * g.direction_world;
  return v;
}

}  // namespace beeloop::environment
