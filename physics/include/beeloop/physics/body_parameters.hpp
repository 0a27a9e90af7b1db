#pragma once

namespace beeloop::physics {

/// How the aerodynamic terms of eqs. (1)-(2) combine wind and body velocity.
enum class DragModel {
  /// The paper's form: 1/2 rho C A (sgn(v_w)|v_w|^2 - sgn(v)|v|^2) per body axis, i.e. a wind
  /// force and a damping force superposed (default: this is what the paper simulates).
  kPaperSuperposition,
  /// Drag on the air velocity relative to the body: 1/2 rho C A sgn(v_w - v)|v_w - v|^2.
  /// Agrees with the paper's form when either velocity is zero; offered for comparison.
  kRelativeVelocity,
};

/// Physical parameters of the planar RoboBee body. Defaults and their sources are in
/// docs/physics.md.
struct BodyParameters {
  /// Vehicle mass [kg]. The paper gives "approximately 500 mg" (Section I).
  double mass_kg = 500e-6;
  /// Moment of inertia about z_b [kg m^2]: 1.31 g mm^2 from the paper's SolidWorks model.
  double inertia_zz_kgm2 = 1.31e-9;
  /// Air density at sea level [kg/m^3] (paper Section II-A).
  double air_density_kgpm3 = 1.2;
  /// Bluff-body drag coefficient of a cube (paper Section II-A).
  double drag_coefficient = 1.05;
  /// Wetted area of the body [m^2]: 1 cm^2 (paper Section II-A).
  double area_m2 = 1e-4;
  /// Gravitational acceleration [m/s^2], acting along -Z.
  double gravity_mps2 = 9.81;
  /// Form of the aerodynamic terms.
  DragModel drag_model = DragModel::kPaperSuperposition;

  /// Throws std::invalid_argument naming the field if any value is not finite and positive.
  void Validate() const;

  /// Weight m g [N]: the hover thrust.
  [[nodiscard]] double WeightN() const { return mass_kg * gravity_mps2; }
  /// Drag factor 1/2 rho C A [N s^2/m^2].
  [[nodiscard]] double DragFactorNs2pm2() const {
    return 0.5 * air_density_kgpm3 * drag_coefficient * area_m2;
  }
  /// Terminal fall speed sqrt(2 m g / (rho C A)) [m/s] with no thrust.
  [[nodiscard]] double TerminalVelocityMps() const;
};

}  // namespace beeloop::physics
