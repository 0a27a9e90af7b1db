#pragma once
/// Continuous Dryden turbulence, MIL-F-8785C low-altitude form.
///
/// Three velocity components in the axes of the mean wind: u along the mean wind
/// (horizontal), v across it (horizontal, +90 deg from u about +Z), w vertical (+Z,
/// up). Their one-sided spectra, omega in rad/s, V the advection speed (frozen
/// turbulence, Taylor's hypothesis), each integrating to sigma^2 over 0 < omega < inf:
///
///   Phi_u(omega) = sigma_u^2 (2 L_u / (pi V)) / (1 + (L_u omega / V)^2)
///   Phi_v(omega) = sigma_v^2 (L_v / (pi V)) (1 + 3 (L_v omega / V)^2) / (1 + (L_v omega / V)^2)^2
///   Phi_w(omega) = the same as Phi_v with L_w, sigma_w.
///
/// This is MIL-F-8785C's form. MIL-HDBK-1797 writes the lateral and vertical
/// spectra with 2 L in place of L, i.e. its L_v and L_w are half of 8785C's; a
/// length taken from 1797 must be doubled before it is given here.
///
/// Low-altitude scales (h in feet, 10 ft <= h < 1000 ft; W_20 the mean wind at
/// 20 ft): L_w = h, L_u = L_v = h / (0.177 + 0.000823 h)^1.2, sigma_w = 0.1 W_20,
/// sigma_u = sigma_v = sigma_w / (0.177 + 0.000823 h)^0.4. The specification
/// starts at 10 ft, so heights below 3.048 m (a bee hovers at 0.5 m) use the
/// 10 ft values.
///
/// The realisation samples the continuous shaping-filter states exactly at
/// t_k = start_s + k / sample_rate_hz (the states' transition matrix and the exact
/// covariance of the noise they gather over one step; the first state is drawn from
/// the stationary distribution), so the samples have the continuous process's
/// variance and autocorrelation at any sample rate; between samples the value is
/// interpolated linearly.

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <limits>
#include <vector>

namespace beeloop::environment {

/// Parameters of a Dryden turbulence realisation.
struct DrydenSpec {
  /// W_20: mean wind speed at 20 ft (6.096 m), m/s, >= 0; sets sigma_w = 0.1 W_20.
  double w20_mps = 2.0;
  /// Direction the mean wind blows towards, deg, in the X-Y plane from +X towards +Y.
  double azimuth_deg = 0.0;
  /// V: the mean wind at the vehicle, m/s, > 0. It is both the mean wind added by
  /// DrydenTurbulence::WindWorld and the speed the frozen turbulence is advected
  /// past a hovering body with.
  double mean_speed_mps = 1.0;
  /// Height above ground for the low-altitude scales, m, 0..304.8 (1000 ft);
  /// values below 3.048 m (10 ft) are clamped up to 3.048 m.
  double height_m = 0.5;
  /// The turbulence is zero outside [start_s, start_s + duration_s).
  double start_s = 0.0;
  /// > 0; may be +inf.
  double duration_s = std::numeric_limits<double>::infinity();
  /// Seed of the white noise driving the shaping filters.
  std::uint64_t seed = 0;
  /// Rate of the discrete realisation, Hz, > 0.
  double sample_rate_hz = 1000.0;

  /// Overrides, m/s and m: NaN (the default) takes the low-altitude formula;
  /// otherwise a sigma must be finite and >= 0, a length finite and > 0.
  double sigma_u_mps = std::numeric_limits<double>::quiet_NaN();
  double sigma_v_mps = std::numeric_limits<double>::quiet_NaN();
  double sigma_w_mps = std::numeric_limits<double>::quiet_NaN();
  double length_u_m = std::numeric_limits<double>::quiet_NaN();
  double length_v_m = std::numeric_limits<double>::quiet_NaN();
  double length_w_m = std::numeric_limits<double>::quiet_NaN();

  /// Throws std::invalid_argument naming the first bad field.
  void Validate() const;
};

/// The intensities and scale lengths a realisation uses.
struct DrydenParameters {
  double sigma_u_mps = 0.0;
  double sigma_v_mps = 0.0;
  double sigma_w_mps = 0.0;
  double length_u_m = 0.0;
  double length_v_m = 0.0;
  double length_w_m = 0.0;
  /// The height the formulas were evaluated at, m: height_m clamped to 3.048..304.8 m.
  double height_used_m = 0.0;
};

/// One seeded realisation of Dryden turbulence, queried by time.
///
/// Samples are generated on demand in blocks of kBlockSamples from a per-block
/// seed, with the filter state at each block's start kept (5 doubles per block),
/// so any time can be queried in any order and always returns the same value;
/// only a few blocks of samples are held at a time. A query far beyond the
/// furthest one so far first generates every sample up to it.
///
/// Not thread-safe, const methods included (they fill a mutable cache): give each
/// thread its own copy.
///
/// The noise is std::mt19937_64 turned into normal deviates by the Marsaglia polar
/// method written here (not std::normal_distribution, whose algorithm differs
/// between standard libraries): the same spec gives the same bytes with the same
/// math library (std::log, std::sqrt, std::exp).
class DrydenTurbulence final {
 public:
  /// Samples per block of the cache.
  static constexpr std::int64_t kBlockSamples = 4096;

  /// Validates `spec` (std::invalid_argument naming the field).
  explicit DrydenTurbulence(const DrydenSpec& spec);

  /// Turbulence velocity in the world frame (X, Y, Z), m/s; zero outside the window.
  [[nodiscard]] Eigen::Vector3d TurbulenceWorld(double t_s) const;
  /// Mean wind plus turbulence in the world frame, m/s, inside
  /// [start_s, start_s + duration_s); zero (no wind at all) outside.
  [[nodiscard]] Eigen::Vector3d WindWorld(double t_s) const;
  /// The mean wind, mean_speed_mps along azimuth_deg, whatever the time.
  [[nodiscard]] Eigen::Vector3d MeanWindWorld() const { return mean_world_mps_; }
  /// Turbulence as (u, v, w) in mean-wind axes, m/s; zero outside the window.
  [[nodiscard]] Eigen::Vector3d TurbulenceComponents(double t_s) const;
  /// The k-th sample (u, v, w), m/s, at t = start_s + k / sample_rate_hz, k >= 0
  /// (ignores the window's end). Throws std::out_of_range for k < 0.
  [[nodiscard]] Eigen::Vector3d SampleComponents(std::int64_t k) const;

  /// (Phi_u, Phi_v, Phi_w)(omega) of this realisation, (m/s)^2 per rad/s.
  [[nodiscard]] Eigen::Vector3d Spectra(double omega_radps) const;

  /// One-sided longitudinal spectrum, (m/s)^2 per rad/s.
  [[nodiscard]] static double PhiU(double omega_radps, double sigma_mps, double length_m,
                                   double speed_mps);
  /// One-sided lateral spectrum (MIL-F-8785C form), (m/s)^2 per rad/s.
  [[nodiscard]] static double PhiV(double omega_radps, double sigma_mps, double length_m,
                                   double speed_mps);
  /// One-sided vertical spectrum: the lateral form with L_w, sigma_w.
  [[nodiscard]] static double PhiW(double omega_radps, double sigma_mps, double length_m,
                                   double speed_mps);

  /// The low-altitude formulas at `height_m` (clamped to >= 3.048 m) for `w20_mps`.
  [[nodiscard]] static DrydenParameters LowAltitudeParameters(double w20_mps, double height_m);
  /// The formulas with the spec's overrides applied (validates the spec).
  [[nodiscard]] static DrydenParameters Resolve(const DrydenSpec& spec);

  [[nodiscard]] const DrydenSpec& spec() const { return spec_; }
  [[nodiscard]] const DrydenParameters& parameters() const { return params_; }

 private:
  /// Filter state: z_u, then (z1, z2) of the v and of the w filter, each normalised
  /// to unit stationary output variance.
  using State = std::array<double, 5>;
  struct Block {
    std::int64_t index = -1;
    std::uint64_t last_use = 0;
    /// kBlockSamples + 1 samples: the block's own and the first of the next.
    std::vector<Eigen::Vector3d> samples;
  };

  [[nodiscard]] bool InWindow(double t_s) const;
  [[nodiscard]] Eigen::Vector3d ToWorld(const Eigen::Vector3d& uvw) const;
  [[nodiscard]] Eigen::Vector3d Output(const State& z) const;
  /// The cached block `b`, generating it (and the checkpoints before it) if needed.
  const Block& GetBlock(std::int64_t b) const;

  DrydenSpec spec_;
  DrydenParameters params_;
  Eigen::Vector3d mean_world_mps_;
  Eigen::Vector3d along_;   ///< unit u direction in the world
  Eigen::Vector3d across_;  ///< unit v direction in the world
  bool all_zero_ = false;   ///< every sigma is 0: no samples are generated

  // One-step transition and noise factors; u: z' = a z + q n. v, w: z' = a [1 0; tau 1] z
  // + [l11 0; l21 l22] n.
  double a_u_ = 0.0, q_u_ = 0.0;
  double a_v_ = 0.0, tau_v_ = 0.0, l11_v_ = 0.0, l21_v_ = 0.0, l22_v_ = 0.0;
  double a_w_ = 0.0, tau_w_ = 0.0, l11_w_ = 0.0, l21_w_ = 0.0, l22_w_ = 0.0;

  mutable std::vector<State> checkpoints_;  ///< state at the start of block 0, 1, ...
  mutable std::array<Block, 4> cache_;
  mutable std::uint64_t use_counter_ = 0;
};

}  // namespace beeloop::environment
