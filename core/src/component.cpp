#include "beeloop/core/component.hpp"

#include <fmt/format.h>

#include <cmath>
#include <limits>

#include "beeloop/core/controller.hpp"
#include "beeloop/core/environment.hpp"
#include "beeloop/core/flow.hpp"
#include "beeloop/core/imu.hpp"
#include "beeloop/core/plant.hpp"
#include "beeloop/core/sensor.hpp"
#include "monotonic_clock.hpp"

namespace beeloop {

const char* ToString(LifecycleState state) {
  switch (state) {
    case LifecycleState::kUnconfigured:
      return "unconfigured";
    case LifecycleState::kConfigured:
      return "configured";
    case LifecycleState::kRunning:
      return "running";
    case LifecycleState::kStopped:
      return "stopped";
    case LifecycleState::kError:
      return "error";
  }
  return "unknown";
}

void Component::Configure(const ParameterSet& params) {
  if (state_ == LifecycleState::kRunning) {
    throw LifecycleError(fmt::format("{}: Configure called while running; Stop it first", name_));
  }
  try {
    DoConfigure(params);
  } catch (...) {
    state_ = LifecycleState::kError;
    throw;
  }
  state_ = LifecycleState::kConfigured;
}

void Component::Start(const RunContext& context) {
  if (state_ != LifecycleState::kConfigured && state_ != LifecycleState::kStopped) {
    throw LifecycleError(fmt::format(
        "{}: Start called in state '{}'; expected configured or stopped", name_, ToString(state_)));
  }
  if (!(context.loop_period_s > 0) || !(context.plant_step_s > 0)) {
    throw LifecycleError(fmt::format("{}: Start needs positive periods, got loop {} s, plant {} s",
                                     name_, context.loop_period_s, context.plant_step_s));
  }
  context_ = context;
  ResetInterfaceState();
  try {
    DoStart();
  } catch (...) {
    state_ = LifecycleState::kError;
    throw;
  }
  state_ = LifecycleState::kRunning;
  started_ = true;
}

void Component::Stop() {
  // A component that failed mid-run still gets DoStop, so it can release
  // hardware; one that never started has nothing to stop.
  if (state_ != LifecycleState::kRunning && !(state_ == LifecycleState::kError && started_)) return;
  started_ = false;
  try {
    DoStop();
  } catch (...) {
    state_ = LifecycleState::kError;
    throw;
  }
  state_ = LifecycleState::kStopped;
}

void Component::RequireRunning(const char* method) const {
  if (state_ != LifecycleState::kRunning) {
    throw LifecycleError(fmt::format("{}: {} called in state '{}'; expected running", name_, method,
                                     ToString(state_)));
  }
}

void Component::Fail() {
  state_ = LifecycleState::kError;
  throw;
}

// ---- interface wrappers: argument checks live here, once ----

namespace {

/// A pose's position must be finite and its orientation a unit quaternion (to 1e-9).
void CheckPose(const char* where, const Pose& pose) {
  const Quaternion& q = pose.orientation;
  const double norm = q.Norm();
  if (!IsFinite(pose.position_world_m) || !std::isfinite(norm) || std::abs(norm - 1) > 1e-9) {
    throw std::invalid_argument(fmt::format(
        "{}: expected a finite position and a unit orientation quaternion, found position ({}, "
        "{}, {}) m, orientation ({}, {}, {}, {}) of norm {}{}",
        where, pose.position_world_m.x, pose.position_world_m.y, pose.position_world_m.z, q.w, q.x,
        q.y, q.z, norm,
        norm == 0 || (q.x == 0 && q.y == 0 && q.z == 0)
            ? " (0.x's Pose{x, y, z, psi} now sets the quaternion's w to psi: write "
              "Pose::Planar(x, y, z, psi))"
            : ""));
  }
}

}  // namespace

Wind IEnvironment::WindAt(double time_s, const BodyState& body) {
  RequireRunning("WindAt");
  try {
    Wind wind = DoWindAt(time_s, body);
    if (!IsFinite(wind.velocity_world_mps)) {
      throw Error(fmt::format("{}: wind at t = {} s is not finite", name(), time_s));
    }
    return wind;
  } catch (...) {
    Fail();
  }
}

void IEnvironment::Render(const CameraSpec& camera, const Pose& pose, Image* rgb_out) {
  RequireRunning("Render");
  if (rgb_out == nullptr) throw std::invalid_argument("IEnvironment::Render: rgb_out is null");
  CheckPose("IEnvironment::Render", pose);
  if (camera.width_px <= 0 || camera.height_px <= 0 || camera.supersample < 1 ||
      camera.supersample > kMaxSupersample ||
      !(camera.fov_deg >= kMinFovDeg && camera.fov_deg <= kMaxFovDeg)) {
    throw std::invalid_argument(fmt::format(
        "IEnvironment::Render: expected positive size, supersample in [1, {}] and fov in [{}, {}] "
        "deg, got {}x{} px, supersample {}, fov {} deg",
        kMaxSupersample, kMinFovDeg, kMaxFovDeg, camera.width_px, camera.height_px,
        camera.supersample, camera.fov_deg));
  }
  // The output check is inside the try: a plugin that breaks its contract is
  // in the error state like one that throws.
  try {
    const double start = detail::MonotonicNow();
    DoRender(camera, pose, rgb_out);
    detail::ThreadRenderSeconds() += detail::MonotonicNow() - start;
    if (rgb_out->width() != camera.width_px || rgb_out->height() != camera.height_px ||
        rgb_out->channels() != 3) {
      throw Error(fmt::format("{}: Render returned a {}x{}x{} image, expected {}x{}x3", name(),
                              rgb_out->width(), rgb_out->height(), rgb_out->channels(),
                              camera.width_px, camera.height_px));
    }
  } catch (...) {
    Fail();
  }
}

void ISensor::Capture(double time_s, const Pose& pose, IEnvironment& environment,
                      SensorFrame* frame) {
  RequireRunning("Capture");
  if (frame == nullptr) throw std::invalid_argument("ISensor::Capture: frame is null");
  CheckPose("ISensor::Capture", pose);
  frame->exposure_time_s = std::numeric_limits<double>::quiet_NaN();
  frame->fresh = true;
  frame->loss = FrameLoss::kNone;
  frame->blind = false;
  frame->image_on_device = false;
  try {
    DoCapture(time_s, pose, environment, frame);
    if (frame->fresh) {
      frame->loss = FrameLoss::kNone;
    } else if (frame->loss == FrameLoss::kNone) {
      frame->loss = FrameLoss::kOther;
    }
    if (frame->image.channels() != 1 || frame->image.empty()) {
      throw Error(fmt::format("{}: Capture returned no 1-channel image", name()));
    }
    const auto pixels = static_cast<std::size_t>(frame->image.width()) * frame->image.height();
    if (!frame->response.empty() && frame->response.size() != pixels) {
      throw Error(fmt::format("{}: Capture returned a response of {} values for a {}x{} image",
                              name(), frame->response.size(), frame->image.width(),
                              frame->image.height()));
    }
  } catch (...) {
    Fail();
  }
  frame->time_s = time_s;
  // The attitude the frame was taken at (a gyro's reading); the scheduler adds the rates.
  frame->attitude = {pose.orientation, Attitude::Unknown().angular_velocity_radps,
                     pose.planar_psi_rad};
}

FlowEstimate IFlow::Step(const SensorFrame& frame) {
  RequireRunning("Step");
  if (frame.image.empty() || frame.image.channels() != 1) {
    throw std::invalid_argument(
        fmt::format("{}: Step expects a non-empty 1-channel frame", name()));
  }
  if (frame.fresh && frame.image_on_device && !DoTakesFramesOnDevice()) {
    throw Error(fmt::format(
        "{} flow at t = {} s: the sensor's frame stayed on its device (board_flow's "
        "frame_every above 1 sends the pixels of every Nth frame only); this plugin computes "
        "flow from pixels: use flow.plugin board_flow on the sensor's board, or frame_every 1",
        name(), frame.time_s));
  }
  FlowEstimate estimate;
  try {
    estimate = DoStep(frame);
  } catch (...) {
    Fail();
  }
  if (!std::isfinite(estimate.flow_x_px_per_s) || !std::isfinite(estimate.flow_y_px_per_s) ||
      !std::isfinite(estimate.confidence)) {
    // The contract is "never NaN": a plugin that breaks it gets zero confidence, not a crash.
    estimate.flow_x_px_per_s = 0;
    estimate.flow_y_px_per_s = 0;
    estimate.confidence = 0;
    estimate.valid_pixels = 0;
  }
  if (!std::isfinite(estimate.rotation_x_px_per_s_per_radps) ||
      !std::isfinite(estimate.rotation_y_px_per_s_per_radps) || estimate.confidence == 0) {
    // A rotational response is both components or none, and none without a flow.
    estimate.rotation_x_px_per_s_per_radps = std::numeric_limits<double>::quiet_NaN();
    estimate.rotation_y_px_per_s_per_radps = std::numeric_limits<double>::quiet_NaN();
  }
  // A fitted value and its sigma come together, finite, or not at all, per axis.
  const auto pair_or_none = [&](Vec3& value, Vec3& sigma) {
    for (auto [v, s] : {std::pair{&value.x, &sigma.x}, std::pair{&value.y, &sigma.y},
                        std::pair{&value.z, &sigma.z}}) {
      if (!std::isfinite(*v) || !std::isfinite(*s) || estimate.confidence == 0) {
        *v = *s = std::numeric_limits<double>::quiet_NaN();
      }
    }
  };
  pair_or_none(estimate.rate_radps, estimate.rate_sigma_radps);
  pair_or_none(estimate.translation_over_depth_per_s, estimate.translation_sigma_per_s);
  estimate.time_s = frame.time_s;
  return estimate;
}

Attitude IImu::Read(double time_s, double period_s, const BodyState& truth) {
  RequireRunning("Read");
  try {
    const Attitude a = DoRead(time_s, period_s, truth);
    // All NaN is a source that measures nothing (`none`): the scheduler then
    // takes the attitude from the flow's fitted rates. Anything between is a fault.
    const bool nothing =
        std::isnan(a.orientation.w) && std::isnan(a.orientation.x) && std::isnan(a.orientation.y) &&
        std::isnan(a.orientation.z) && std::isnan(a.angular_velocity_radps.x) &&
        std::isnan(a.angular_velocity_radps.y) && std::isnan(a.angular_velocity_radps.z);
    if (nothing) return Attitude::Unknown();
    if (!std::isfinite(a.orientation.w) || !std::isfinite(a.orientation.x) ||
        !std::isfinite(a.orientation.y) || !std::isfinite(a.orientation.z) ||
        !IsFinite(a.angular_velocity_radps)) {
      throw Error(fmt::format("{}: attitude at t = {} s is not finite", name(), time_s));
    }
    return a;
  } catch (...) {
    Fail();
  }
}

Command IController::Step(const ControlInput& input) {
  RequireRunning("Step");
  try {
    Command command = DoStep(input);
    if (!std::isfinite(command.thrust_N) || !IsFinite(command.torque_body_Nm)) {
      throw Error(fmt::format("{}: command at t = {} s is not finite", name(), input.time_s));
    }
    return command;
  } catch (...) {
    Fail();
  }
}

void IController::SetFlowGain(const FlowGain& gain) {
  if (!std::isfinite(gain.lateral_px_per_s_per_mps) ||
      !std::isfinite(gain.vertical_px_per_s_per_mps) ||
      !std::isfinite(gain.rotation_u_px_per_s_per_radps) ||
      !std::isfinite(gain.rotation_v_px_per_s_per_radps) || gain.lateral_px_per_s_per_mps == 0 ||
      gain.vertical_px_per_s_per_mps == 0) {
    throw Error(fmt::format(
        "{}: flow gain must be finite and non-zero, got lateral {} and vertical {} px/s per m/s "
        "(a calibration pan that saw no texture?)",
        name(), gain.lateral_px_per_s_per_mps, gain.vertical_px_per_s_per_mps));
  }
  DoSetFlowGain(gain);
}

PlantStatus IPlant::Step(double time_s, double dt_s, const Command& command,
                         const WindField& wind) {
  RequireRunning("Step");
  if (!(dt_s > 0))
    throw std::invalid_argument(fmt::format("IPlant::Step: dt must be > 0, got {}", dt_s));
  if (status_ != PlantStatus::kOk) return status_;
  try {
    DoStep(time_s, dt_s, command, wind);
  } catch (...) {
    Fail();
  }
  return status_;
}

}  // namespace beeloop
