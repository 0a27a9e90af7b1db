#pragma once
#include "beeloop/core/component.hpp"

namespace beeloop {

/// The wind over a plant step, wherever the integrator asks for it: world
/// frame, m/s, at a time within the step and a body state (a stage of a
/// Runge-Kutta scheme has its own of both). In a run it is the environment's
/// WindAt; ConstantWind holds one value (tests, simple tools).
class WindField {
 public:
  virtual ~WindField() = default;
  [[nodiscard]] virtual Wind At(double time_s, const BodyState& body) const = 0;
};

/// The same wind everywhere and always.
class ConstantWind final : public WindField {
 public:
  explicit ConstantWind(const Wind& wind = {}) : wind_(wind) {}
  [[nodiscard]] Wind At(double /*time_s*/, const BodyState& /*body*/) const override {
    return wind_;
  }

 private:
  Wind wind_;
};

/// The vehicle's body dynamics, integrated at the plant step.
class IPlant : public Component {
 public:
  static constexpr const char* kSlot = "plant";

  /// Advance the state from time_s by dt_s (> 0) under a command held over
  /// the step, in the wind. An integrator evaluates the wind at each of its
  /// stages (time and state), so that a higher-order scheme keeps its order
  /// under a gust that varies within the step. Returns the status after the
  /// step; once it is not kOk the run ends. DoStep reports a non-ok status
  /// with SetStatus.
  PlantStatus Step(double time_s, double dt_s, const Command& command, const WindField& wind);
  /// A step in a wind that is the same over it.
  PlantStatus Step(double time_s, double dt_s, const Command& command, const Wind& wind) {
    return Step(time_s, dt_s, command, ConstantWind(wind));
  }

  /// True state (valid from Start on; Start sets the configured initial state).
  [[nodiscard]] BodyState State() const { return DoState(); }
  /// Pose of the sensor mounted on the body.
  [[nodiscard]] Pose SensorPose() const { return DoSensorPose(); }
  /// The motion the plant models, after Configure: kPlanar (the default, the
  /// paper's body) or kSixDof. The framework asks the controller whether it can
  /// fly it before any run (IController::CheckPlant).
  [[nodiscard]] PlantMotion Motion() const { return DoMotion(); }
  /// Status of the last step, with a readable reason when it is not kOk.
  [[nodiscard]] PlantStatus Status() const { return status_; }
  [[nodiscard]] const std::string& StatusMessage() const { return status_message_; }

 protected:
  void SetStatus(PlantStatus status, std::string message) {
    status_ = status;
    status_message_ = std::move(message);
  }

 private:
  virtual void DoStep(double time_s, double dt_s, const Command& command,
                      const WindField& wind) = 0;
  virtual BodyState DoState() const = 0;
  virtual Pose DoSensorPose() const = 0;
  virtual PlantMotion DoMotion() const { return PlantMotion::kPlanar; }
  void ResetInterfaceState() final { SetStatus(PlantStatus::kOk, {}); }

  PlantStatus status_ = PlantStatus::kOk;
  std::string status_message_;
};

}  // namespace beeloop
