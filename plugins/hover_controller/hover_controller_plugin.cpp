// IController plugin: flow-based state estimate (paper Fig. 8) feeding the
// state-feedback hover controller designed by pole placement or LQR.

#include <cmath>
#include <limits>
#include <optional>

#include "beeloop/control/flow_state_estimator.hpp"
#include "beeloop/control/hover_controller.hpp"
#include "beeloop/core/cost_model.hpp"
#include "beeloop/core/measured_instructions.hpp"
#include "beeloop/core/plugin.hpp"
#include "hover_law_settings.hpp"

namespace {

namespace hl = beeloop::hover_law;
constexpr auto kParams = beeloop::JoinParams(hl::kHoverLawParams, beeloop::kMcuCostParams);

class HoverControllerPlugin final : public beeloop::IController {
 private:
  void DoConfigure(const beeloop::ParameterSet& p) override {
    mcu_ = beeloop::ReadMcuEnergyModel(p);
    settings_ = hl::ReadSettings(p);
  }
  bool DoWantsFlowGainCalibration() const override { return settings_.calibrate; }
  void DoSetFlowGain(const beeloop::FlowGain& g) override { hl::SetFlowGain(g, &settings_); }
  std::optional<beeloop::FlowGain> DoGain() const override { return hl::Gain(settings_); }
  void DoStart() override {
    beeloop::control::FlowStateEstimatorConfig c = settings_.estimator;
    c.seed = context().seed;
    estimator_.emplace(c);
    estimate_.setZero();
    calibrated_fallback_ticks_ = 0;
    have_flow_ = false;
  }
  beeloop::Command DoStep(const beeloop::ControlInput& in) override {
    const beeloop::FlowEstimate& f = in.flow;
    const hl::TickUpdate t = hl::DecideUpdate(settings_, f, have_flow_);
    const double psi = in.attitude.PlanarPsi();
    const double psidot = in.attitude.PlanarPsidot();
    if (t.hold) {
      // No information in this flow (a blind or textureless frame): hold the
      // velocity estimate rather than read zero motion. Before the first flow
      // with confidence there is nothing to hold, and the estimate reads it.
      estimate_ = estimator_->Hold(in.period_s, psi, psidot);
    } else if (t.derotated) {
      estimate_ =
          estimator_->UpdateDerotated(f.flow_x_px_per_s, f.flow_y_px_per_s, t.rotation_u_px_per_rad,
                                      t.rotation_v_px_per_rad, in.period_s, psi, psidot);
    } else {
      // A flow with confidence has a response unless its plugin computes none:
      // those ticks fall back to the calibrated gain, and metadata counts them.
      if (t.calibrated_fallback) ++calibrated_fallback_ticks_;
      estimate_ =
          estimator_->Update(f.flow_x_px_per_s, f.flow_y_px_per_s, in.period_s, psi, psidot);
    }
    have_flow_ = have_flow_ || f.confidence > 0;
    const auto u = settings_.controller->Compute(estimate_);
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
    const auto& c = *settings_.controller;
    return {c.limits().thrust_min_N, c.thrust_max_N(), {kInf, kInf, c.limits().torque_max_Nm}};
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
    // Priced as the ARM binary's measured step (cost_basis: instructions).
    const double per_op = beeloop::kHoverLawInstructionsPerOperation;
    return {0, mcu_.ForCode(per_op).Power_mW(kOperationsPerTick / context().loop_period_s)};
  }
  std::vector<beeloop::MetadataEntry> DoMetadata() const override {
    return hl::Metadata(settings_, calibrated_fallback_ticks_);
  }

  hl::Settings settings_;
  std::optional<beeloop::control::FlowStateEstimator> estimator_;
  beeloop::control::HoverState estimate_ = beeloop::control::HoverState::Zero();
  long long calibrated_fallback_ticks_ = 0;
  bool have_flow_ = false;  ///< a flow with confidence came since Start: one to hold
  beeloop::McuEnergyModel mcu_;
};
BEELOOP_REGISTER_CLASS(beeloop::IController, HoverControllerPlugin, "hover_controller",
                       "Flow-based state estimate + pole-placement/LQR hover (paper Fig. 8)",
                       kParams)

}  // namespace
