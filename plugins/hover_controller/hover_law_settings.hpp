#pragma once
// The paper's hover law as its plugins read it from YAML: the K design (pole
// placement or LQR on the hover linearisation), the limits, the flow gains,
// the de-rotation and the attitude source's noise. Shared by hover_controller
// (the law on the host, in double) and board_hover (the law on the bridge
// board, in float), so that the two read one configuration alike.

#include <fmt/format.h>

#include <Eigen/Eigenvalues>
#include <Eigen/SVD>
#include <cmath>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "beeloop/control/flow_state_estimator.hpp"
#include "beeloop/control/hover_controller.hpp"
#include "beeloop/control/pole_placement.hpp"
#include "beeloop/core/plugin.hpp"

namespace beeloop::hover_law {

inline constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

inline constexpr ParamSpec kHoverLawParams[] = {
    {"design", ParamType::kString, "", "\"pole_placement\"", kNaN, kNaN, "pole_placement|lqr",
     "How K is designed on the hover linearisation"},
    {"poles_real", ParamType::kDoubleList, "1/s", "[-4, -4, -3, -3, -6, -6]", kNaN, kNaN, nullptr,
     "Real parts of the six closed-loop poles (pole_placement)"},
    {"poles_imag", ParamType::kDoubleList, "1/s", "[3, -3, 3, -3, 6, -6]", kNaN, kNaN, nullptr,
     "Imaginary parts, in conjugate pairs (pole_placement)"},
    {"pole_scale", ParamType::kDouble, "", "1", 0.05, 20, nullptr,
     "Every pole (real and imaginary parts) times this: one knob for the loop's speed, for "
     "design searches (pole_placement)"},
    {"lqr_q_diag", ParamType::kDoubleList, "", "[]", 0, kNaN, nullptr,
     "Diagonal of Q for [x, x', y, y', psi, psi']; empty = Bryson's-rule defaults (lqr)"},
    {"lqr_r_diag", ParamType::kDoubleList, "", "[]", 0, kNaN, nullptr,
     "Diagonal of R for [F, tau]; empty = defaults (lqr)"},
    {"mass_mg", ParamType::kDouble, "mg", "500", 1, 1e6, nullptr,
     "The controller's model of the vehicle mass (may differ from the plant's)"},
    {"inertia_zz_gmm2", ParamType::kDouble, "g mm^2", "1.31", 1e-6, 1e6, nullptr,
     "The controller's model of I_zz"},
    {"thrust_max_weight_multiple", ParamType::kDouble, "", "2", 1e-3, 100, nullptr,
     "Upper thrust limit as a multiple of m g (paper: 0 < F < 2 F_g)"},
    {"torque_max_Nm", ParamType::kDouble, "N m", "1e-6", 1e-15, 1, nullptr,
     "Torque limit |tau| (paper: 1e-6 N m)"},
    {"flow_gain", ParamType::kString, "", "\"calibrate\"", kNaN, kNaN, "calibrate|config",
     "calibrate: measure G with the framework's 1 m/s pan before each run; config: use the values "
     "below"},
    {"gain_u_px_per_s_per_mps", ParamType::kDouble, "px/s per m/s", "-32", kNaN, kNaN, nullptr,
     "Flow u per m/s along y_b (flow_gain: config)"},
    {"gain_v_px_per_s_per_mps", ParamType::kDouble, "px/s per m/s", "32", kNaN, kNaN, nullptr,
     "Flow v per m/s along x_b (flow_gain: config)"},
    {"derotation", ParamType::kString, "", "\"per_pixel\"", kNaN, kNaN, "per_pixel|calibrated|none",
     "Remove the flow of yaw before reading velocity. per_pixel: subtract psi' x r from each "
     "pixel before the mean (the flow plugin's per-frame rotational response; the calibrated one "
     "for a plugin that has none); calibrated: one gain from the calibration turn; none: the "
     "paper's estimator"},
    {"attitude_noise_std_rad", ParamType::kDouble, "rad", "0", 0, 10, nullptr,
     "Gaussian noise on the measured psi (0: ideal attitude source)"},
    {"attitude_rate_noise_std_radps", ParamType::kDouble, "rad/s", "0", 0, 1000, nullptr,
     "Gaussian noise on the measured psi'"},
    {"attitude_bias_rad", ParamType::kDouble, "rad", "0", -1, 1, nullptr, "Bias on psi"},
    {"attitude_rate_bias_radps", ParamType::kDouble, "rad/s", "0", -100, 100, nullptr,
     "Bias on psi'"},
};

inline Eigen::MatrixXd Diagonal(const std::vector<double>& d) {
  Eigen::VectorXd v(static_cast<Eigen::Index>(d.size()));
  for (std::size_t i = 0; i < d.size(); ++i) v(static_cast<Eigen::Index>(i)) = d[i];
  return v.asDiagonal();
}

inline std::vector<double> Flatten(const Eigen::MatrixXd& m) {
  std::vector<double> out;
  for (Eigen::Index r = 0; r < m.rows(); ++r) {
    for (Eigen::Index c = 0; c < m.cols(); ++c) out.push_back(m(r, c));
  }
  return out;
}

/// 2-norm condition number of the eigenvector matrix of A - B K: how far the
/// closed loop is from normal (1 = orthogonal modes; large = poles sensitive
/// to model error, and transients larger than the poles suggest).
inline double EigenvectorCondition(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B,
                                   const Eigen::MatrixXd& K) {
  const Eigen::EigenSolver<Eigen::MatrixXd> eig(A - B * K);
  const Eigen::JacobiSVD<Eigen::MatrixXcd> svd(eig.eigenvectors());
  const auto& sigma = svd.singularValues();
  return sigma(sigma.size() - 1) > 0 ? sigma(0) / sigma(sigma.size() - 1)
                                     : std::numeric_limits<double>::infinity();
}

enum class Derotation { kPerPixel, kCalibrated, kNone };

/// The law's configuration, read and checked.
struct Settings {
  physics::BodyParameters body;
  std::optional<control::HoverController> controller;
  Eigen::MatrixXd lqr_q, lqr_r;  ///< the LQR weights (empty for pole placement)
  bool calibrate = true;         ///< flow_gain: calibrate
  Derotation derotation = Derotation::kPerPixel;
  control::FlowStateEstimatorConfig estimator;
};

/// Reads kHoverLawParams. Throws ParameterError naming the key.
inline Settings ReadSettings(const ParameterSet& p) {
  Settings s;
  s.body.mass_kg = p.GetDouble("mass_mg") * 1e-6;
  s.body.inertia_zz_kgm2 = p.GetDouble("inertia_zz_gmm2") * 1e-9;
  control::ActuatorLimits limits;
  limits.thrust_max_weight_multiple = p.GetDouble("thrust_max_weight_multiple");
  limits.torque_max_Nm = p.GetDouble("torque_max_Nm");
  if (p.GetChoice<bool>("design", {{"pole_placement", true}, {"lqr", false}})) {
    const auto& re = p.GetDoubleList("poles_real");
    const auto& im = p.GetDoubleList("poles_imag");
    if (re.size() != 6 || im.size() != 6) {
      throw ParameterError("poles_real",
                           fmt::format("expected 6 real and 6 imaginary parts, got {} and {}",
                                       re.size(), im.size()));
    }
    const double scale = p.GetDouble("pole_scale");
    Eigen::VectorXcd poles(6);
    for (int i = 0; i < 6; ++i) poles(i) = {scale * re[i], scale * im[i]};
    try {
      s.controller.emplace(control::HoverController::WithPoles(s.body, poles, limits));
    } catch (const std::exception& e) {
      throw ParameterError("poles_real", e.what());
    }
  } else {
    const auto& q = p.GetDoubleList("lqr_q_diag");
    const auto& r = p.GetDoubleList("lqr_r_diag");
    if (!q.empty() && q.size() != 6) {
      throw ParameterError("lqr_q_diag", fmt::format("expected 6 entries, got {}", q.size()));
    }
    if (!r.empty() && r.size() != 2) {
      throw ParameterError("lqr_r_diag", fmt::format("expected 2 entries, got {}", r.size()));
    }
    const Eigen::MatrixXd Q = q.empty() ? control::DefaultLqrStateWeight() : Diagonal(q);
    const Eigen::MatrixXd R = r.empty() ? control::DefaultLqrInputWeight(s.body) : Diagonal(r);
    s.lqr_q = Q;
    s.lqr_r = R;
    try {
      s.controller.emplace(control::HoverController::WithLqr(s.body, Q, R, limits));
    } catch (const std::exception& e) {
      throw ParameterError("lqr_q_diag", e.what());
    }
  }
  s.calibrate = p.GetChoice<bool>("flow_gain", {{"calibrate", true}, {"config", false}});
  s.derotation = p.GetChoice<Derotation>("derotation", {{"per_pixel", Derotation::kPerPixel},
                                                        {"calibrated", Derotation::kCalibrated},
                                                        {"none", Derotation::kNone}});
  control::FlowStateEstimatorConfig& e = s.estimator;
  e.rotation_u_px_per_rad = 0;
  e.rotation_v_px_per_rad = 0;
  e.gain_u_px_per_m = p.GetDouble("gain_u_px_per_s_per_mps");
  e.gain_v_px_per_m = p.GetDouble("gain_v_px_per_s_per_mps");
  e.attitude_noise_std_rad = p.GetDouble("attitude_noise_std_rad");
  e.attitude_rate_noise_std_radps = p.GetDouble("attitude_rate_noise_std_radps");
  e.attitude_bias_rad = p.GetDouble("attitude_bias_rad");
  e.attitude_rate_bias_radps = p.GetDouble("attitude_rate_bias_radps");
  try {
    e.Validate();
  } catch (const InvalidConfigField& error) {
    // The estimator's field names, as the plugins' parameters spell them.
    const std::string& f = error.field();
    throw ParameterError(f == "gain_u_px_per_m"   ? "gain_u_px_per_s_per_mps"
                         : f == "gain_v_px_per_m" ? "gain_v_px_per_s_per_mps"
                                                  : f,
                         error.what());
  }
  return s;
}

/// The calibration pan's gains into the estimator's configuration.
inline void SetFlowGain(const FlowGain& g, Settings* s) {
  s->estimator.gain_u_px_per_m = g.lateral_px_per_s_per_mps;
  s->estimator.gain_v_px_per_m = g.vertical_px_per_s_per_mps;
  // The calibrated H serves `calibrated`, and `per_pixel` for a flow without a response.
  const bool use_h = s->derotation != Derotation::kNone;
  s->estimator.rotation_u_px_per_rad = use_h ? g.rotation_u_px_per_s_per_radps : 0.0;
  s->estimator.rotation_v_px_per_rad = use_h ? g.rotation_v_px_per_s_per_radps : 0.0;
}

inline FlowGain Gain(const Settings& s) {
  return {s.estimator.gain_u_px_per_m, s.estimator.gain_v_px_per_m,
          s.estimator.rotation_u_px_per_rad, s.estimator.rotation_v_px_per_rad};
}

/// How one tick's flow enters the estimate.
struct TickUpdate {
  bool hold = false;                 ///< no information in the flow: hold the velocity estimate
  bool derotated = false;            ///< the flow's own rotational response is taken out
  double rotation_u_px_per_rad = 0;  ///< the response taken out (either kind)
  double rotation_v_px_per_rad = 0;
  bool calibrated_fallback = false;  ///< per_pixel wanted, the flow had no response
};

/// hover_controller's rule: a flow without confidence is held once a flow with
/// it came; per_pixel takes the flow's response where it has one, else the
/// calibrated gain (counted).
inline TickUpdate DecideUpdate(const Settings& s, const FlowEstimate& f, bool have_flow) {
  TickUpdate t;
  const bool have_response = std::isfinite(f.rotation_x_px_per_s_per_radps);
  if (!(f.confidence > 0) && have_flow) {
    t.hold = true;
  } else if (s.derotation == Derotation::kPerPixel && have_response) {
    t.derotated = true;
    t.rotation_u_px_per_rad = f.rotation_x_px_per_s_per_radps;
    t.rotation_v_px_per_rad = f.rotation_y_px_per_s_per_radps;
  } else {
    t.calibrated_fallback = s.derotation == Derotation::kPerPixel && f.confidence > 0;
    t.rotation_u_px_per_rad = s.estimator.rotation_u_px_per_rad;
    t.rotation_v_px_per_rad = s.estimator.rotation_v_px_per_rad;
  }
  return t;
}

/// The law's metadata: the model, K, the poles and the design.
inline std::vector<MetadataEntry> Metadata(const Settings& s, long long calibrated_fallback_ticks) {
  const auto& c = *s.controller;
  auto poles = [](const Eigen::VectorXcd& v, bool imag) {
    std::vector<double> out;
    for (Eigen::Index i = 0; i < v.size(); ++i) out.push_back(imag ? v(i).imag() : v(i).real());
    return out;
  };
  std::vector<MetadataEntry> m = {
      {"state_order", "[x, xdot, y, ydot, psi, psidot] in body axes", {}, 0, 0},
      {"A", "", Flatten(c.A()), 6, 6},
      {"B", "", Flatten(c.B()), 6, 2},
      {"K", "", Flatten(c.K()), 2, 6},
      {"achieved_poles_real", "", poles(c.achieved_poles(), false), 1, 6},
      {"achieved_poles_imag", "", poles(c.achieved_poles(), true), 1, 6},
      {"thrust_max_N", "", {c.thrust_max_N()}, 1, 1},
      {"eigenvector_condition", "", {EigenvectorCondition(c.A(), c.B(), c.K())}, 1, 1},
      {"derotation",
       s.derotation == Derotation::kPerPixel     ? "per_pixel"
       : s.derotation == Derotation::kCalibrated ? "calibrated"
                                                 : "none",
       {},
       0,
       0},
  };
  if (s.derotation == Derotation::kPerPixel) {
    m.push_back({"derotation_calibrated_fallback_ticks",
                 "",
                 {static_cast<double>(calibrated_fallback_ticks)},
                 1,
                 1});
  }
  if (s.lqr_q.size() > 0) {
    m.push_back({"design", "lqr", {}, 0, 0});
    m.push_back({"Q", "", Flatten(s.lqr_q), 6, 6});
    m.push_back({"R", "", Flatten(s.lqr_r), 2, 2});
  } else {
    m.push_back({"design", "pole_placement", {}, 0, 0});
  }
  if (c.requested_poles().size() > 0) {
    m.push_back({"requested_poles_real", "", poles(c.requested_poles(), false), 1, 6});
    m.push_back({"requested_poles_imag", "", poles(c.requested_poles(), true), 1, 6});
  }
  return m;
}

}  // namespace beeloop::hover_law
