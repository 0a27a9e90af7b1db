#include "beeloop/environment/dryden.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <complex>
#include <cstdint>
#include <cstdio>
#include <functional>
#include <limits>
#include <string>
#include <utility>
#include <vector>

namespace beeloop::environment {
namespace {

using ::testing::HasSubstr;
using ::testing::ThrowsMessage;

constexpr double kPi = 3.14159265358979323846;

// The spectra written out again from MIL-F-8785C (one-sided, rad/s), independently of
// the implementation.
double RefPhiU(double w, double sigma, double l, double v) {
  return sigma * sigma * 2.0 * l / (kPi * v) / (1.0 + (l * w / v) * (l * w / v));
}
double RefPhiV(double w, double sigma, double l, double v) {
  const double x = l * w / v;
  return sigma * sigma * l / (kPi * v) * (1.0 + 3.0 * x * x) / ((1.0 + x * x) * (1.0 + x * x));
}

// The spec of the statistical tests: lengths chosen so that the time constants
// T = L / V (0.1, 0.15, 0.07 s) are short against the record and the spectra's knees
// (1 / (2 pi T): 1.6, 1.1, 2.3 Hz) lie well inside the Welch estimate's range.
DrydenSpec StatisticsSpec(double sample_rate_hz) {
  DrydenSpec s;
  s.mean_speed_mps = 10.0;
  s.sigma_u_mps = 0.4;
  s.sigma_v_mps = 0.3;
  s.sigma_w_mps = 0.2;
  s.length_u_m = 1.0;
  s.length_v_m = 1.5;
  s.length_w_m = 0.7;
  s.seed = 20240611;
  s.sample_rate_hz = sample_rate_hz;
  return s;
}

// ---- A small radix-2 FFT and a Welch estimator (Hann window, 50 % overlap). ----

void Fft(std::vector<std::complex<double>>& a) {
  const std::size_t n = a.size();
  for (std::size_t i = 1, j = 0; i < n; ++i) {
    std::size_t bit = n >> 1;
    for (; j & bit; bit >>= 1) j ^= bit;
    j ^= bit;
    if (i < j) std::swap(a[i], a[j]);
  }
  for (std::size_t len = 2; len <= n; len <<= 1) {
    const double ang = -2.0 * kPi / static_cast<double>(len);
    std::vector<std::complex<double>> tw(len / 2);
    for (std::size_t k = 0; k < len / 2; ++k) {
      tw[k] = std::polar(1.0, ang * static_cast<double>(k));
    }
    for (std::size_t i = 0; i < n; i += len) {
      for (std::size_t k = 0; k < len / 2; ++k) {
        const std::complex<double> t = tw[k] * a[i + k + len / 2];
        a[i + k + len / 2] = a[i + k] - t;
        a[i + k] += t;
      }
    }
  }
}

// One-sided PSD in (m/s)^2 per Hz, bins j = 0..n/2 at f = j fs / n.
class Welch {
 public:
  Welch(std::size_t n, double fs) : n_(n), fs_(fs), window_(n), psd_(n / 2 + 1, 0.0) {
    for (std::size_t i = 0; i < n; ++i) {
      window_[i] =
          0.5 * (1.0 - std::cos(2.0 * kPi * static_cast<double>(i) / static_cast<double>(n)));
      window_power_ += window_[i] * window_[i];
    }
  }
  void Add(const std::vector<double>& segment) {
    std::vector<std::complex<double>> a(n_);
    for (std::size_t i = 0; i < n_; ++i) a[i] = segment[i] * window_[i];
    Fft(a);
    for (std::size_t j = 1; j < n_ / 2; ++j)
      psd_[j] += 2.0 * std::norm(a[j]) / (fs_ * window_power_);
    ++segments_;
  }
  [[nodiscard]] double Psd(std::size_t j) const { return psd_[j] / static_cast<double>(segments_); }
  [[nodiscard]] int segments() const { return segments_; }

 private:
  std::size_t n_;
  double fs_;
  std::vector<double> window_;
  double window_power_ = 0.0;
  std::vector<double> psd_;
  int segments_ = 0;
};

// ---- One long realisation, analysed once for the variance and spectrum tests. ----

constexpr double kLongRateHz = 1000.0;
constexpr std::int64_t kLongSamples = 3'000'000;  // 3000 s
constexpr std::size_t kSegment = 16384;           // 16.4 s, df = 0.061 Hz

struct LongRun {
  std::array<double, 3> variance{};
  std::array<Welch, 3> welch{Welch(kSegment, kLongRateHz), Welch(kSegment, kLongRateHz),
                             Welch(kSegment, kLongRateHz)};
};

const LongRun& GetLongRun() {
  static const LongRun run = [] {
    LongRun r;
    const DrydenTurbulence turbulence(StatisticsSpec(kLongRateHz));
    std::array<double, 3> sum{}, sum2{};
    std::array<std::vector<double>, 3> buf;
    for (auto& b : buf) b.assign(kSegment, 0.0);
    const std::size_t half = kSegment / 2;
    std::size_t filled = 0;
    for (std::int64_t k = 0; k < kLongSamples; ++k) {
      const Eigen::Vector3d y = turbulence.SampleComponents(k);
      for (int c = 0; c < 3; ++c) {
        sum[c] += y[c];
        sum2[c] += y[c] * y[c];
        buf[c][filled] = y[c];
      }
      if (++filled == kSegment) {
        for (int c = 0; c < 3; ++c) {
          r.welch[c].Add(buf[c]);
          std::copy(buf[c].begin() + half, buf[c].end(), buf[c].begin());
        }
        filled = half;
      }
    }
    const auto n = static_cast<double>(kLongSamples);
    for (int c = 0; c < 3; ++c) r.variance[c] = sum2[c] / n - (sum[c] / n) * (sum[c] / n);
    return r;
  }();
  return run;
}

TEST(DrydenTest, VarianceOfALongRealisationIsSigmaSquared) {
  // The relative standard deviation of a variance estimate over D seconds is
  // sqrt(2 integral rho^2 / D): integral rho_u^2 = T_u for the first-order u filter and
  // 5 T / 8 for the lateral form (rho = exp(-s) (1 - s / 2)), i.e. 0.82 %, 0.79 % and
  // 0.54 % here: the 5 % bound is more than 6 standard deviations.
  const LongRun& run = GetLongRun();
  const std::array<double, 3> sigma{0.4, 0.3, 0.2};
  for (int c = 0; c < 3; ++c) {
    const double rel = run.variance[c] / (sigma[c] * sigma[c]) - 1.0;
    std::printf("component %d: variance %.6g, sigma^2 %.6g, relative error %+.4f\n", c,
                run.variance[c], sigma[c] * sigma[c], rel);
    EXPECT_LT(std::abs(rel), 0.05) << "component " << c;
  }
}

TEST(DrydenTest, WelchSpectrumFollowsDrydenInEveryOctave) {
  // Octave bands from 8 bins (0.49 Hz) up to a quarter of the sample rate (250 Hz).
  // The reference is the analytic spectrum of the sampled sequence: the continuous
  // one-sided Phi folded at the Nyquist frequency, G(f) = sum_m 2 pi Phi(2 pi |f + m fs|)
  // in (m/s)^2 per Hz (the folded images add 23 % at fs / 4 for a spectrum falling as
  // f^-2, under 0.3 % below 20 Hz). 365 segments: about 5.5 % scatter per bin and,
  // with Hann's correlation between neighbouring bins, about 3 % in the lowest band
  // (8 bins) and less above, so 15 % is 5 standard deviations or more.
  const LongRun& run = GetLongRun();
  const DrydenSpec s = StatisticsSpec(kLongRateHz);
  const double fs = kLongRateHz;
  const double df = fs / static_cast<double>(kSegment);
  const std::array<std::function<double(double)>, 3> phi{
      [&](double w) { return RefPhiU(w, s.sigma_u_mps, s.length_u_m, s.mean_speed_mps); },
      [&](double w) { return RefPhiV(w, s.sigma_v_mps, s.length_v_m, s.mean_speed_mps); },
      [&](double w) { return RefPhiV(w, s.sigma_w_mps, s.length_w_m, s.mean_speed_mps); }};
  double worst = 0.0;
  double worst_unfolded = 0.0;
  for (int c = 0; c < 3; ++c) {
    EXPECT_EQ(run.welch[c].segments(), 365);
    for (std::size_t lo = 8; lo < kSegment / 4; lo *= 2) {
      double est = 0.0, ref = 0.0, ref_unfolded = 0.0;
      for (std::size_t j = lo; j < 2 * lo; ++j) {
        const double f = static_cast<double>(j) * df;
        est += run.welch[c].Psd(j);
        const double g = 2.0 * kPi * phi[c](2.0 * kPi * f);
        ref_unfolded += g;
        double folded = g;
        for (int m = 1; m <= 400; ++m) {
          folded +=
              2.0 * kPi * (phi[c](2.0 * kPi * (m * fs + f)) + phi[c](2.0 * kPi * (m * fs - f)));
        }
        ref += folded;
      }
      const double rel = est / ref - 1.0;
      std::printf("component %d, %7.3f-%7.3f Hz: Welch / Dryden - 1 = %+.4f (unfolded %+.4f)\n", c,
                  static_cast<double>(lo) * df, static_cast<double>(2 * lo) * df, rel,
                  est / ref_unfolded - 1.0);
      EXPECT_LT(std::abs(rel), 0.15) << "component " << c << " band from bin " << lo;
      worst = std::max(worst, std::abs(rel));
      if (static_cast<double>(2 * lo) * df <= 20.0) {
        // Well below Nyquist the plain continuous spectrum holds as well.
        EXPECT_LT(std::abs(est / ref_unfolded - 1.0), 0.15) << "component " << c << " bin " << lo;
        worst_unfolded = std::max(worst_unfolded, std::abs(est / ref_unfolded - 1.0));
      }
    }
  }
  std::printf("worst octave band: %.4f (against the unfolded spectrum below 20 Hz: %.4f)\n", worst,
              worst_unfolded);
}

// The exact discretisation: at low sample rates (4, 1 and 0.2 samples per u time
// constant at 40, 10 and 2 Hz) the variance and the autocorrelation at the sample lags are still
// the continuous process's, rho_u(s) = exp(-s), rho_v(s) = rho_w(s) = exp(-s) (1 - s / 2), s = tau
// V / L.
TEST(DrydenTest, LowSampleRatesKeepVarianceAndAutocorrelation) {
  double worst_rho = 0.0;
  for (double fs : {40.0, 10.0, 2.0}) {
    const DrydenSpec s = StatisticsSpec(fs);
    const DrydenTurbulence turbulence(s);
    // 3000 s, and at least 100 000 samples: at 2 Hz they are nearly independent and
    // the variance's scatter is sqrt(2 / n) = 0.45 %.
    const auto n = std::max<std::int64_t>(static_cast<std::int64_t>(3000.0 * fs), 100'000);
    std::array<std::vector<double>, 3> y;
    for (std::int64_t k = 0; k < n; ++k) {
      const Eigen::Vector3d v = turbulence.SampleComponents(k);
      for (int c = 0; c < 3; ++c) y[c].push_back(v[c]);
    }
    const std::array<double, 3> sigma{s.sigma_u_mps, s.sigma_v_mps, s.sigma_w_mps};
    const std::array<double, 3> length{s.length_u_m, s.length_v_m, s.length_w_m};
    for (int c = 0; c < 3; ++c) {
      double var = 0.0;
      for (double x : y[c]) var += x * x;
      var /= static_cast<double>(n);
      std::printf("fs %g Hz, component %d: variance / sigma^2 - 1 = %+.4f\n", fs, c,
                  var / (sigma[c] * sigma[c]) - 1.0);
      EXPECT_LT(std::abs(var / (sigma[c] * sigma[c]) - 1.0), 0.05) << "fs " << fs << " c " << c;
      for (int lag : {1, 2, 4}) {
        double r = 0.0;
        for (std::int64_t k = 0; k + lag < n; ++k) r += y[c][k] * y[c][k + lag];
        r /= static_cast<double>(n - lag) * var;
        const double sl = lag / fs * s.mean_speed_mps / length[c];
        const double expected = c == 0 ? std::exp(-sl) : std::exp(-sl) * (1.0 - sl / 2.0);
        EXPECT_NEAR(r, expected, 0.03) << "fs " << fs << " c " << c << " lag " << lag;
        worst_rho = std::max(worst_rho, std::abs(r - expected));
      }
    }
  }
  std::printf("worst autocorrelation error: %.4f\n", worst_rho);
}

// The first sample is drawn from the stationary distribution (no start-up transient):
// over 2000 seeds its variance is sigma^2, scatter sqrt(2 / 2000) = 3.2 %.
TEST(DrydenTest, FirstSampleIsStationary) {
  DrydenSpec s = StatisticsSpec(1000.0);
  std::array<double, 3> sum2{};
  const int seeds = 2000;
  for (int i = 0; i < seeds; ++i) {
    s.seed = static_cast<std::uint64_t>(i);
    const Eigen::Vector3d y = DrydenTurbulence(s).SampleComponents(0);
    for (int c = 0; c < 3; ++c) sum2[c] += y[c] * y[c];
  }
  const std::array<double, 3> sigma{s.sigma_u_mps, s.sigma_v_mps, s.sigma_w_mps};
  for (int c = 0; c < 3; ++c) {
    EXPECT_NEAR(sum2[c] / seeds / (sigma[c] * sigma[c]), 1.0, 0.15) << "component " << c;
  }
}

TEST(DrydenTest, SpectraIntegrateToSigmaSquaredAndMatchTheFormulas) {
  const double v = 3.0;
  for (double l : {0.5, 3.048, 23.05}) {
    for (int c = 0; c < 3; ++c) {
      const auto phi = [&](double w) {
        if (c == 0) return DrydenTurbulence::PhiU(w, 0.7, l, v);
        if (c == 1) return DrydenTurbulence::PhiV(w, 0.7, l, v);
        return DrydenTurbulence::PhiW(w, 0.7, l, v);
      };
      // omega = (V / L) tan(theta): Simpson over theta in [0, pi / 2] (at pi / 2 the
      // integrand tends to a finite limit; tan of the double nearest pi / 2 is 1.6e16).
      const int n = 20000;
      const double h = (kPi / 2.0) / n;
      double sum = 0.0;
      for (int i = 0; i <= n; ++i) {
        const double th = i * h;
        const double f = phi(v / l * std::tan(th)) * v / l / (std::cos(th) * std::cos(th));
        sum += f * (i == 0 || i == n ? 1.0 : (i % 2 == 1 ? 4.0 : 2.0));
      }
      EXPECT_NEAR(sum * h / 3.0, 0.49, 1e-9) << "L " << l << " c " << c;
      for (double w : {0.0, 0.1, 1.0, 10.0, 100.0}) {
        const double ref = c == 0 ? RefPhiU(w, 0.7, l, v) : RefPhiV(w, 0.7, l, v);
        EXPECT_NEAR(phi(w), ref, 1e-14 * ref) << "L " << l << " w " << w;
      }
    }
  }
}

// ---- The low-altitude scales. ----

// Expected figures computed separately (Python) from the formulas, h in feet.
TEST(DrydenTest, LowAltitudeFormulas) {
  struct Row {
    double h_m, l_u_m, l_w_m, sigma_u_over_w;
  };
  for (const Row& r :
       {Row{3.048, 23.05480061, 3.048, 1.962978167}, Row{30.48, 153.9756133, 30.48, 1.715848713},
        Row{152.4, 287.9315177, 152.4, 1.236236076}}) {
    const DrydenParameters p = DrydenTurbulence::LowAltitudeParameters(10.0, r.h_m);
    EXPECT_NEAR(p.length_u_m, r.l_u_m, 1e-7) << r.h_m;
    EXPECT_NEAR(p.length_v_m, r.l_u_m, 1e-7) << r.h_m;
    EXPECT_NEAR(p.length_w_m, r.l_w_m, 1e-12) << r.h_m;
    EXPECT_NEAR(p.sigma_w_mps, 1.0, 1e-15) << r.h_m;
    EXPECT_NEAR(p.sigma_u_mps, r.sigma_u_over_w, 1e-9) << r.h_m;
    EXPECT_NEAR(p.sigma_v_mps, r.sigma_u_over_w, 1e-9) << r.h_m;
    EXPECT_DOUBLE_EQ(p.height_used_m, r.h_m);
  }
}

TEST(DrydenTest, HeightsBelowTenFeetUseTheTenFootScales) {
  DrydenSpec at_10ft;
  at_10ft.height_m = 3.048;
  const DrydenParameters ref = DrydenTurbulence::Resolve(at_10ft);
  for (double h : {0.5, 0.0, 3.0}) {
    DrydenSpec s;
    s.height_m = h;
    const DrydenParameters p = DrydenTurbulence::Resolve(s);
    EXPECT_EQ(p.sigma_u_mps, ref.sigma_u_mps) << h;
    EXPECT_EQ(p.sigma_v_mps, ref.sigma_v_mps) << h;
    EXPECT_EQ(p.sigma_w_mps, ref.sigma_w_mps) << h;
    EXPECT_EQ(p.length_u_m, ref.length_u_m) << h;
    EXPECT_EQ(p.length_v_m, ref.length_v_m) << h;
    EXPECT_EQ(p.length_w_m, ref.length_w_m) << h;
    EXPECT_EQ(p.height_used_m, 3.048) << h;
    const DrydenTurbulence a(s), b(at_10ft);
    for (double t : {0.0, 0.3, 7.77}) EXPECT_EQ(a.WindWorld(t), b.WindWorld(t)) << h << " " << t;
  }
  // The default spec is the bee's: 0.5 m, W_20 = 2 m/s.
  const DrydenParameters p = DrydenTurbulence::Resolve(DrydenSpec{});
  EXPECT_NEAR(p.sigma_w_mps, 0.2, 1e-15);
  EXPECT_NEAR(p.sigma_u_mps, 0.2 * 1.962978167, 1e-9);
  EXPECT_NEAR(p.length_u_m, 23.05480061, 1e-7);
  EXPECT_NEAR(p.length_w_m, 3.048, 1e-12);
}

TEST(DrydenTest, OverridesReplaceOnlyTheirOwnFields) {
  DrydenSpec s;
  s.w20_mps = 10.0;
  s.height_m = 30.48;
  s.sigma_v_mps = 0.25;
  s.length_w_m = 2.0;
  const DrydenParameters p = DrydenTurbulence::Resolve(s);
  EXPECT_NEAR(p.sigma_u_mps, 1.715848713, 1e-9);
  EXPECT_EQ(p.sigma_v_mps, 0.25);
  EXPECT_NEAR(p.sigma_w_mps, 1.0, 1e-15);
  EXPECT_NEAR(p.length_u_m, 153.9756133, 1e-7);
  EXPECT_NEAR(p.length_v_m, 153.9756133, 1e-7);
  EXPECT_EQ(p.length_w_m, 2.0);
  // With every value overridden the height may lie above the low-altitude model.
  DrydenSpec all = StatisticsSpec(100.0);
  all.height_m = 1000.0;
  EXPECT_NO_THROW(all.Validate());
}

// ---- Determinism, window, mean wind, frames. ----

TEST(DrydenTest, SameSeedGivesTheSameBytesInAnyQueryOrder) {
  DrydenSpec s;
  s.seed = 7;
  const DrydenTurbulence forward(s);
  std::vector<double> times;
  for (int i = 0; i < 4000; ++i) times.push_back(0.01 * i + 0.0003 * (i % 7));  // 0..40 s
  std::vector<Eigen::Vector3d> expected;
  for (double t : times) expected.push_back(forward.WindWorld(t));

  // Backwards, from a fresh object: every block is reached far ahead first.
  const DrydenTurbulence backward(s);
  for (std::size_t i = times.size(); i-- > 0;) {
    const Eigen::Vector3d w = backward.WindWorld(times[i]);
    for (int c = 0; c < 3; ++c) ASSERT_EQ(w[c], expected[i][c]) << "t " << times[i];
  }
  // RK4-like: stages within each step, and jumps back over many blocks.
  const DrydenTurbulence rk4(s);
  for (std::size_t i = 0; i + 1 < times.size(); ++i) {
    (void)rk4.WindWorld(times[i + 1]);
    (void)rk4.WindWorld(0.5 * (times[i] + times[i + 1]));
    if (i % 500 == 499) (void)rk4.WindWorld(0.0);
    const Eigen::Vector3d w = rk4.WindWorld(times[i]);
    for (int c = 0; c < 3; ++c) ASSERT_EQ(w[c], expected[i][c]) << "t " << times[i];
  }
  // A copy carries on identically.
  const DrydenTurbulence copy = forward;
  EXPECT_EQ(copy.WindWorld(12.345), forward.WindWorld(12.345));
}

TEST(DrydenTest, DifferentSeedsDiffer) {
  DrydenSpec a, b;
  a.seed = 1;
  b.seed = 2;
  const DrydenTurbulence ta(a), tb(b);
  int same = 0;
  for (int i = 0; i < 1000; ++i) {
    const double t = 0.05 * i;
    for (int c = 0; c < 3; ++c) same += ta.TurbulenceWorld(t)[c] == tb.TurbulenceWorld(t)[c];
  }
  EXPECT_EQ(same, 0);
}

TEST(DrydenTest, ZeroOutsideTheWindow) {
  DrydenSpec s;
  s.start_s = 2.0;
  s.duration_s = 3.0;
  const DrydenTurbulence t(s);
  for (double time : {-1.0, 0.0, 1.999, 5.0, 5.001, 100.0}) {
    EXPECT_EQ(t.WindWorld(time), Eigen::Vector3d::Zero()) << time;
    EXPECT_EQ(t.TurbulenceWorld(time), Eigen::Vector3d::Zero()) << time;
  }
  EXPECT_EQ(t.WindWorld(std::numeric_limits<double>::quiet_NaN()), Eigen::Vector3d::Zero());
  for (double time : {2.0, 3.3, 4.999}) {
    EXPECT_GT(t.TurbulenceWorld(time).norm(), 0.0) << time;
    EXPECT_EQ(t.WindWorld(time), t.MeanWindWorld() + t.TurbulenceWorld(time)) << time;
  }
  // The realisation starts at start_s: its first sample is the value there.
  EXPECT_EQ(t.TurbulenceComponents(2.0), t.SampleComponents(0));
  // An unbounded window.
  s.duration_s = std::numeric_limits<double>::infinity();
  EXPECT_GT(DrydenTurbulence(s).TurbulenceWorld(1000.0).norm(), 0.0);
}

TEST(DrydenTest, ZeroIntensityGivesTheMeanWindAlongTheAzimuth) {
  for (double az : {0.0, 30.0, 90.0, -135.0}) {
    DrydenSpec s;
    s.w20_mps = 0.0;
    s.azimuth_deg = az;
    s.mean_speed_mps = 1.5;
    const DrydenTurbulence t(s);
    const double a = az * kPi / 180.0;
    for (double time : {0.0, 0.5, 10.0}) {
      const Eigen::Vector3d w = t.WindWorld(time);
      EXPECT_NEAR(w.x(), 1.5 * std::cos(a), 1e-15) << az;
      EXPECT_NEAR(w.y(), 1.5 * std::sin(a), 1e-15) << az;
      EXPECT_EQ(w.z(), 0.0) << az;
      EXPECT_EQ(t.TurbulenceWorld(time), Eigen::Vector3d::Zero());
    }
  }
}

TEST(DrydenTest, ComponentsMapToTheWorldAxes) {
  for (double az : {0.0, 90.0, 30.0}) {
    DrydenSpec s;
    s.azimuth_deg = az;
    const DrydenTurbulence t(s);
    const double a = az * kPi / 180.0;
    for (double time : {0.1, 1.7, 4.2}) {
      const Eigen::Vector3d uvw = t.TurbulenceComponents(time);
      const Eigen::Vector3d world = t.TurbulenceWorld(time);
      // u along the mean wind, v 90 deg to its left (about +Z), w up.
      EXPECT_NEAR(world.x(), uvw.x() * std::cos(a) - uvw.y() * std::sin(a), 1e-14);
      EXPECT_NEAR(world.y(), uvw.x() * std::sin(a) + uvw.y() * std::cos(a), 1e-14);
      EXPECT_EQ(world.z(), uvw.z());
    }
  }
}

TEST(DrydenTest, InterpolatesLinearlyBetweenSamples) {
  DrydenSpec s;
  s.sample_rate_hz = 100.0;
  s.start_s = 1.0;
  const DrydenTurbulence t(s);
  for (std::int64_t k : {0, 1, 57, 4095, 4096, 9000}) {
    const Eigen::Vector3d a = t.SampleComponents(k);
    const Eigen::Vector3d b = t.SampleComponents(k + 1);
    const double tk = 1.0 + static_cast<double>(k) / 100.0;
    EXPECT_LT((t.TurbulenceComponents(tk) - a).norm(), 1e-9) << k;
    EXPECT_LT((t.TurbulenceComponents(tk + 0.0025) - (0.75 * a + 0.25 * b)).norm(), 1e-9) << k;
  }
  EXPECT_THROW((void)t.SampleComponents(-1), std::out_of_range);
}

TEST(DrydenTest, ValidateNamesTheBadField) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  const std::vector<std::pair<std::string, std::function<void(DrydenSpec&)>>> cases{
      {"w20_mps", [](DrydenSpec& s) { s.w20_mps = -1.0; }},
      {"w20_mps", [&](DrydenSpec& s) { s.w20_mps = nan; }},
      {"azimuth_deg", [&](DrydenSpec& s) { s.azimuth_deg = inf; }},
      {"mean_speed_mps", [](DrydenSpec& s) { s.mean_speed_mps = 0.0; }},
      {"mean_speed_mps", [&](DrydenSpec& s) { s.mean_speed_mps = nan; }},
      {"height_m", [](DrydenSpec& s) { s.height_m = -0.1; }},
      {"height_m", [](DrydenSpec& s) { s.height_m = 305.0; }},
      {"start_s", [&](DrydenSpec& s) { s.start_s = nan; }},
      {"duration_s", [](DrydenSpec& s) { s.duration_s = 0.0; }},
      {"duration_s", [&](DrydenSpec& s) { s.duration_s = nan; }},
      {"sample_rate_hz", [](DrydenSpec& s) { s.sample_rate_hz = 0.0; }},
      {"sample_rate_hz", [&](DrydenSpec& s) { s.sample_rate_hz = inf; }},
      {"sigma_u_mps", [](DrydenSpec& s) { s.sigma_u_mps = -0.1; }},
      {"sigma_v_mps", [&](DrydenSpec& s) { s.sigma_v_mps = inf; }},
      {"sigma_w_mps", [](DrydenSpec& s) { s.sigma_w_mps = -1.0; }},
      {"length_u_m", [](DrydenSpec& s) { s.length_u_m = 0.0; }},
      {"length_v_m", [](DrydenSpec& s) { s.length_v_m = -2.0; }},
      {"length_w_m", [&](DrydenSpec& s) { s.length_w_m = inf; }},
  };
  EXPECT_NO_THROW(DrydenSpec{}.Validate());
  for (const auto& [field, mutate] : cases) {
    DrydenSpec s;
    mutate(s);
    EXPECT_THAT([&] { s.Validate(); }, ThrowsMessage<std::invalid_argument>(HasSubstr(field)))
        << field;
    EXPECT_THAT([&] { DrydenTurbulence t(s); },
                ThrowsMessage<std::invalid_argument>(HasSubstr(field)))
        << field;
  }
}

}  // namespace
}  // namespace beeloop::environment
