#pragma once
#include "beeloop/core/component.hpp"

namespace beeloop {

/// The vehicle's body dynamics, integrated at the plant step.
class IPlant : public Component {
 public:
  static constexpr const char* kSlot = "plant";

  /// Advance the state by dt_s (> 0) under a command held over the step and
  /// the wind. Returns the status after the step; once it is not kOk the run
  /// ends. DoStep reports a non-ok status with SetStatus.
  PlantStatus Step(double dt_s, const Command& command, const Wind& wind);

  /// True state (valid from Start on; Start sets the configured initial state).
  [[nodiscard]] BodyState State() const { return DoState(); }
  /// Pose of the sensor mounted on the body.
  [[nodiscard]] Pose SensorPose() const { return DoSensorPose(); }
  /// Status of the last step, with a readable reason when it is not kOk.
  [[nodiscard]] PlantStatus Status() const { return status_; }
  [[nodiscard]] const std::string& StatusMessage() const { return status_message_; }

 protected:
  void SetStatus(PlantStatus status, std::string message) {
    status_ = status;
    status_message_ = std::move(message);
  }

 private:
  virtual void DoStep(double dt_s, const Command& command, const Wind& wind) = 0;
  virtual BodyState DoState() const = 0;
  virtual Pose DoSensorPose() const = 0;
  void ResetInterfaceState() final { SetStatus(PlantStatus::kOk, {}); }

  PlantStatus status_ = PlantStatus::kOk;
  std::string status_message_;
};

}  // namespace beeloop
