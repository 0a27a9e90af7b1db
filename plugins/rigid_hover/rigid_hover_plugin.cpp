// IController plugin: the 6-DOF hover LQR on the true state (control::DesignRigidHover;
// docs/control.md, "The 6-DOF hover law").

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>

#include "beeloop/control/flow_state_estimator_3d.hpp"
#include "beeloop/control/rigid_hover.hpp"
#include "beeloop/core/cost_model.hpp"
#include "beeloop/core/eigen.hpp"
#include "beeloop/core/measured_instructions.hpp"
#include "beeloop/core/plugin.hpp"

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

constexpr beeloop::ParamSpec kOwnParams[] = {
    {"mass_mg", beeloop::ParamType::kDouble, "mg", "111", 1, 1e6, nullptr,
     "Design model: mass (rigid_body's default, Fuller et al. 2014)"},
    {"inertia_gmm2", beeloop::ParamType::kDoubleList, "g mm^2", "[0.5, 1.5, 1.5]", 1e-6, 1e6,
     nullptr, "Design model: principal moments about x_b, y_b, z_b"},
    {"wing_drag_Nspm", beeloop::ParamType::kDouble, "N s/m", "2e-4", 1e-9, 1, nullptr,
     "Design model: the stroke-averaged wing drag b_w"},
    {"wing_offset_mm", beeloop::ParamType::kDouble, "mm", "7", 0.01, 100, nullptr,
     "Design model: r_w"},
    {"body_thickness_mm", beeloop::ParamType::kDouble, "mm", "2.5", 0.01, 100, nullptr,
     "Design model: h"},
    {"wing_length_mm", beeloop::ParamType::kDouble, "mm", "15", 0.01, 1000, nullptr,
     "Design model: l_wing"},
    {"weight_position_m", beeloop::ParamType::kDouble, "m", "0.05", 1e-6, 100, nullptr,
     "LQR (Bryson's rule): a large position error"},
    {"weight_attitude_rad", beeloop::ParamType::kDouble, "rad", "0.2", 1e-6, 10, nullptr,
     "LQR: a large attitude error"},
    {"weight_velocity_mps", beeloop::ParamType::kDouble, "m/s", "0.2", 1e-6, 100, nullptr,
     "LQR: a large velocity"},
    {"weight_rate_radps", beeloop::ParamType::kDouble, "rad/s", "2", 1e-6, 1e4, nullptr,
     "LQR: a large body rate"},
    {"weight_thrust_fraction", beeloop::ParamType::kDouble, "", "0.25", 1e-6, 10, nullptr,
     "LQR: a large thrust change, as a fraction of the weight"},
    {"weight_torque_Nm", beeloop::ParamType::kDouble, "N m", "1e-7", 1e-15, 1, nullptr,
     "LQR: a large torque"},
    {"thrust_max_weight_multiple", beeloop::ParamType::kDouble, "", "2", 1, 100, nullptr,
     "Thrust limit 0 < F < k m g (the paper: 2)"},
    {"torque_max_Nm", beeloop::ParamType::kDouble, "N m", "2e-6", 1e-15, 1, nullptr,
     "|tau| limit per body axis (Fuller et al. 2014: 2e-6 N m; the paper's planar body: 1e-6)"},
    {"setpoint_m", beeloop::ParamType::kDoubleList, "m", "[]", kNaN, kNaN, nullptr,
     "Where to hover, X, Y, Z (world); empty: where the run starts"},
    {"estimator", beeloop::ParamType::kString, "", "true_state", kNaN, kNaN, "true_state|flow",
     "What the law flies on: the true state, or position and velocity from every sensor's "
     "fitted translation over height (flow.rate_fit: translation) in a Kalman filter, with "
     "the attitude source's attitude and rates (docs/control.md, \"Flow-based 6-DOF hover\")"},
    {"estimator_acceleration_noise_mps2", beeloop::ParamType::kDouble, "m/s^2", "2", 1e-6, 1e3,
     nullptr, "estimator: flow: the white acceleration (the wind's) the model leaves out"},
    {"estimator_prediction", beeloop::ParamType::kString, "", "auto", kNaN, kNaN,
     "auto|thrust|accelerometer",
     "estimator: flow: what the filter predicts the velocity with: the commanded thrust over "
     "the mass (the wind's push left to the noise), or the imu slot's accelerometer "
     "(imu: mems_imu), which reads the wind's push too; auto takes the accelerometer when "
     "the imu slot has one"},
    {"estimator_accelerometer_noise_mps2", beeloop::ParamType::kDouble, "m/s^2", "0.02", 1e-6, 1e3,
     nullptr,
     "estimator: flow with the accelerometer: the white acceleration its reading leaves out "
     "(its noise, 0.007 m/s^2 a reading at 100 Hz, and the attitude's error times g); 0.02 "
     "gives configs/hover_3d_flow_imu.yaml its least velocity error (docs/control.md)"},
    {"estimator_ground_height_m", beeloop::ParamType::kDouble, "m", "0", -1e4, 1e4, nullptr,
     "estimator: flow: the height of the ground the sensors' depth planes are"},
};
constexpr auto kParams = beeloop::JoinParams(kOwnParams, beeloop::kMcuCostParams);

class RigidHoverPlugin final : public beeloop::IController {
 private:
  void DoConfigure(const beeloop::ParameterSet& p) override {
    params_ = {};
    params_.mass_kg = p.GetDouble("mass_mg") * 1e-6;
    params_.inertia_kgm2 = beeloop::ToEigen(p.GetVec3("inertia_gmm2")) * 1e-9;
    params_.drag_model = beeloop::physics::RigidDragModel::kStrokeAveraged;
    params_.wing_drag_Nspm = p.GetDouble("wing_drag_Nspm");
    params_.wing_offset_m = p.GetDouble("wing_offset_mm") * 1e-3;
    params_.body_thickness_m = p.GetDouble("body_thickness_mm") * 1e-3;
    params_.wing_length_m = p.GetDouble("wing_length_mm") * 1e-3;
    beeloop::control::RigidHoverWeights w;
    w.position_m = p.GetDouble("weight_position_m");
    w.attitude_rad = p.GetDouble("weight_attitude_rad");
    w.velocity_mps = p.GetDouble("weight_velocity_mps");
    w.rate_radps = p.GetDouble("weight_rate_radps");
    w.thrust_fraction_of_weight = p.GetDouble("weight_thrust_fraction");
    w.torque_Nm = p.GetDouble("weight_torque_Nm");
    try {
      design_ = beeloop::control::DesignRigidHover(params_, w);
    } catch (const std::exception& e) {
      throw beeloop::ParameterError("weight_position_m",
                                    fmt::format("no stabilising LQR: {}", e.what()));
    }
    thrust_max_N_ = p.GetDouble("thrust_max_weight_multiple") * params_.WeightN();
    torque_max_Nm_ = p.GetDouble("torque_max_Nm");
    const auto& setpoint = p.GetDoubleList("setpoint_m");
    if (!setpoint.empty() && setpoint.size() != 3) {
      throw beeloop::ParameterError(
          "setpoint_m", fmt::format("expected 3 numbers or none, found {}", setpoint.size()));
    }
    configured_setpoint_.reset();
    if (setpoint.size() == 3)
      configured_setpoint_ = Eigen::Vector3d(setpoint[0], setpoint[1], setpoint[2]);
    enum class Estimator { kTrueState, kFlow };
    from_flow_ =
        p.GetChoice<Estimator>("estimator", {{"true_state", Estimator::kTrueState},
                                             {"flow", Estimator::kFlow}}) == Estimator::kFlow;
    estimator_options_ = {};
    estimator_options_.acceleration_noise_mps2 = p.GetDouble("estimator_acceleration_noise_mps2");
    estimator_options_.ground_height_m = p.GetDouble("estimator_ground_height_m");
    mcu_ = beeloop::ReadMcuEnergyModel(p);
    prediction_ = p.GetChoice<Prediction>("estimator_prediction",
                                          {{"auto", Prediction::kAuto},
                                           {"thrust", Prediction::kThrust},
                                           {"accelerometer", Prediction::kAccelerometer}});
    accelerometer_noise_mps2_ = p.GetDouble("estimator_accelerometer_noise_mps2");
  }
  std::string DoCheckPlant(beeloop::PlantMotion motion) const override {
    if (motion == beeloop::PlantMotion::kSixDof) return {};
    return "rigid_hover flies the 6-DOF body (rigid_body) on its linearisation about hover; for "
           "the paper's planar body use controller.plugin: hover_controller";
  }
  void DoStart() override {
    setpoint_ = configured_setpoint_;
    estimate_ = {};
    estimator_ = beeloop::control::FlowStateEstimator3d(estimator_options_);
    aligned_ = false;
    last_thrust_N_ = params_.WeightN();
    updates_ = 0;
  }
  /// The state the law flies on: the true one, or the flow's estimate of
  /// position and velocity with the attitude source's attitude and rates.
  beeloop::physics::RigidState StateFor(const beeloop::ControlInput& in) {
    beeloop::physics::RigidState s;
    s.position_world_m = beeloop::ToEigen(in.true_state.position_world_m);
    s.orientation = beeloop::ToEigen(in.true_state.orientation);
    s.velocity_world_mps = beeloop::ToEigen(in.true_state.velocity_world_mps);
    s.angular_velocity_body_radps = beeloop::ToEigen(in.true_state.angular_velocity_body_radps);
    if (!from_flow_) return s;
    bool aligning = false;
    if (!aligned_) {
      // The initial alignment: the filter starts from the true position and
      // velocity at this tick, so this tick has nothing to predict.
      if (!s.IsFinite()) return s;  // refused by the caller
      estimator_.Reset(s.position_world_m, s.velocity_world_mps);
      aligned_ = aligning = true;
    }
    const Eigen::Quaterniond attitude = beeloop::ToEigen(in.attitude.orientation).normalized();
    if (!attitude.coeffs().allFinite()) {
      throw beeloop::Error(
          "rigid_hover estimator: flow takes its attitude from the imu slot, and this tick has "
          "none (imu: none integrates the flow's rates for a planar body only)");
    }
    if (!aligning) {
      const Eigen::Vector3d f = beeloop::ToEigen(in.specific_force_body_mps2);
      if (prediction_ == Prediction::kAccelerometer && !f.allFinite()) {
        throw beeloop::Error(
            "rigid_hover estimator_prediction: accelerometer needs the imu slot's accelerometer, "
            "and this tick has none (imu: mems_imu has one)");
      }
      if (prediction_ != Prediction::kThrust && f.allFinite()) {
        // What the accelerometer read over the last period.
        estimator_.Predict(in.period_s, attitude * f, accelerometer_noise_mps2_);
      } else {
        // The thrust in force over the last period, along x_b.
        estimator_.Predict(in.period_s,
                           attitude * Eigen::Vector3d(last_thrust_N_ / params_.mass_kg, 0, 0));
      }
    }
    sensor_count_ = static_cast<int>(in.sensors.size());
    for (const beeloop::SensorFlow& sensor : in.sensors) {
      if (!sensor.fresh || sensor.flow.confidence <= 0) continue;
      const Eigen::Quaterniond mount = beeloop::ToEigen(sensor.mount.orientation);
      updates_ += estimator_.UpdateTranslation(
          beeloop::ToEigen(sensor.flow.translation_over_depth_per_s),
          beeloop::ToEigen(sensor.flow.translation_sigma_per_s), attitude * mount);
    }
    s.position_world_m = estimator_.position_world_m();
    s.velocity_world_mps = estimator_.velocity_world_mps();
    s.orientation = attitude;
    s.angular_velocity_body_radps = beeloop::ToEigen(in.attitude.angular_velocity_radps);
    return s;
  }
  beeloop::Command DoStep(const beeloop::ControlInput& in) override {
    const beeloop::physics::RigidState s = StateFor(in);
    if (!s.IsFinite()) {
      throw beeloop::Error(
          "rigid_hover flies on the true state, and this tick has none (a replay holds no "
          "state)");
    }
    if (!setpoint_) setpoint_ = s.position_world_m;  // hold where the run starts
    const beeloop::physics::RigidInput u =
        beeloop::control::RigidHoverCommand(design_, params_, s, *setpoint_);
    // What the law knows, in the paper's planar terms for the est_ columns.
    beeloop::BodyState known = in.true_state;
    known.position_world_m = beeloop::FromEigen(s.position_world_m);
    known.velocity_world_mps = beeloop::FromEigen(s.velocity_world_mps);
    known.orientation = beeloop::FromEigen(s.orientation);
    known.angular_velocity_body_radps = beeloop::FromEigen(s.angular_velocity_body_radps);
    const beeloop::PlanarBodyState planar = known.Planar();
    estimate_.x_body_m = planar.z_world_m - setpoint_->z();
    estimate_.y_body_m = planar.x_world_m - setpoint_->x();
    estimate_.xdot_body_mps = planar.xdot_body_mps();
    estimate_.ydot_body_mps = planar.ydot_body_mps();
    estimate_.psi_rad = planar.psi_rad;
    estimate_.psidot_radps = planar.psidot_radps;
    const auto clamp_torque = [&](double t) {
      return std::clamp(t, -torque_max_Nm_, torque_max_Nm_);
    };
    last_thrust_N_ = std::clamp(u.thrust_N, 0.0, thrust_max_N_);
    return {last_thrust_N_,
            {clamp_torque(u.torque_body_Nm.x()), clamp_torque(u.torque_body_Nm.y()),
             clamp_torque(u.torque_body_Nm.z())}};
  }
  beeloop::StateEstimate DoEstimate() const override { return estimate_; }
  /// The cost model (docs/cost-models.md): no mass of its own (it runs on the
  /// flow slot's microcontroller) and the arithmetic of a tick at the loop
  /// rate, counted from the code: the law (the state error, K's 4 x 12 product,
  /// the attitude error: about 150 operations); with estimator: flow, the
  /// filter's 6 x 6 prediction (about 920) and one update per sensor (about
  /// 1100: the rotation of its measurement and noise, the 3 x 3 inverse, the
  /// gain and the covariance update), every sensor counted each tick.
  beeloop::CostEstimate DoCost() const override {
    const double operations =
        kLawOperations +
        (from_flow_ ? kPredictOperations + kUpdateOperations * std::max(1, sensor_count_) : 0.0);
    // cost_basis: instructions prices them at the planar hover law's measured
    // instructions per operation: the nearest code measured on the ARM binary
    // (matrix products and a few divisions), an estimate for the filter.
    const double per_op = beeloop::kHoverLawInstructionsPerOperation;
    return {0, mcu_.ForCode(per_op).Power_mW(operations / context().loop_period_s)};
  }
  /// estimator: flow: the filter's world position and velocity, and the sensor
  /// measurements it has taken so far.
  std::vector<std::string> DoRecordColumns() const override {
    if (!from_flow_) return {};
    return {"est_X_m",      "est_Y_m",      "est_Z_m",     "est_Xdot_mps",
            "est_Ydot_mps", "est_Zdot_mps", "flow_updates"};
  }
  void DoRecordValues(std::vector<double>* out) const override {
    if (!from_flow_) return;
    const Eigen::Vector3d p = estimator_.position_world_m(), v = estimator_.velocity_world_mps();
    out->insert(out->end(),
                {p.x(), p.y(), p.z(), v.x(), v.y(), v.z(), static_cast<double>(updates_)});
  }
  beeloop::CommandLimits DoLimits() const override {
    return {0.0, thrust_max_N_, {torque_max_Nm_, torque_max_Nm_, torque_max_Nm_}};
  }
  std::vector<beeloop::MetadataEntry> DoMetadata() const override {
    std::vector<double> k(design_.K.data(), design_.K.data() + design_.K.size());
    std::vector<double> poles_re, poles_im;
    for (Eigen::Index i = 0; i < design_.closed_loop_poles.size(); ++i) {
      poles_re.push_back(design_.closed_loop_poles(i).real());
      poles_im.push_back(design_.closed_loop_poles(i).imag());
    }
    // K is column-major in Eigen: written as its transpose, 12 rows of the 4 inputs.
    return {{"state_order",
             "[X, Y, Z] - setpoint (world), rotation vector from hover (body), [X', Y', Z'] "
             "(world), body rates; inputs [F - m g, tau_x, tau_y, tau_z]",
             {},
             0,
             0},
            {"K_transpose", "", k, 12, 4},
            {"closed_loop_poles_real", "", poles_re, 1, static_cast<int>(poles_re.size())},
            {"closed_loop_poles_imag", "", poles_im, 1, static_cast<int>(poles_im.size())}};
  }

  beeloop::physics::RigidBodyParameters params_;
  beeloop::control::RigidHoverDesign design_;
  double thrust_max_N_ = 0, torque_max_Nm_ = 0;
  std::optional<Eigen::Vector3d> configured_setpoint_, setpoint_;
  bool from_flow_ = false;
  beeloop::control::FlowStateEstimator3dOptions estimator_options_;
  beeloop::control::FlowStateEstimator3d estimator_;
  bool aligned_ = false;
  double last_thrust_N_ = 0;
  std::int64_t updates_ = 0;
  beeloop::StateEstimate estimate_;
  enum class Prediction { kAuto, kThrust, kAccelerometer };
  Prediction prediction_ = Prediction::kAuto;
  double accelerometer_noise_mps2_ = 0.02;
  beeloop::McuEnergyModel mcu_;
  int sensor_count_ = 0;  ///< ControlInput::sensors of the last tick
  static constexpr double kLawOperations = 150;
  static constexpr double kPredictOperations = 920;
  static constexpr double kUpdateOperations = 1100;
};
BEELOOP_REGISTER_CLASS(beeloop::IController, RigidHoverPlugin, "rigid_hover",
                       "6-DOF hover LQR on the true state, or on the flow's estimate", kParams)

}  // namespace
