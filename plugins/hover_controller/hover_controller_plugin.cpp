// IController plugin: flow-based state estimate (paper Fig. 8) feeding the
// state-feedback hover controller designed by pole placement or LQR.

#include <fmt/format.h>

#include <Eigen/Eigenvalues>
#include <Eigen/SVD>
#include <cmath>
#include <limits>
#include <optional>

#include "beeloop/control/flow_state_estimator.hpp"
#include "beeloop/control/hover_controller.hpp"
#include "beeloop/control/pole_placement.hpp"
#include "beeloop/core/cost_model.hpp"
#include "beeloop/core/plugin.hpp"

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

constexpr beeloop::ParamSpec kOwnParams[] = {
    {"design", beeloop::ParamType::kString, "", "\"pole_placement\"", kNaN, kNaN,
     "pole_placement|lqr", "How K is designed on the hover linearisation"},
    {"poles_real", beeloop::ParamType::kDoubleList, "1/s", "[-4, -4, -3, -3, -6, -6]", kNaN, kNaN,
     nullptr, "Real parts of the six closed-loop poles (pole_placement)"},
    {"poles_imag", beeloop::ParamType::kDoubleList, "1/s", "[3, -3, 3, -3, 6, -6]", kNaN, kNaN,
     nullptr, "Imaginary parts, in conjugate pairs (pole_placement)"},
    {"pole_scale", beeloop::ParamType::kDouble, "", "1", 0.05, 20, nullptr,
     "Every pole (real and imaginary parts) times this: one knob for the loop's speed, for "
     "design searches (pole_placement)"},
    {"lqr_q_diag", beeloop::ParamType::kDoubleList, "", "[]", 0, kNaN, nullptr,
     "Diagonal of Q for [x, x', y, y', psi, psi']; empty = Bryson's-rule defaults (lqr)"},
    {"lqr_r_diag", beeloop::ParamType::kDoubleList, "", "[]", 0, kNaN, nullptr,
     "Diagonal of R for [F, tau]; empty = defaults (lqr)"},
    {"mass_mg", beeloop::ParamType::kDouble, "mg", "500", 1, 1e6, nullptr,
     "The controller's model of the vehicle mass (may differ from the plant's)"},
    {"inertia_zz_gmm2", beeloop::ParamType::kDouble, "g mm^2", "1.31", 1e-6, 1e6, nullptr,
     "The controller's model of I_zz"},
    {"thrust_max_weight_multiple", beeloop::ParamType::kDouble, "", "2", 1e-3, 100, nullptr,
     "Upper thrust limit as a multiple of m g (paper: 0 < F < 2 F_g)"},
    {"torque_max_Nm", beeloop::ParamType::kDouble, "N m", "1e-6", 1e-15, 1, nullptr,
     "Torque limit |tau| (paper: 1e-6 N m)"},
    {"flow_gain", beeloop::ParamType::kString, "", "\"calibrate\"", kNaN, kNaN, "calibrate|config",
     "calibrate: measure G with the framework's 1 m/s pan before each run; config: use the values "
     "below"},
    {"gain_u_px_per_s_per_mps", beeloop::ParamType::kDouble, "px/s per m/s", "-32", kNaN, kNaN,
     nullptr, "Flow u per m/s along y_b (flow_gain: config)"},
    {"gain_v_px_per_s_per_mps", beeloop::ParamType::kDouble, "px/s per m/s", "32", kNaN, kNaN,
     nullptr, "Flow v per m/s along x_b (flow_gain: config)"},
    {"derotation", beeloop::ParamType::kString, "", "\"per_pixel\"", kNaN, kNaN,
     "per_pixel|calibrated|none",
     "Remove the flow of yaw before reading velocity. per_pixel: subtract psi' x r from each "
     "pixel before the mean (the flow plugin's per-frame rotational response; the calibrated one "
     "for a plugin that has none); calibrated: one gain from the calibration turn; none: the "
     "paper's estimator"},
    {"attitude_noise_std_rad", beeloop::ParamType::kDouble, "rad", "0", 0, 10, nullptr,
     "Gaussian noise on the measured psi (0: ideal attitude source)"},
    {"attitude_rate_noise_std_radps", beeloop::ParamType::kDouble, "rad/s", "0", 0, 1000, nullptr,
     "Gaussian noise on the measured psi'"},
    {"attitude_bias_rad", beeloop::ParamType::kDouble, "rad", "0", -1, 1, nullptr, "Bias on psi"},
    {"attitude_rate_bias_radps", beeloop::ParamType::kDouble, "rad/s", "0", -100, 100, nullptr,
     "Bias on psi'"},
};
constexpr auto kParams = beeloop::JoinParams(kOwnParams, beeloop::kMcuCostParams);

Eigen::MatrixXd Diagonal(const std::vector<double>& d) {
  Eigen::VectorXd v(static_cast<Eigen::Index>(d.size()));
  for (std::size_t i = 0; i < d.size(); ++i) v(static_cast<Eigen::Index>(i)) = d[i];
  return v.asDiagonal();
}

std::vector<double> Flatten(const Eigen::MatrixXd& m) {
  std::vector<double> out;
  for (Eigen::Index r = 0; r < m.rows(); ++r) {
    for (Eigen::Index c = 0; c < m.cols(); ++c) out.push_back(m(r, c));
  }
  return out;
}

/// 2-norm condition number of the eigenvector matrix of A - B K: how far the
/// closed loop is from normal (1 = orthogonal modes; large = poles sensitive
/// to model error, and transients larger than the poles suggest).
double EigenvectorCondition(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B,
                            const Eigen::MatrixXd& K) {
  const Eigen::EigenSolver<Eigen::MatrixXd> eig(A - B * K);
  const Eigen::JacobiSVD<Eigen::MatrixXcd> svd(eig.eigenvectors());
  const auto& sigma = svd.singularValues();
  return sigma(sigma.size() - 1) > 0 ? sigma(0) / sigma(sigma.size() - 1)
                                     : std::numeric_limits<double>::infinity();
}

class HoverControllerPlugin final : public beeloop::IController {
 private:
  void DoConfigure(const beeloop::ParameterSet& p) override {
    lqr_q_.resize(0, 0);
    lqr_r_.resize(0, 0);
    mcu_ = beeloop::ReadMcuEnergyModel(p);
    params_.mass_kg = p.GetDouble("mass_mg") * 1e-6;
    params_.inertia_zz_kgm2 = p.GetDouble("inertia_zz_gmm2") * 1e-9;
    beeloop::control::ActuatorLimits limits;
    limits.thrust_max_weight_multiple = p.GetDouble("thrust_max_weight_multiple");
    limits.torque_max_Nm = p.GetDouble("torque_max_Nm");
    if (p.GetChoice<bool>("design", {{"pole_placement", true}, {"lqr", false}})) {
      const auto& re = p.GetDoubleList("poles_real");
      const auto& im = p.GetDoubleList("poles_imag");
      if (re.size() != 6 || im.size() != 6) {
        throw beeloop::ParameterError(
            "poles_real", fmt::format("expected 6 real and 6 imaginary parts, got {} and {}",
                                      re.size(), im.size()));
      }
      const double scale = p.GetDouble("pole_scale");
      Eigen::VectorXcd poles(6);
      for (int i = 0; i < 6; ++i) poles(i) = {scale * re[i], scale * im[i]};
      try {
        controller_.emplace(beeloop::control::HoverController::WithPoles(params_, poles, limits));
      } catch (const std::exception& e) {
        throw beeloop::ParameterError("poles_real", e.what());
      }
    } else {
      const auto& q = p.GetDoubleList("lqr_q_diag");
      const auto& r = p.GetDoubleList("lqr_r_diag");
      if (!q.empty() && q.size() != 6) {
        throw beeloop::ParameterError("lqr_q_diag",
                                      fmt::format("expected 6 entries, got {}", q.size()));
      }
      if (!r.empty() && r.size() != 2) {
        throw beeloop::ParameterError("lqr_r_diag",
                                      fmt::format("expected 2 entries, got {}", r.size()));
      }
      const Eigen::MatrixXd Q = q.empty() ? beeloop::control::DefaultLqrStateWeight() : Diagonal(q);
      const Eigen::MatrixXd R =
          r.empty() ? beeloop::control::DefaultLqrInputWeight(params_) : Diagonal(r);
      lqr_q_ = Q;
      lqr_r_ = R;
      try {
        controller_.emplace(beeloop::control::HoverController::WithLqr(params_, Q, R, limits));
      } catch (const std::exception& e) {
        throw beeloop::ParameterError("lqr_q_diag", e.what());
      }
    }
    calibrate_ = p.GetChoice<bool>("flow_gain", {{"calibrate", true}, {"config", false}});
    derotation_ = p.GetChoice<Derotation>("derotation", {{"per_pixel", Derotation::kPerPixel},
                                                         {"calibrated", Derotation::kCalibrated},
                                                         {"none", Derotation::kNone}});
    estimator_config_.rotation_u_px_per_rad = 0;
    estimator_config_.rotation_v_px_per_rad = 0;
    estimator_config_.gain_u_px_per_m = p.GetDouble("gain_u_px_per_s_per_mps");
    estimator_config_.gain_v_px_per_m = p.GetDouble("gain_v_px_per_s_per_mps");
    estimator_config_.attitude_noise_std_rad = p.GetDouble("attitude_noise_std_rad");
    estimator_config_.attitude_rate_noise_std_radps = p.GetDouble("attitude_rate_noise_std_radps");
    estimator_config_.attitude_bias_rad = p.GetDouble("attitude_bias_rad");
    estimator_config_.attitude_rate_bias_radps = p.GetDouble("attitude_rate_bias_radps");
    try {
      estimator_config_.Validate();
    } catch (const beeloop::InvalidConfigField& e) {
      // The estimator's field names, as this plugin's parameters spell them.
      const std::string& f = e.field();
      throw beeloop::ParameterError(f == "gain_u_px_per_m"   ? "gain_u_px_per_s_per_mps"
                                    : f == "gain_v_px_per_m" ? "gain_v_px_per_s_per_mps"
                                                             : f,
                                    e.what());
    }
  }
  bool DoWantsFlowGainCalibration() const override { return calibrate_; }
  void DoSetFlowGain(const beeloop::FlowGain& g) override {
    estimator_config_.gain_u_px_per_m = g.lateral_px_per_s_per_mps;
    estimator_config_.gain_v_px_per_m = g.vertical_px_per_s_per_mps;
    // The calibrated H serves `calibrated`, and `per_pixel` for a flow without a response.
    const bool use_h = derotation_ != Derotation::kNone;
    estimator_config_.rotation_u_px_per_rad = use_h ? g.rotation_u_px_per_s_per_radps : 0.0;
    estimator_config_.rotation_v_px_per_rad = use_h ? g.rotation_v_px_per_s_per_radps : 0.0;
  }
  std::optional<beeloop::FlowGain> DoGain() const override {
    return beeloop::FlowGain{estimator_config_.gain_u_px_per_m, estimator_config_.gain_v_px_per_m,
                             estimator_config_.rotation_u_px_per_rad,
                             estimator_config_.rotation_v_px_per_rad};
  }
  void DoStart() override {
    beeloop::control::FlowStateEstimatorConfig c = estimator_config_;
    c.seed = context().seed;
    estimator_.emplace(c);
    estimate_.setZero();
    calibrated_fallback_ticks_ = 0;
    have_flow_ = false;
  }
  beeloop::Command DoStep(const beeloop::ControlInput& in) override {
    const beeloop::FlowEstimate& f = in.flow;
    const bool have_response = std::isfinite(f.rotation_x_px_per_s_per_radps);
    if (!(f.confidence > 0) && have_flow_) {
      // No information in this flow (a blind or textureless frame): hold the
      // velocity estimate rather than read zero motion. Before the first flow
      // with confidence there is nothing to hold, and the estimate reads it.
      estimate_ =
          estimator_->Hold(in.period_s, in.attitude.PlanarPsi(), in.attitude.PlanarPsidot());
    } else if (derotation_ == Derotation::kPerPixel && have_response) {
      estimate_ = estimator_->UpdateDerotated(f.flow_x_px_per_s, f.flow_y_px_per_s,
                                              f.rotation_x_px_per_s_per_radps,
                                              f.rotation_y_px_per_s_per_radps, in.period_s,
                                              in.attitude.PlanarPsi(), in.attitude.PlanarPsidot());
    } else {
      // A flow with confidence has a response unless its plugin computes none:
      // those ticks fall back to the calibrated gain, and metadata counts them.
      if (derotation_ == Derotation::kPerPixel && f.confidence > 0) ++calibrated_fallback_ticks_;
      estimate_ = estimator_->Update(f.flow_x_px_per_s, f.flow_y_px_per_s, in.period_s,
                                     in.attitude.PlanarPsi(), in.attitude.PlanarPsidot());
    }
    have_flow_ = have_flow_ || f.confidence > 0;
    const auto u = controller_->Compute(estimate_);
    // The paper's law (Fig. 8): thrust and the torque about z_b; none about x_b or y_b.
    return beeloop::Command::Planar(u.thrust_N, u.torque_Nm);
  }
  std::string DoCheckPlant(beeloop::PlantMotion motion) const override {
    if (motion == beeloop::PlantMotion::kPlanar) return {};
    return "hover_controller is the paper's planar law (thrust and the torque about z_b, "
           "designed on eqs. 1-3); for a 6-DOF body use controller.plugin: rigid_hover";
  }
  beeloop::CommandLimits DoLimits() const override {
    constexpr double kInf = std::numeric_limits<double>::infinity();
    return {controller_->limits().thrust_min_N,
            controller_->thrust_max_N(),
            {kInf, kInf, controller_->limits().torque_max_Nm}};
  }
  beeloop::StateEstimate DoEstimate() const override {
    using namespace beeloop::control;
    return {estimate_(kX),    estimate_(kXDot), estimate_(kY),
            estimate_(kYDot), estimate_(kPsi),  estimate_(kPsiDot)};
  }
  /// Operations per tick, counted (docs/cost-models.md): flow to velocity and
  /// de-rotation 8, the estimate's integration 12, u = -K x 24, limits and
  /// gravity 8, the body-to-world rotation with its sine and cosine 28.
  static constexpr double kOperationsPerTick = 80;
  /// Runs on the flow slot's microcontroller (mass and static power counted
  /// there): only its arithmetic.
  beeloop::CostEstimate DoCost() const override {
    return {0, mcu_.Power_mW(kOperationsPerTick / context().loop_period_s)};
  }
  std::vector<beeloop::MetadataEntry> DoMetadata() const override {
    const auto& c = *controller_;
    auto poles = [](const Eigen::VectorXcd& v, bool imag) {
      std::vector<double> out;
      for (Eigen::Index i = 0; i < v.size(); ++i) out.push_back(imag ? v(i).imag() : v(i).real());
      return out;
    };
    std::vector<beeloop::MetadataEntry> m = {
        {"state_order", "[x, xdot, y, ydot, psi, psidot] in body axes", {}, 0, 0},
        {"A", "", Flatten(c.A()), 6, 6},
        {"B", "", Flatten(c.B()), 6, 2},
        {"K", "", Flatten(c.K()), 2, 6},
        {"achieved_poles_real", "", poles(c.achieved_poles(), false), 1, 6},
        {"achieved_poles_imag", "", poles(c.achieved_poles(), true), 1, 6},
        {"thrust_max_N", "", {c.thrust_max_N()}, 1, 1},
        {"eigenvector_condition", "", {EigenvectorCondition(c.A(), c.B(), c.K())}, 1, 1},
        {"derotation",
         derotation_ == Derotation::kPerPixel     ? "per_pixel"
         : derotation_ == Derotation::kCalibrated ? "calibrated"
                                                  : "none",
         {},
         0,
         0},
    };
    if (derotation_ == Derotation::kPerPixel) {
      m.push_back({"derotation_calibrated_fallback_ticks",
                   "",
                   {static_cast<double>(calibrated_fallback_ticks_)},
                   1,
                   1});
    }
    if (lqr_q_.size() > 0) {
      m.push_back({"design", "lqr", {}, 0, 0});
      m.push_back({"Q", "", Flatten(lqr_q_), 6, 6});
      m.push_back({"R", "", Flatten(lqr_r_), 2, 2});
    } else {
      m.push_back({"design", "pole_placement", {}, 0, 0});
    }
    if (c.requested_poles().size() > 0) {
      m.push_back({"requested_poles_real", "", poles(c.requested_poles(), false), 1, 6});
      m.push_back({"requested_poles_imag", "", poles(c.requested_poles(), true), 1, 6});
    }
    return m;
  }

  beeloop::physics::BodyParameters params_;
  std::optional<beeloop::control::HoverController> controller_;
  Eigen::MatrixXd lqr_q_, lqr_r_;  ///< the LQR weights (empty for pole placement)
  beeloop::control::FlowStateEstimatorConfig estimator_config_;
  std::optional<beeloop::control::FlowStateEstimator> estimator_;
  beeloop::control::HoverState estimate_ = beeloop::control::HoverState::Zero();
  bool calibrate_ = true;
  enum class Derotation { kPerPixel, kCalibrated, kNone };
  Derotation derotation_ = Derotation::kPerPixel;
  long long calibrated_fallback_ticks_ = 0;
  bool have_flow_ = false;  ///< a flow with confidence came since Start: one to hold
  beeloop::McuEnergyModel mcu_;
};
BEELOOP_REGISTER_CLASS(beeloop::IController, HoverControllerPlugin, "hover_controller",
                       "Flow-based state estimate + pole-placement/LQR hover (paper Fig. 8)",
                       kParams)

}  // namespace
