#pragma once
/// A 6-DOF flapping-wing body: Newton-Euler in body axes for the rotation,
/// Newton in the world frame for the translation, unit quaternion attitude.
///
/// Frames (docs/frames.md): world X and Y horizontal, Z up; body x_b the lift
/// axis, z_b the camera axis, y_b = z_b x x_b. The paper's planar body
/// (eqs. 1-3) is the case where the motion stays in the X-Z plane, z_b stays
/// along +Y and only the torque about z_b acts; body_model.hpp's BodyModel
/// integrates that case directly.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <limits>
#include <string_view>

#include "beeloop/physics/body_model.hpp"

namespace beeloop::physics {

/// 13 numbers: position (3), quaternion w, x, y, z (4), world velocity (3), body rates (3).
using RigidStateVector = Eigen::Matrix<double, 13, 1>;

/// True state of the rigid body.
struct RigidState {
  Eigen::Vector3d position_world_m = Eigen::Vector3d::Zero();
  /// Body to world: v_world = orientation * v_body. Kept unit by the model.
  Eigen::Quaterniond orientation = Eigen::Quaterniond::Identity();
  Eigen::Vector3d velocity_world_mps = Eigen::Vector3d::Zero();
  Eigen::Vector3d angular_velocity_body_radps = Eigen::Vector3d::Zero();

  /// The attitude of the paper's planar model, psi about z_b taking Z to x_b, with the body
  /// otherwise at hover (x_b = +Z, y_b = +X, z_b = +Y at psi = 0; docs/frames.md).
  [[nodiscard]] static Eigen::Quaterniond PlanarOrientation(double psi_rad);

  [[nodiscard]] RigidStateVector ToVector() const;
  /// The quaternion part is taken as given (not normalised).
  [[nodiscard]] static RigidState FromVector(const RigidStateVector& v);
  [[nodiscard]] bool IsFinite() const;
};

/// Aerodynamic model of RigidBodyModel.
enum class RigidDragModel {
  kNone,  ///< vacuum: no aerodynamic force or moment (tests, analysis)
  /// The paper's bluff-body terms of eqs. (1)-(2), per body axis and extended to z_b:
  /// 1/2 rho C A (sgn(w_i)|w_i|^2 - sgn(v_i)|v_i|^2), wind and body velocity in body axes.
  /// No moment.
  kPaper,
  /// Stroke-averaged wing drag (Fuller et al. 2014, J. R. Soc. Interface 11:20140281): a linear
  /// drag -b_w u in the stroke plane (y_b, z_b) on the air velocity u of the wings' centre of
  /// pressure, r_w above the centre of mass along x_b (u = v_body - wind_body + omega x r_w), its
  /// moment r_w x f, and a rotational drag -c_w omega_x about the lift axis.
  kStrokeAveraged,
};

/// "none", "paper", "stroke_averaged".
[[nodiscard]] std::string_view ToString(RigidDragModel model);

/// Physical parameters of the 6-DOF body. Defaults: the robotic fly of Fuller et al. 2014
/// (111 mg; inertia 1.5, 1.5, 0.5 x 1e-9 kg m^2 with the lift axis last in their frame, first
/// here); docs/physics.md gives every source.
struct RigidBodyParameters {
  double mass_kg = 111e-6;
  /// Principal moments about x_b (lift axis), y_b, z_b [kg m^2].
  Eigen::Vector3d inertia_kgm2 = Eigen::Vector3d(0.5e-9, 1.5e-9, 1.5e-9);
  /// Along -Z [m/s^2]; 0 is allowed (tests of free rotation).
  double gravity_mps2 = 9.81;
  RigidDragModel drag_model = RigidDragModel::kStrokeAveraged;
  // kPaper (paper Section II-A).
  double air_density_kgpm3 = 1.2;
  double drag_coefficient = 1.05;
  double area_m2 = 1e-4;
  // kStrokeAveraged (Fuller et al. 2014).
  double wing_drag_Nspm = 2.0e-4;    ///< b_w, wind-tunnel measured in the stroke plane
  double wing_offset_m = 7e-3;       ///< r_w, centre of pressure above the centre of mass
  double body_thickness_m = 2.5e-3;  ///< h, for the rotational drag
  double wing_length_m = 15e-3;      ///< l_wing, for the rotational drag

  /// Throws std::invalid_argument naming the field for a value that is not finite and positive
  /// (gravity: not finite or negative).
  void Validate() const;

  [[nodiscard]] double WeightN() const { return mass_kg * gravity_mps2; }
  /// 1/2 rho C A [N s^2/m^2] (kPaper).
  [[nodiscard]] double DragFactorNs2pm2() const {
    return 0.5 * air_density_kgpm3 * drag_coefficient * area_m2;
  }
  /// c_w = (h/2 + 2/3 l_wing)^2 b_w [N m s]: rotational drag about x_b (kStrokeAveraged).
  [[nodiscard]] double RotationalDragNms() const;
};

/// Inputs held over one step (zero-order hold).
struct RigidInput {
  double thrust_N = 0.0;                                     ///< along +x_b
  Eigen::Vector3d torque_body_Nm = Eigen::Vector3d::Zero();  ///< about x_b, y_b, z_b
  Eigen::Vector3d wind_world_mps = Eigen::Vector3d::Zero();  ///< air velocity, world frame
};

/// A force and a moment about the centre of mass, both in body axes.
struct BodyWrench {
  Eigen::Vector3d force_N = Eigen::Vector3d::Zero();
  Eigen::Vector3d torque_Nm = Eigen::Vector3d::Zero();
};

class RigidBodyModel final {
 public:
  /// Throws std::invalid_argument if the parameters fail Validate().
  explicit RigidBodyModel(const RigidBodyParameters& parameters);

  [[nodiscard]] const RigidBodyParameters& parameters() const { return parameters_; }

  /// Aerodynamic force and moment in body axes for the state in the given wind.
  [[nodiscard]] BodyWrench AeroWrenchBody(const RigidState& state,
                                          const Eigen::Vector3d& wind_world_mps) const;

  /// d/dt of state.ToVector(). The quaternion's rate is 1/2 q (0, omega) of the normalised q.
  [[nodiscard]] RigidStateVector Derivative(const RigidState& state, const RigidInput& input) const;

  /// Advances by dt_s (finite, > 0; std::invalid_argument otherwise) and renormalises the
  /// quaternion. kEuler: explicit Euler. kSemiImplicitEuler: velocities and rates first, then
  /// the position with the new velocity and the attitude by the exact rotation of the new rate
  /// over the step. kRk4: classical RK4 on all 13 numbers.
  [[nodiscard]] RigidState Step(const RigidState& state, const RigidInput& input, double dt_s,
                                Integrator integrator = Integrator::kRk4) const;

  /// As Step, with the wind from `wind_at(time, stage state)` (returning Eigen::Vector3d)
  /// wherever the scheme evaluates the dynamics: once for the Euler schemes, at RK4's four
  /// stages otherwise, so that RK4 stays fourth order under a gust. input.wind_world_mps is
  /// not used.
  template <typename WindAt>
  [[nodiscard]] RigidState StepInWind(const RigidState& state, RigidInput input, double time_s,
                                      double dt_s, Integrator integrator, WindAt&& wind_at) const {
    if (integrator != Integrator::kRk4) {
      input.wind_world_mps = wind_at(time_s, state);
      return Step(state, input, dt_s, integrator);
    }
    CheckStep(dt_s);
    const auto f = [&](double t, const RigidStateVector& v) {
      const RigidState stage = RigidState::FromVector(v);
      input.wind_world_mps = wind_at(t, stage);
      return Derivative(stage, input);
    };
    const RigidStateVector s = state.ToVector();
    const RigidStateVector k1 = f(time_s, s);
    const RigidStateVector k2 = f(time_s + 0.5 * dt_s, s + 0.5 * dt_s * k1);
    const RigidStateVector k3 = f(time_s + 0.5 * dt_s, s + 0.5 * dt_s * k2);
    const RigidStateVector k4 = f(time_s + dt_s, s + dt_s * k3);
    return Normalised(s + dt_s / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4));
  }

  /// Translational plus rotational kinetic energy [J].
  [[nodiscard]] double KineticEnergyJ(const RigidState& state) const;
  /// Angular momentum about the centre of mass in the world frame, R J omega [kg m^2/s].
  [[nodiscard]] Eigen::Vector3d AngularMomentumWorld(const RigidState& state) const;

 private:
  static void CheckStep(double dt_s);
  static RigidState Normalised(const RigidStateVector& v);

  RigidBodyParameters parameters_;
};

}  // namespace beeloop::physics
