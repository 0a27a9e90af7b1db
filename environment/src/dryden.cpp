#include "beeloop/environment/dryden.hpp"

#include <algorithm>
#include <cmath>
#include <random>
#include <sstream>
#include <stdexcept>
#include <string>

namespace beeloop::environment {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kSqrt3 = 1.73205080756887729353;
constexpr double kFootM = 0.3048;
constexpr double kMinHeightM = 10.0 * kFootM;    // the specification starts at 10 ft
constexpr double kMaxHeightM = 1000.0 * kFootM;  // the low-altitude model ends at 1000 ft

std::string Num(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
}

[[noreturn]] void Bad(const std::string& field, const std::string& expected, double found) {
  throw std::invalid_argument("dryden: expected " + field + " " + expected + ", found " +
                              Num(found));
}

void CheckOverride(const char* field, double v, bool length) {
  if (std::isnan(v)) return;
  if (length) {
    if (!std::isfinite(v) || !(v > 0.0)) Bad(field, "NaN (formula) or finite and > 0", v);
  } else {
    if (!std::isfinite(v) || v < 0.0) Bad(field, "NaN (formula) or finite and >= 0", v);
  }
}

std::uint64_t SplitMix64(std::uint64_t x) {
  x += 0x9e3779b97f4a7c15ULL;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
  return x ^ (x >> 31);
}

/// Seed of one noise stream: 0 for the initial state, b + 1 for block b.
std::uint64_t StreamSeed(std::uint64_t seed, std::uint64_t stream) {
  return SplitMix64(SplitMix64(seed) + stream);
}

/// Standard normal deviates: std::mt19937_64 (fully specified by the standard) and the
/// Marsaglia polar method, so the sequence does not depend on the standard library.
class NormalStream {
 public:
  explicit NormalStream(std::uint64_t seed) : engine_(seed) {}

  double Next() {
    if (has_spare_) {
      has_spare_ = false;
      return spare_;
    }
    double a = 0.0;
    double b = 0.0;
    double s = 0.0;
    do {
      a = 2.0 * Uniform() - 1.0;
      b = 2.0 * Uniform() - 1.0;
      s = a * a + b * b;
    } while (s >= 1.0 || s == 0.0);
    const double f = std::sqrt(-2.0 * std::log(s) / s);
    spare_ = b * f;
    has_spare_ = true;
    return a * f;
  }

 private:
  /// (0, 1) from the top 53 bits.
  double Uniform() { return (static_cast<double>(engine_() >> 11) + 0.5) * 0x1.0p-53; }

  std::mt19937_64 engine_;
  double spare_ = 0.0;
  bool has_spare_ = false;
};

/// I_n(tau) = integral over 0..tau of r^n exp(-2 r) dr, n = 0, 1, 2: the covariance of
/// the noise one step of the normalised lateral filter gathers (see the constructor).
/// A series for small tau, where the closed forms cancel.
std::array<double, 3> NoiseIntegrals(double tau) {
  std::array<double, 3> out{};
  if (tau <= 0.5) {
    for (int n = 0; n < 3; ++n) {
      double term = std::pow(tau, n + 1);  // (-2 tau)^k / k! * tau^(n+1), k = 0
      double sum = 0.0;
      for (int k = 0; k < 80; ++k) {
        const double add = term / (n + k + 1);
        sum += add;
        if (std::abs(add) <= 1e-18 * std::abs(sum)) break;
        term *= -2.0 * tau / (k + 1);
      }
      out[n] = sum;
    }
    return out;
  }
  const double e = std::exp(-2.0 * tau);
  out[0] = -0.5 * std::expm1(-2.0 * tau);
  out[1] = 0.5 * (out[0] - tau * e);
  out[2] = out[1] - 0.5 * tau * tau * e;
  return out;
}

}  // namespace

void DrydenSpec::Validate() const {
  if (!std::isfinite(w20_mps) || w20_mps < 0.0) Bad("w20_mps", "finite and >= 0", w20_mps);
  if (!std::isfinite(azimuth_deg)) Bad("azimuth_deg", "finite", azimuth_deg);
  if (!std::isfinite(mean_speed_mps) || !(mean_speed_mps > 0.0)) {
    Bad("mean_speed_mps", "finite and > 0 (the advection speed)", mean_speed_mps);
  }
  if (!std::isfinite(height_m) || height_m < 0.0) Bad("height_m", "finite and >= 0", height_m);
  const bool formula = std::isnan(sigma_u_mps) || std::isnan(sigma_v_mps) ||
                       std::isnan(sigma_w_mps) || std::isnan(length_u_m) ||
                       std::isnan(length_v_m) || std::isnan(length_w_m);
  if (formula && height_m > kMaxHeightM) {
    Bad("height_m",
        "<= 304.8 (1000 ft, the low-altitude model) unless every sigma and length "
        "is overridden",
        height_m);
  }
  if (!std::isfinite(start_s)) Bad("start_s", "finite", start_s);
  if (std::isnan(duration_s) || !(duration_s > 0.0)) Bad("duration_s", "> 0 (or +inf)", duration_s);
  if (!std::isfinite(sample_rate_hz) || !(sample_rate_hz > 0.0)) {
    Bad("sample_rate_hz", "finite and > 0", sample_rate_hz);
  }
  CheckOverride("sigma_u_mps", sigma_u_mps, false);
  CheckOverride("sigma_v_mps", sigma_v_mps, false);
  CheckOverride("sigma_w_mps", sigma_w_mps, false);
  CheckOverride("length_u_m", length_u_m, true);
  CheckOverride("length_v_m", length_v_m, true);
  CheckOverride("length_w_m", length_w_m, true);
}

DrydenParameters DrydenTurbulence::LowAltitudeParameters(double w20_mps, double height_m) {
  DrydenParameters p;
  p.height_used_m = std::max(height_m, kMinHeightM);
  const double h_ft = p.height_used_m / kFootM;
  const double d = 0.177 + 0.000823 * h_ft;
  p.length_w_m = h_ft * kFootM;
  p.length_u_m = h_ft / std::pow(d, 1.2) * kFootM;
  p.length_v_m = p.length_u_m;
  p.sigma_w_mps = 0.1 * w20_mps;
  p.sigma_u_mps = p.sigma_w_mps / std::pow(d, 0.4);
  p.sigma_v_mps = p.sigma_u_mps;
  return p;
}

DrydenParameters DrydenTurbulence::Resolve(const DrydenSpec& spec) {
  spec.Validate();
  DrydenParameters p = LowAltitudeParameters(spec.w20_mps, std::min(spec.height_m, kMaxHeightM));
  const auto take = [](double override_value, double& field) {
    if (!std::isnan(override_value)) field = override_value;
  };
  take(spec.sigma_u_mps, p.sigma_u_mps);
  take(spec.sigma_v_mps, p.sigma_v_mps);
  take(spec.sigma_w_mps, p.sigma_w_mps);
  take(spec.length_u_m, p.length_u_m);
  take(spec.length_v_m, p.length_v_m);
  take(spec.length_w_m, p.length_w_m);
  return p;
}

double DrydenTurbulence::PhiU(double omega_radps, double sigma_mps, double length_m,
                              double speed_mps) {
  const double x = length_m * omega_radps / speed_mps;
  return sigma_mps * sigma_mps * (2.0 * length_m / (kPi * speed_mps)) / (1.0 + x * x);
}

double DrydenTurbulence::PhiV(double omega_radps, double sigma_mps, double length_m,
                              double speed_mps) {
  const double x2 = std::pow(length_m * omega_radps / speed_mps, 2);
  return sigma_mps * sigma_mps * (length_m / (kPi * speed_mps)) * (1.0 + 3.0 * x2) /
         ((1.0 + x2) * (1.0 + x2));
}

double DrydenTurbulence::PhiW(double omega_radps, double sigma_mps, double length_m,
                              double speed_mps) {
  return PhiV(omega_radps, sigma_mps, length_m, speed_mps);
}

// The shaping filters, in time constants T = L / V and with states scaled to unit
// stationary output variance:
//  u: H = 1 / (1 + T s): one state, z' = -(z - n) / T; stepped by dt, z <- a z + q n with
//     a = exp(-dt / T), q = sqrt(1 - a^2) (an exact AR(1)).
//  v, w: H = (1 + sqrt(3) T s) / (1 + T s)^2 as two lags in cascade, z1' = -(z1 - n) / T,
//     z2' = -(z2 - z1) / T, output sqrt(3) z1 + (1 - sqrt(3)) z2 (= z2 + sqrt(3) T z2').
//     With the noise scaled so that the stationary covariance is P = [1/2 1/4; 1/4 1/4]
//     (output variance 1), the exact step is z <- a [1 0; tau 1] z + e, tau = dt / T, e
//     Gaussian with covariance integral_0^tau exp(-2 r) [1 r; r r^2] dr, whose Cholesky
//     factor is l11, l21, l22.
DrydenTurbulence::DrydenTurbulence(const DrydenSpec& spec) : spec_(spec), params_(Resolve(spec)) {
  const double az = spec_.azimuth_deg * kPi / 180.0;
  along_ = Eigen::Vector3d(std::cos(az), std::sin(az), 0.0);
  across_ = Eigen::Vector3d(-std::sin(az), std::cos(az), 0.0);
  mean_world_mps_ = spec_.mean_speed_mps * along_;
  all_zero_ =
      params_.sigma_u_mps == 0.0 && params_.sigma_v_mps == 0.0 && params_.sigma_w_mps == 0.0;

  const double dt = 1.0 / spec_.sample_rate_hz;
  const double v = spec_.mean_speed_mps;
  const double tau_u = dt * v / params_.length_u_m;
  a_u_ = std::exp(-tau_u);
  q_u_ = std::sqrt(-std::expm1(-2.0 * tau_u));
  const auto lateral = [dt, v](double length_m, double& a, double& tau, double& l11, double& l21,
                               double& l22) {
    tau = dt * v / length_m;
    a = std::exp(-tau);
    const std::array<double, 3> i = NoiseIntegrals(tau);
    l11 = std::sqrt(i[0]);
    l21 = i[1] / l11;
    l22 = std::sqrt(std::max(0.0, i[2] - l21 * l21));
  };
  lateral(params_.length_v_m, a_v_, tau_v_, l11_v_, l21_v_, l22_v_);
  lateral(params_.length_w_m, a_w_, tau_w_, l11_w_, l21_w_, l22_w_);

  // The first state from the stationary distribution (Cholesky factor of P above).
  NormalStream noise(StreamSeed(spec_.seed, 0));
  State z0{};
  z0[0] = noise.Next();
  for (int c = 0; c < 2; ++c) {
    const double n1 = noise.Next();
    const double n2 = noise.Next();
    z0[1 + 2 * c] = n1 / std::sqrt(2.0);
    z0[2 + 2 * c] = n1 * std::sqrt(2.0) / 4.0 + n2 / (2.0 * std::sqrt(2.0));
  }
  checkpoints_.push_back(z0);
}

Eigen::Vector3d DrydenTurbulence::Output(const State& z) const {
  return {params_.sigma_u_mps * z[0], params_.sigma_v_mps * (kSqrt3 * z[1] + (1.0 - kSqrt3) * z[2]),
          params_.sigma_w_mps * (kSqrt3 * z[3] + (1.0 - kSqrt3) * z[4])};
}

const DrydenTurbulence::Block& DrydenTurbulence::GetBlock(std::int64_t b) const {
  const auto lru = [this]() -> Block& {
    Block* victim = &cache_[0];
    for (Block& c : cache_) {
      if (c.last_use < victim->last_use) victim = &c;
    }
    return *victim;
  };
  const auto generate = [this](std::int64_t index, Block& slot) {
    slot.index = index;
    slot.samples.resize(kBlockSamples + 1);
    State z = checkpoints_[static_cast<std::size_t>(index)];
    NormalStream noise(StreamSeed(spec_.seed, static_cast<std::uint64_t>(index) + 1));
    slot.samples[0] = Output(z);
    for (std::int64_t i = 1; i <= kBlockSamples; ++i) {
      z[0] = a_u_ * z[0] + q_u_ * noise.Next();
      {
        const double n1 = noise.Next();
        const double n2 = noise.Next();
        const double z1 = z[1];
        z[1] = a_v_ * z1 + l11_v_ * n1;
        z[2] = a_v_ * (tau_v_ * z1 + z[2]) + l21_v_ * n1 + l22_v_ * n2;
      }
      {
        const double n1 = noise.Next();
        const double n2 = noise.Next();
        const double z1 = z[3];
        z[3] = a_w_ * z1 + l11_w_ * n1;
        z[4] = a_w_ * (tau_w_ * z1 + z[4]) + l21_w_ * n1 + l22_w_ * n2;
      }
      slot.samples[static_cast<std::size_t>(i)] = Output(z);
    }
    if (checkpoints_.size() == static_cast<std::size_t>(index) + 1) checkpoints_.push_back(z);
  };

  for (Block& c : cache_) {
    if (c.index == b) {
      c.last_use = ++use_counter_;
      return c;
    }
  }
  // Walk forward to block b's starting state if it is not known yet.
  while (static_cast<std::int64_t>(checkpoints_.size()) - 1 < b) {
    Block& slot = lru();
    generate(static_cast<std::int64_t>(checkpoints_.size()) - 1, slot);
    slot.last_use = ++use_counter_;
  }
  for (Block& c : cache_) {
    if (c.index == b) return c;
  }
  Block& slot = lru();
  generate(b, slot);
  slot.last_use = ++use_counter_;
  return slot;
}

Eigen::Vector3d DrydenTurbulence::SampleComponents(std::int64_t k) const {
  if (k < 0)
    throw std::out_of_range("dryden: expected a sample index >= 0, found " + std::to_string(k));
  if (all_zero_) return Eigen::Vector3d::Zero();
  const std::int64_t b = k / kBlockSamples;
  return GetBlock(b).samples[static_cast<std::size_t>(k - b * kBlockSamples)];
}

bool DrydenTurbulence::InWindow(double t_s) const {
  return t_s >= spec_.start_s && t_s < spec_.start_s + spec_.duration_s;
}

Eigen::Vector3d DrydenTurbulence::TurbulenceComponents(double t_s) const {
  if (!InWindow(t_s) || all_zero_) return Eigen::Vector3d::Zero();
  const double x = (t_s - spec_.start_s) * spec_.sample_rate_hz;
  if (!(x < 9.0e15)) {
    throw std::out_of_range("dryden: t_s " + Num(t_s) + " is too far past start_s");
  }
  const double k_real = std::floor(x);
  const double frac = x - k_real;
  const auto k = static_cast<std::int64_t>(k_real);
  const std::int64_t b = k / kBlockSamples;
  const std::size_t i = static_cast<std::size_t>(k - b * kBlockSamples);
  const Block& block = GetBlock(b);
  return (1.0 - frac) * block.samples[i] + frac * block.samples[i + 1];
}

Eigen::Vector3d DrydenTurbulence::ToWorld(const Eigen::Vector3d& uvw) const {
  return uvw.x() * along_ + uvw.y() * across_ + Eigen::Vector3d(0.0, 0.0, uvw.z());
}

Eigen::Vector3d DrydenTurbulence::TurbulenceWorld(double t_s) const {
  return ToWorld(TurbulenceComponents(t_s));
}

Eigen::Vector3d DrydenTurbulence::WindWorld(double t_s) const {
  if (!InWindow(t_s)) return Eigen::Vector3d::Zero();
  return mean_world_mps_ + TurbulenceWorld(t_s);
}

Eigen::Vector3d DrydenTurbulence::Spectra(double omega_radps) const {
  const double v = spec_.mean_speed_mps;
  return {PhiU(omega_radps, params_.sigma_u_mps, params_.length_u_m, v),
          PhiV(omega_radps, params_.sigma_v_mps, params_.length_v_m, v),
          PhiW(omega_radps, params_.sigma_w_mps, params_.length_w_m, v)};
}

}  // namespace beeloop::environment
