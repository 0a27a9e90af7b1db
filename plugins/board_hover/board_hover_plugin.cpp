// IController plugin: the paper's hover law (Fig. 8) computed on the
// FireflySmall bridge board in single precision (firmware/hover_law.hpp).
// The host designs K from the same keys as hover_controller (the swap is
// `controller.plugin: board_hover`), sends it with the limits and the flow
// gains, and each tick sends the flow and the attitude; the board answers
// with the command and its estimate. The attitude source's noise is drawn
// here, as hover_controller draws it, and sent as the measured attitude.
// Lost answers follow the sensor link's rules: counted by kind, the last
// command held, the run ended after max_consecutive_losses in a row.

#include <fmt/format.h>

#include <array>
#include <cmath>
#include <limits>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "beeloop/control/flow_state_estimator.hpp"
#include "beeloop/core/measured_instructions.hpp"
#include "beeloop/core/plugin.hpp"
#include "beeloop/firmware/hover_law.hpp"
#include "beeloop/hardware/board_answers.hpp"
#include "beeloop/hardware/board_params.hpp"
#include "beeloop/hardware/hardware_error.hpp"
#include "beeloop/hardware/shared_board.hpp"
#include "hover_law_settings.hpp"

namespace {

namespace fw = beeloop::firmware;
namespace hw = beeloop::hardware;
namespace hl = beeloop::hover_law;

constexpr beeloop::ParamSpec kBoardParams[] = {
    {"command_timeout_s", beeloop::ParamType::kDouble, "s", "0.05", 0.001, 10, nullptr,
     "Longest wait for a tick's command before it counts as lost"},
    {"max_consecutive_losses", beeloop::ParamType::kInt, "", "10", 0, 100000, nullptr,
     "Lost commands in a row that end the run (the last command is held over shorter gaps)"},
    {"emulator.bit_flip_rate", beeloop::ParamType::kDouble, "", "0", 0, 1, nullptr,
     "Emulated link: probability a byte from the board has a bit flipped"},
};
constexpr auto kParams = beeloop::JoinParams(hl::kHoverLawParams, kBoardParams,
                                             hw::kBoardLinkParams, hw::kBoardCostParams);

class BoardHoverPlugin final : public beeloop::IController {
 private:
  void DoConfigure(const beeloop::ParameterSet& p) override {
    Close();
    settings_ = hl::ReadSettings(p);
    endpoint_ = hw::ReadBoardEndpoint(p);
    endpoint_.faults.bit_flip_rate = p.GetDouble("emulator.bit_flip_rate");
    command_timeout_s_ = p.GetDouble("command_timeout_s");
    energy_ = hw::ReadBoardEnergy(p);
    max_consecutive_losses_ = p.GetInt("max_consecutive_losses");
  }
  bool DoWantsFlowGainCalibration() const override { return settings_.calibrate; }
  void DoSetFlowGain(const beeloop::FlowGain& g) override {
    hl::SetFlowGain(g, &settings_);
    if (board_) SendLaw();  // a gain measured mid-run goes to the board at once
  }
  std::optional<beeloop::FlowGain> DoGain() const override { return hl::Gain(settings_); }

  /// K, the limits and the flow gains, in single precision.
  void SendLaw() {
    const auto& c = *settings_.controller;
    fw::HoverLawConfig law;
    for (int r = 0; r < 2; ++r) {
      for (int j = 0; j < 6; ++j) law.k[r][j] = static_cast<float>(c.K()(r, j));
    }
    law.thrust_hover_N = static_cast<float>(settings_.body.WeightN());
    law.thrust_min_N = static_cast<float>(c.limits().thrust_min_N);
    law.thrust_max_N = static_cast<float>(c.thrust_max_N());
    law.torque_max_Nm = static_cast<float>(c.limits().torque_max_Nm);
    law.gain_u_px_per_m = static_cast<float>(settings_.estimator.gain_u_px_per_m);
    law.gain_v_px_per_m = static_cast<float>(settings_.estimator.gain_v_px_per_m);
    board_->link().SetControl(law, endpoint_.connect_timeout_s);
  }

  void DoStart() override {
    Close();
    stats_ = {};
    try {
      hw::BoardEndpoint endpoint = endpoint_;
      endpoint.faults.seed = context().seed ^ 0x9E3779B97F4A7C15ull;  // not board_flow's draws
      board_ = hw::SharedBoard::Open(endpoint);
      board_name_ = board_->identify().board;
      board_key_ = board_->key();
      SendLaw();
    } catch (const std::exception& e) {
      Close();
      throw beeloop::Error(fmt::format("{} controller: {}", name(), e.what()));
    }
    rng_.seed(context().seed);
    estimate_ = {};
    last_ = beeloop::Command::Planar(settings_.body.WeightN(), 0.0);
    have_flow_ = false;
    calibrated_fallback_ticks_ = 0;
    answers_ = hw::BoardAnswers("commands", max_consecutive_losses_);
  }
  void DoStop() override { Close(); }
  void Close() {
    stats_ = LiveStats();  // for the metadata, written after Stop
    board_.reset();
  }
  /// The link's counts now, or as they were when it closed.
  hw::LinkStats LiveStats() const {
    if (!board_) return stats_;
    try {
      return board_->link().stats();
    } catch (const hw::HardwareError&) {
      return stats_;  // the sensor that owned the link closed it first
    }
  }

  beeloop::Command DoStep(const beeloop::ControlInput& in) override {
    const beeloop::FlowEstimate& f = in.flow;
    const hl::TickUpdate t = hl::DecideUpdate(settings_, f, have_flow_);
    if (t.calibrated_fallback) ++calibrated_fallback_ticks_;
    have_flow_ = have_flow_ || f.confidence > 0;
    // The attitude source as hover_controller's estimator reads it: two draws a
    // tick, psi then psi', whether or not the noise is on.
    const beeloop::control::FlowStateEstimatorConfig& e = settings_.estimator;
    const double n_psi = beeloop::control::StandardNormal(rng_);
    const double n_rate = beeloop::control::StandardNormal(rng_);
    fw::HoverLawInput input;
    input.flags = t.hold ? fw::kControlHold : 0;
    input.period_s = static_cast<float>(in.period_s);
    input.flow_u_px_per_s = static_cast<float>(f.flow_x_px_per_s);
    input.flow_v_px_per_s = static_cast<float>(f.flow_y_px_per_s);
    input.rotation_u_px_per_rad = static_cast<float>(t.rotation_u_px_per_rad);
    input.rotation_v_px_per_rad = static_cast<float>(t.rotation_v_px_per_rad);
    input.psi_rad = static_cast<float>(in.attitude.PlanarPsi() + e.attitude_bias_rad +
                                       e.attitude_noise_std_rad * n_psi);
    input.psidot_radps =
        static_cast<float>(in.attitude.PlanarPsidot() + e.attitude_rate_bias_radps +
                           e.attitude_rate_noise_std_radps * n_rate);
    fw::CommandPayload answer;
    beeloop::FrameLoss loss = beeloop::FrameLoss::kNone;
    try {
      hw::FireflyLink& link = board_->link();
      (void)link.SendControlStep(input);
      loss = link.ReceiveCommand(&answer, command_timeout_s_);
    } catch (const hw::HardwareError& error) {
      throw beeloop::Error(
          fmt::format("{} controller at t = {} s: {}", name(), in.time_s, error.what()));
    }
    if (loss != beeloop::FrameLoss::kNone) {
      answers_.Lost(loss, fmt::format("{} controller", name()), in.time_s);
      return last_;
    }
    answers_.Answered(answer.compute_us, answer.cycles,
                      (answer.flags & fw::kCommandCountsInstructions) != 0, true, energy_);
    for (int i = 0; i < 6; ++i) estimate_[static_cast<std::size_t>(i)] = answer.estimate[i];
    last_ = beeloop::Command::Planar(answer.thrust_N, answer.torque_Nm);
    return last_;
  }

  std::string DoCheckPlant(beeloop::PlantMotion motion) const override {
    if (motion == beeloop::PlantMotion::kPlanar) return {};
    return "board_hover is the paper's planar law on the bridge board (thrust and the torque "
           "about z_b); for a 6-DOF body use controller.plugin: rigid_hover";
  }
  beeloop::CommandLimits DoLimits() const override {
    constexpr double kInf = std::numeric_limits<double>::infinity();
    const auto& c = *settings_.controller;
    return {c.limits().thrust_min_N, c.thrust_max_N(), {kInf, kInf, c.limits().torque_max_Nm}};
  }
  beeloop::StateEstimate DoEstimate() const override {
    return {estimate_[0], estimate_[1], estimate_[2], estimate_[3], estimate_[4], estimate_[5]};
  }

  /// loss: why this tick's command is held (FrameLoss codes, 0: none);
  /// compute_us and cycles: the step's cost on the board (NaN when lost or not counted).
  std::vector<std::string> DoRecordColumns() const override {
    return hw::BoardAnswers::RecordColumns();
  }
  void DoRecordValues(std::vector<double>* out) const override { answers_.RecordValues(out); }

  /// Core cycles per step: the board's count, or the measured model's.
  [[nodiscard]] double CyclesPerStep() const {
    const double counted = answers_.MeanCycles();
    return std::isnan(counted) ? energy_.Cycles(beeloop::kHoverLawInstructionsPerStep, true)
                               : counted;
  }
  /// On the flow slot's microcontroller (its mass and static power counted
  /// there): only its cycles at the loop rate.
  beeloop::CostEstimate DoCost() const override {
    const double cycles_per_s = CyclesPerStep() / context().loop_period_s;
    return {0, energy_.Power_mW(cycles_per_s)};
  }
  std::vector<beeloop::MetadataEntry> DoMetadata() const override {
    std::vector<beeloop::MetadataEntry> m = hl::Metadata(settings_, calibrated_fallback_ticks_);
    m.push_back({"cycles_per_step", "", {CyclesPerStep()}, 1, 1});
    m.push_back({"board", board_name_, {}, 0, 0});
    m.push_back({"board_link", board_key_, {}, 0, 0});
    m.push_back({"precision", "float32 on the board", {}, 0, 0});
    answers_.AppendMetadata(&m);
    const hw::LinkStats s = LiveStats();
    m.push_back({"commands", "", {static_cast<double>(s.commands)}, 1, 1});
    // Flows over the same link: board_flow's, when both slots name this board.
    m.push_back({"link_flows", "", {static_cast<double>(s.flows)}, 1, 1});
    return m;
  }

  hl::Settings settings_;
  hw::BoardEndpoint endpoint_;
  double command_timeout_s_ = 0.05;
  std::int64_t max_consecutive_losses_ = 10;
  std::shared_ptr<hw::SharedBoard> board_;
  hw::LinkStats stats_;
  std::string board_name_;  ///< for the metadata, written after Stop
  std::string board_key_;
  std::mt19937_64 rng_;
  std::array<double, 6> estimate_{};
  beeloop::Command last_;
  bool have_flow_ = false;
  long long calibrated_fallback_ticks_ = 0;
  hw::BoardAnswers answers_;
  hw::BoardEnergy energy_;
};

}  // namespace

BEELOOP_REGISTER_CLASS(beeloop::IController, BoardHoverPlugin, "board_hover",
                       "The paper's hover law computed on the bridge board (float32), K "
                       "designed as hover_controller's",
                       kParams)
