// IPlant plugin: the planar RoboBee body of paper eqs. (1)-(3).

#include <fmt/format.h>

#include <cmath>

#include "beeloop/core/plugin.hpp"
#include "beeloop/physics/body_model.hpp"
#include "beeloop/physics/flight_volume.hpp"

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

constexpr beeloop::ParamSpec kParams[] = {
    {"mass_mg", beeloop::ParamType::kDouble, "mg", "500", 1, 1e6, nullptr,
     "Vehicle mass (paper Section I: about 500 mg)"},
    {"inertia_zz_gmm2", beeloop::ParamType::kDouble, "g mm^2", "1.31", 1e-6, 1e6, nullptr,
     "Moment of inertia about z_b (paper: 1.31 g mm^2)"},
    {"air_density_kgpm3", beeloop::ParamType::kDouble, "kg/m^3", "1.2", 1e-6, 100, nullptr,
     "Air density (sea level)"},
    {"drag_coefficient", beeloop::ParamType::kDouble, "", "1.05", 1e-6, 100, nullptr,
     "Bluff-body drag coefficient (a cube)"},
    {"area_cm2", beeloop::ParamType::kDouble, "cm^2", "1", 1e-6, 1e4, nullptr, "Wetted area"},
    {"drag_model", beeloop::ParamType::kString, "", "\"paper\"", kNaN, kNaN, "paper|relative",
     "paper: wind force and damping superposed (eqs. 1-2); relative: drag on relative air speed"},
    {"integrator", beeloop::ParamType::kString, "", "\"euler\"", kNaN, kNaN,
     "euler|semi_implicit_euler|rk4", "Time integration (the paper uses Euler's method)"},
    {"initial_x_m", beeloop::ParamType::kDouble, "m", "0", kNaN, kNaN, nullptr, "Start X"},
    {"initial_z_m", beeloop::ParamType::kDouble, "m", "0.5", kNaN, kNaN, nullptr,
     "Start Z (height)"},
    {"initial_psi_rad", beeloop::ParamType::kDouble, "rad", "0", -3.2, 3.2, nullptr,
     "Start attitude"},
    {"plane_y_m", beeloop::ParamType::kDouble, "m", "0", kNaN, kNaN, nullptr,
     "World Y of the plane of motion"},
    {"x_min_m", beeloop::ParamType::kDouble, "m", "-10", kNaN, kNaN, nullptr, "Flight volume"},
    {"x_max_m", beeloop::ParamType::kDouble, "m", "10", kNaN, kNaN, nullptr, "Flight volume"},
    {"z_min_m", beeloop::ParamType::kDouble, "m", "0", kNaN, kNaN, nullptr,
     "Flight volume: the ground"},
    {"z_max_m", beeloop::ParamType::kDouble, "m", "10", kNaN, kNaN, nullptr, "Flight volume"},
    {"cost_airframe_mass_mg", beeloop::ParamType::kDouble, "mg", "80", 0, 1e6, nullptr,
     "Cost model: airframe, wings and actuators (the 2013 RoboBee: 80 mg); a design's total "
     "adds the sensor's and the computer's (docs/cost-models.md)"},
    {"cost_flight_power_mW", beeloop::ParamType::kDouble, "mW", "115", 0, 1e6, nullptr,
     "Cost model: power to hover, actuators and their drive (RoboBee X-Wing: 110-120 mW)"},
};

class PlanarBodyPlugin final : public beeloop::IPlant {
 private:
  void DoConfigure(const beeloop::ParameterSet& p) override {
    airframe_mass_mg_ = p.GetDouble("cost_airframe_mass_mg");
    flight_power_mW_ = p.GetDouble("cost_flight_power_mW");
    beeloop::physics::BodyParameters b;
    b.mass_kg = p.GetDouble("mass_mg") * 1e-6;
    b.inertia_zz_kgm2 = p.GetDouble("inertia_zz_gmm2") * 1e-9;  // g mm^2 = 1e-3 kg * 1e-6 m^2
    b.air_density_kgpm3 = p.GetDouble("air_density_kgpm3");
    b.drag_coefficient = p.GetDouble("drag_coefficient");
    b.area_m2 = p.GetDouble("area_cm2") * 1e-4;
    using beeloop::physics::DragModel;
    b.drag_model = p.GetChoice<DragModel>(
        "drag_model",
        {{"paper", DragModel::kPaperSuperposition}, {"relative", DragModel::kRelativeVelocity}});
    model_ = std::make_unique<beeloop::physics::BodyModel>(b);
    using beeloop::physics::Integrator;
    integrator_ = p.GetChoice<Integrator>("integrator",
                                          {{"euler", Integrator::kEuler},
                                           {"semi_implicit_euler", Integrator::kSemiImplicitEuler},
                                           {"rk4", Integrator::kRk4}});
    initial_ = {};
    initial_.x_world_m = p.GetDouble("initial_x_m");
    initial_.z_world_m = p.GetDouble("initial_z_m");
    initial_.psi_rad = p.GetDouble("initial_psi_rad");
    plane_y_m_ = p.GetDouble("plane_y_m");
    volume_ = {p.GetDouble("x_min_m"), p.GetDouble("x_max_m"), p.GetDouble("z_min_m"),
               p.GetDouble("z_max_m")};
    try {
      volume_.Validate();
    } catch (const std::invalid_argument& e) {
      throw beeloop::ParameterError("x_min_m", e.what());
    }
    if (beeloop::physics::CheckFlight(volume_, initial_) !=
        beeloop::physics::FlightStatus::kInside) {
      throw beeloop::ParameterError(
          "initial_z_m", fmt::format("the initial state ({}, {}) m is outside the flight volume",
                                     initial_.x_world_m, initial_.z_world_m));
    }
  }
  void DoStart() override { state_ = initial_; }
  void DoStep(double time_s, double dt_s, const beeloop::Command& u,
              const beeloop::WindField& wind) override {
    beeloop::physics::Input input;
    // The paper's body takes the thrust and the torque about z_b (eqs. 1 and 3); the torques
    // about x_b and y_b have nothing to act on in the plane and are ignored.
    input.thrust_N = u.thrust_N;
    input.torque_Nm = u.torque_body_Nm.z;
    // The wind at each integrator stage, where that stage has the body.
    state_ = model_->StepInWind(state_, input, time_s, dt_s, integrator_,
                                [&](double t, const beeloop::physics::PlanarState& stage) {
                                  // The wind's Y component blows along z_b, which eqs. (1)-(2)
                                  // have no term for: the planar body takes X and Z.
                                  const beeloop::Wind w = wind.At(t, ToBodyState(stage));
                                  return beeloop::physics::WorldVector(w.velocity_world_mps.x,
                                                                       w.velocity_world_mps.z);
                                });
    const auto status = beeloop::physics::CheckFlight(volume_, state_);
    using beeloop::physics::FlightStatus;
    if (status == FlightStatus::kInside) return;
    const std::string where =
        fmt::format("at X = {:.3f} m, Z = {:.3f} m", state_.x_world_m, state_.z_world_m);
    switch (status) {
      case FlightStatus::kHitGround:
        SetStatus(beeloop::PlantStatus::kHitGround, "hit the ground " + where);
        break;
      case FlightStatus::kLeftVolume:
        SetStatus(beeloop::PlantStatus::kLeftVolume, "left the flight volume " + where);
        break;
      default:
        SetStatus(beeloop::PlantStatus::kDiverged, "state is not finite");
        break;
    }
  }
  beeloop::BodyState ToBodyState(const beeloop::physics::PlanarState& p) const {
    beeloop::PlanarBodyState s;
    s.x_world_m = p.x_world_m;
    s.z_world_m = p.z_world_m;
    s.psi_rad = p.psi_rad;
    s.xdot_world_mps = p.xdot_world_mps;
    s.zdot_world_mps = p.zdot_world_mps;
    s.psidot_radps = p.psidot_radps;
    s.y_world_m = plane_y_m_;
    return beeloop::BodyState::FromPlanar(s);
  }
  beeloop::BodyState DoState() const override { return ToBodyState(state_); }
  beeloop::Pose DoSensorPose() const override {
    // The sensor sits at the body centre looking along z_b (paper Fig. 3).
    return beeloop::Pose::Planar(state_.x_world_m, plane_y_m_, state_.z_world_m, state_.psi_rad);
  }
  /// The airframe's share of a design's cost (docs/cost-models.md). Not
  /// `mass_mg`: that is the mass the dynamics fly, whatever it is made of.
  beeloop::CostEstimate DoCost() const override { return {airframe_mass_mg_, flight_power_mW_}; }
  std::vector<beeloop::MetadataEntry> DoMetadata() const override {
    const auto& b = model_->parameters();
    return {{"integrator", std::string(beeloop::physics::ToString(integrator_)), {}, 0, 0},
            {"mass_kg", "", {b.mass_kg}, 1, 1},
            {"inertia_zz_kgm2", "", {b.inertia_zz_kgm2}, 1, 1},
            {"terminal_velocity_mps", "", {b.TerminalVelocityMps()}, 1, 1}};
  }

  std::unique_ptr<beeloop::physics::BodyModel> model_;
  beeloop::physics::Integrator integrator_ = beeloop::physics::Integrator::kEuler;
  beeloop::physics::PlanarState initial_, state_;
  beeloop::physics::FlightVolume volume_;
  double plane_y_m_ = 0;
  double airframe_mass_mg_ = 0;
  double flight_power_mW_ = 0;
};
BEELOOP_REGISTER_CLASS(beeloop::IPlant, PlanarBodyPlugin, "planar_body",
                       "Planar RoboBee body, paper eqs. (1)-(3)", kParams)

}  // namespace
