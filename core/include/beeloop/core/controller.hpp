#pragma once
#include <optional>
#include <string>

#include "beeloop/core/component.hpp"

namespace beeloop {

/// State estimation and control: flow and attitude in, actuator command out.
class IController : public Component {
 public:
  static constexpr const char* kSlot = "controller";

  /// One control update. The command is held (zero-order hold) until the next
  /// one; the framework applies it after the configured latency.
  [[nodiscard]] Command Step(const ControlInput& input);

  /// The estimate behind the last command, for recording.
  [[nodiscard]] StateEstimate Estimate() const { return DoEstimate(); }

  /// Whether the framework should measure the flow gain G before the run (the
  /// paper's calibration pan) and hand it over with SetFlowGain.
  [[nodiscard]] bool WantsFlowGainCalibration() const { return DoWantsFlowGainCalibration(); }
  /// Called between Configure and Start when WantsFlowGainCalibration().
  void SetFlowGain(const FlowGain& gain);
  /// The gain in use (from calibration or config); empty if not applicable.
  [[nodiscard]] std::optional<FlowGain> Gain() const { return DoGain(); }
  /// The range the controller clamps its command to, after Configure. The
  /// scheduler reports the fraction of ticks at a limit (metrics.json); a
  /// controller that does not clamp keeps the default (unbounded).
  [[nodiscard]] CommandLimits Limits() const { return DoLimits(); }
  /// Empty when this controller can fly a plant of `motion`; otherwise why
  /// not and what to use instead. Asked after Configure, before any run (so
  /// `beeloop validate` reports it); the default flies both.
  [[nodiscard]] std::string CheckPlant(PlantMotion motion) const { return DoCheckPlant(motion); }

 private:
  virtual Command DoStep(const ControlInput& input) = 0;
  virtual StateEstimate DoEstimate() const = 0;
  virtual bool DoWantsFlowGainCalibration() const { return false; }
  virtual void DoSetFlowGain(const FlowGain& /*gain*/) {}
  virtual std::optional<FlowGain> DoGain() const { return std::nullopt; }
  virtual CommandLimits DoLimits() const { return {}; }
  virtual std::string DoCheckPlant(PlantMotion /*motion*/) const { return {}; }
};

}  // namespace beeloop
