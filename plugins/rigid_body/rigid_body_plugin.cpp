// IPlant plugin: the 6-DOF flapping-wing body (physics::RigidBodyModel, docs/physics.md,
// "The 6-DOF body").

#include <fmt/format.h>

#include <cmath>
#include <limits>
#include <memory>

#include "beeloop/core/eigen.hpp"
#include "beeloop/core/plugin.hpp"
#include "beeloop/physics/rigid_body_model.hpp"

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kRadPerDeg = 3.14159265358979323846 / 180;

constexpr beeloop::ParamSpec kParams[] = {
    {"mass_mg", beeloop::ParamType::kDouble, "mg", "111", 1, 1e6, nullptr,
     "Vehicle mass (Fuller et al. 2014, J. R. Soc. Interface 11:20140281: 111 mg; the RoboBee of "
     "Ma et al. 2013 is about 80 mg)"},
    {"inertia_gmm2", beeloop::ParamType::kDoubleList, "g mm^2", "[0.5, 1.5, 1.5]", 1e-6, 1e6,
     nullptr,
     "Principal moments about x_b (the lift axis), y_b, z_b (Fuller et al. 2014: 1.5, 1.5, 0.5 "
     "x 1e-9 kg m^2 with the lift axis last; the paper's I_zz is 1.31)"},
    {"drag_model", beeloop::ParamType::kString, "", "\"stroke_averaged\"", kNaN, kNaN,
     "stroke_averaged|paper|none",
     "stroke_averaged: wing drag b_w at r_w above the centre of mass and a rotational drag about "
     "x_b (Fuller et al. 2014); paper: eqs. (1)-(2)'s bluff-body terms on all three body axes; "
     "none: vacuum"},
    {"wing_drag_Nspm", beeloop::ParamType::kDouble, "N s/m", "2e-4", 1e-9, 1, nullptr,
     "b_w, stroke-plane drag of the wings (Fuller et al. 2014, wind-tunnel measured)"},
    {"wing_offset_mm", beeloop::ParamType::kDouble, "mm", "7", 0.01, 100, nullptr,
     "r_w, the wings' centre of pressure above the centre of mass along x_b (Fuller et al. 2014)"},
    {"body_thickness_mm", beeloop::ParamType::kDouble, "mm", "2.5", 0.01, 100, nullptr,
     "h, for the rotational drag c_w = (h/2 + 2/3 l_wing)^2 b_w (Fuller et al. 2014)"},
    {"wing_length_mm", beeloop::ParamType::kDouble, "mm", "15", 0.01, 1000, nullptr,
     "l_wing, for the rotational drag (Fuller et al. 2014)"},
    {"air_density_kgpm3", beeloop::ParamType::kDouble, "kg/m^3", "1.2", 1e-6, 100, nullptr,
     "Air density, sea level (drag_model: paper)"},
    {"drag_coefficient", beeloop::ParamType::kDouble, "", "1.05", 1e-6, 100, nullptr,
     "Bluff-body drag coefficient of a cube (drag_model: paper; paper Section II-A)"},
    {"area_cm2", beeloop::ParamType::kDouble, "cm^2", "1", 1e-6, 1e4, nullptr,
     "Wetted area (drag_model: paper; paper Section II-A)"},
    {"integrator", beeloop::ParamType::kString, "", "\"rk4\"", kNaN, kNaN,
     "rk4|semi_implicit_euler|euler", "Time integration; the quaternion is renormalised each step"},
    {"initial_position_m", beeloop::ParamType::kDoubleList, "m", "[0, 0, 0.5]", kNaN, kNaN, nullptr,
     "Start X, Y, Z (world)"},
    {"initial_rpy_deg", beeloop::ParamType::kDoubleList, "deg", "[0, 0, 0]", -360, 360, nullptr,
     "Start attitude: roll, pitch, yaw about x_b, y_b, z_b from hover (docs/frames.md); yaw is "
     "the paper's psi"},
    {"ground_z_m", beeloop::ParamType::kDouble, "m", "0", kNaN, kNaN, nullptr,
     "The ground: the run ends when the body goes below it"},
    {"half_width_m", beeloop::ParamType::kDouble, "m", "10", 0.01, 1e4, nullptr,
     "Flight volume: |X|, |Y| <= half_width_m"},
    {"ceiling_z_m", beeloop::ParamType::kDouble, "m", "10", kNaN, kNaN, nullptr,
     "Flight volume: Z <= ceiling_z_m"},
    {"cost_airframe_mass_mg", beeloop::ParamType::kDouble, "mg", "80", 0, 1e6, nullptr,
     "Cost model: airframe, wings and actuators (the 2013 RoboBee: 80 mg; docs/cost-models.md)"},
    {"cost_flight_power_mW", beeloop::ParamType::kDouble, "mW", "115", 0, 1e6, nullptr,
     "Cost model: power to hover, actuators and their drive (RoboBee X-Wing: 110-120 mW)"},
};

class RigidBodyPlugin final : public beeloop::IPlant {
 private:
  void DoConfigure(const beeloop::ParameterSet& p) override {
    namespace ph = beeloop::physics;
    airframe_mass_mg_ = p.GetDouble("cost_airframe_mass_mg");
    flight_power_mW_ = p.GetDouble("cost_flight_power_mW");
    ph::RigidBodyParameters b;
    b.mass_kg = p.GetDouble("mass_mg") * 1e-6;
    b.inertia_kgm2 =
        beeloop::ToEigen(p.GetVec3("inertia_gmm2")) * 1e-9;  // g mm^2 = 1e-3 kg * 1e-6 m^2
    b.drag_model = p.GetChoice<ph::RigidDragModel>(
        "drag_model", {{"stroke_averaged", ph::RigidDragModel::kStrokeAveraged},
                       {"paper", ph::RigidDragModel::kPaper},
                       {"none", ph::RigidDragModel::kNone}});
    b.wing_drag_Nspm = p.GetDouble("wing_drag_Nspm");
    b.wing_offset_m = p.GetDouble("wing_offset_mm") * 1e-3;
    b.body_thickness_m = p.GetDouble("body_thickness_mm") * 1e-3;
    b.wing_length_m = p.GetDouble("wing_length_mm") * 1e-3;
    b.air_density_kgpm3 = p.GetDouble("air_density_kgpm3");
    b.drag_coefficient = p.GetDouble("drag_coefficient");
    b.area_m2 = p.GetDouble("area_cm2") * 1e-4;
    try {
      model_ = std::make_unique<ph::RigidBodyModel>(b);
    } catch (const std::invalid_argument& e) {
      throw beeloop::ParameterError("inertia_gmm2", e.what());
    }
    integrator_ = p.GetChoice<ph::Integrator>(
        "integrator", {{"rk4", ph::Integrator::kRk4},
                       {"semi_implicit_euler", ph::Integrator::kSemiImplicitEuler},
                       {"euler", ph::Integrator::kEuler}});
    initial_ = {};
    initial_.position_world_m = beeloop::ToEigen(p.GetVec3("initial_position_m"));
    const Eigen::Vector3d rpy = beeloop::ToEigen(p.GetVec3("initial_rpy_deg")) * kRadPerDeg;
    initial_.orientation =
        beeloop::ToEigen(beeloop::kHoverOrientation *
                         beeloop::Quaternion::FromRollPitchYaw(rpy.x(), rpy.y(), rpy.z()));
    ground_z_m_ = p.GetDouble("ground_z_m");
    half_width_m_ = p.GetDouble("half_width_m");
    ceiling_z_m_ = p.GetDouble("ceiling_z_m");
    const Eigen::Vector3d& x0 = initial_.position_world_m;
    if (!(x0.z() >= ground_z_m_ && x0.z() <= ceiling_z_m_ && std::abs(x0.x()) <= half_width_m_ &&
          std::abs(x0.y()) <= half_width_m_)) {
      throw beeloop::ParameterError(
          "initial_position_m",
          fmt::format("the start ({}, {}, {}) m is outside the flight volume (|X|, |Y| <= {} m, "
                      "{} <= Z <= {} m)",
                      x0.x(), x0.y(), x0.z(), half_width_m_, ground_z_m_, ceiling_z_m_));
    }
  }
  void DoStart() override { state_ = initial_; }
  void DoStep(double time_s, double dt_s, const beeloop::Command& u,
              const beeloop::WindField& wind) override {
    beeloop::physics::RigidInput input;
    input.thrust_N = u.thrust_N;
    input.torque_body_Nm = beeloop::ToEigen(u.torque_body_Nm);
    // The wind at each integrator stage, where that stage has the body: the relative air
    // velocity of the drag is taken stage by stage.
    state_ = model_->StepInWind(
        state_, input, time_s, dt_s, integrator_,
        [&](double t, const beeloop::physics::RigidState& stage) {
          return beeloop::ToEigen(wind.At(t, ToBodyState(stage)).velocity_world_mps);
        });
    const Eigen::Vector3d& x = state_.position_world_m;
    const std::string where = fmt::format("at ({:.3f}, {:.3f}, {:.3f}) m", x.x(), x.y(), x.z());
    if (!state_.IsFinite()) {
      SetStatus(beeloop::PlantStatus::kDiverged, "state is not finite");
    } else if (x.z() < ground_z_m_) {
      SetStatus(beeloop::PlantStatus::kHitGround, "hit the ground " + where);
    } else if (x.z() > ceiling_z_m_ || std::abs(x.x()) > half_width_m_ ||
               std::abs(x.y()) > half_width_m_) {
      SetStatus(beeloop::PlantStatus::kLeftVolume, "left the flight volume " + where);
    }
  }
  static beeloop::BodyState ToBodyState(const beeloop::physics::RigidState& s) {
    beeloop::BodyState b;
    b.position_world_m = beeloop::FromEigen(s.position_world_m);
    b.orientation = beeloop::FromEigen(s.orientation);
    b.velocity_world_mps = beeloop::FromEigen(s.velocity_world_mps);
    b.angular_velocity_body_radps = beeloop::FromEigen(s.angular_velocity_body_radps);
    return b;
  }
  beeloop::BodyState DoState() const override { return ToBodyState(state_); }
  beeloop::Pose DoSensorPose() const override {
    // The body's own camera: at the centre, looking along z_b (the sensor's mount adds to it).
    return {beeloop::FromEigen(state_.position_world_m), beeloop::FromEigen(state_.orientation),
            kNaN};
  }
  beeloop::PlantMotion DoMotion() const override { return beeloop::PlantMotion::kSixDof; }
  beeloop::CostEstimate DoCost() const override { return {airframe_mass_mg_, flight_power_mW_}; }
  std::vector<beeloop::MetadataEntry> DoMetadata() const override {
    const auto& b = model_->parameters();
    const auto number = [](const char* key, double v) {
      return beeloop::MetadataEntry{key, "", {v}, 1, 1};
    };
    return {
        {"integrator", std::string(beeloop::physics::ToString(integrator_)), {}, 0, 0},
        {"drag_model", std::string(beeloop::physics::ToString(b.drag_model)), {}, 0, 0},
        number("mass_kg", b.mass_kg),
        {"inertia_kgm2", "", {b.inertia_kgm2.x(), b.inertia_kgm2.y(), b.inertia_kgm2.z()}, 1, 3},
        number("gravity_mps2", b.gravity_mps2),
        number("wing_drag_Nspm", b.wing_drag_Nspm),
        number("wing_offset_m", b.wing_offset_m),
        number("body_thickness_m", b.body_thickness_m),
        number("wing_length_m", b.wing_length_m),
        number("rotational_drag_Nms", b.RotationalDragNms()),
        number("air_density_kgpm3", b.air_density_kgpm3),
        number("drag_coefficient", b.drag_coefficient),
        number("area_m2", b.area_m2)};
  }

  std::unique_ptr<beeloop::physics::RigidBodyModel> model_;
  beeloop::physics::Integrator integrator_ = beeloop::physics::Integrator::kRk4;
  beeloop::physics::RigidState initial_, state_;
  double ground_z_m_ = 0, half_width_m_ = 10, ceiling_z_m_ = 10;
  double airframe_mass_mg_ = 0, flight_power_mW_ = 0;
};
BEELOOP_REGISTER_CLASS(beeloop::IPlant, RigidBodyPlugin, "rigid_body",
                       "6-DOF flapping-wing body (Fuller et al. 2014 drag, or the paper's)",
                       kParams)

}  // namespace
