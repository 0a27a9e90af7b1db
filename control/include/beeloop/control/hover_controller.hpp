#pragma once

#include <Eigen/Core>

#include "beeloop/control/linearization.hpp"
#include "beeloop/physics/body_parameters.hpp"

namespace beeloop::control {

/// Actuator bounds of the saturation block (paper Section II-E: 0 < F < 2 F_g, |tau| < 1e-6 N m).
struct ActuatorLimits {
  double thrust_min_N = 0.0;                ///< lower thrust bound [N]
  double thrust_max_weight_multiple = 2.0;  ///< upper thrust bound as a multiple of m g
  double torque_max_Nm = 1e-6;              ///< symmetric torque bound [N m]

  /// Throws std::invalid_argument unless 0 <= thrust_min_N < thrust_max and torque_max_Nm > 0.
  void Validate(const physics::BodyParameters& parameters) const;
};

/// Default closed-loop poles [1/s] (docs/control.md): vertical -4 +- 3i (zeta 0.8),
/// lateral -3 +- 3i and attitude -6 +- 6i (zeta 0.71). Chosen to stay stable and well damped
/// when run in discrete time at 40..120 Hz with one period of delay and a zero-order hold.
[[nodiscard]] Eigen::VectorXcd DefaultHoverPoles();

/// Default LQR weights (Bryson's rule): Q = diag(1/0.05^2, 1/0.2^2, 1/0.1^2, 1/0.2^2,
/// 1/0.1^2, 1/1^2), R = diag(1/(0.25 m g)^2, 1/(0.1e-6)^2).
[[nodiscard]] Eigen::MatrixXd DefaultLqrStateWeight();
[[nodiscard]] Eigen::MatrixXd DefaultLqrInputWeight(const physics::BodyParameters& parameters);

/// Output of one controller evaluation.
struct HoverCommand {
  double thrust_N = 0.0;               ///< saturated F [N]
  double torque_Nm = 0.0;              ///< saturated tau [N m]
  double thrust_unsaturated_N = 0.0;   ///< F before saturation [N]
  double torque_unsaturated_Nm = 0.0;  ///< tau before saturation [N m]
  bool thrust_saturated = false;
  bool torque_saturated = false;
};

/// State-feedback hover controller of paper Fig. 8: u = u_hover - K (x_hat - x_setpoint),
/// u_hover = [m g, 0], then the saturation block. K comes from pole placement on the hover
/// linearisation (as the paper does with MATLAB's `place`) or from LQR.
class HoverController final {
 public:
  /// Pole placement with DefaultHoverPoles().
  explicit HoverController(const physics::BodyParameters& parameters,
                           const ActuatorLimits& limits = {});

  /// Pole placement on LinearizeHoverAnalytic(parameters). Throws PolePlacementError or
  /// std::invalid_argument as PlacePoles does.
  [[nodiscard]] static HoverController WithPoles(const physics::BodyParameters& parameters,
                                                 const Eigen::VectorXcd& poles,
                                                 const ActuatorLimits& limits = {});
  /// LQR on LinearizeHoverAnalytic(parameters), Q 6x6, R 2x2. Throws LqrError or
  /// std::invalid_argument as SolveLqr does.
  [[nodiscard]] static HoverController WithLqr(const physics::BodyParameters& parameters,
                                               const Eigen::MatrixXd& Q, const Eigen::MatrixXd& R,
                                               const ActuatorLimits& limits = {});

  /// u = sat(u_hover - K (estimate - setpoint)). A non-finite estimate gives a non-finite
  /// unsaturated command and the hover input after saturation is NOT substituted: the
  /// saturated command is then NaN too, so that the run is reported as diverged.
  [[nodiscard]] HoverCommand Compute(const HoverState& estimate,
                                     const HoverState& setpoint = HoverState::Zero()) const;

  [[nodiscard]] const Eigen::MatrixXd& A() const { return model_.A; }  ///< 6 x 6
  [[nodiscard]] const Eigen::MatrixXd& B() const { return model_.B; }  ///< 6 x 2
  [[nodiscard]] const Eigen::MatrixXd& K() const { return K_; }        ///< 2 x 6
  /// Requested poles (empty for LQR) and eig(A - B K).
  [[nodiscard]] const Eigen::VectorXcd& requested_poles() const { return requested_; }
  [[nodiscard]] const Eigen::VectorXcd& achieved_poles() const { return achieved_; }
  /// [m g, 0].
  [[nodiscard]] HoverInput hover_input() const { return u_hover_; }
  [[nodiscard]] const ActuatorLimits& limits() const { return limits_; }
  [[nodiscard]] double thrust_max_N() const { return thrust_max_N_; }

 private:
  HoverController(const physics::BodyParameters& parameters, const ActuatorLimits& limits,
                  Eigen::MatrixXd K, Eigen::VectorXcd requested, Eigen::VectorXcd achieved);

  LinearModel model_;
  ActuatorLimits limits_;
  Eigen::MatrixXd K_;
  Eigen::VectorXcd requested_;
  Eigen::VectorXcd achieved_;
  HoverInput u_hover_;
  double thrust_max_N_ = 0.0;
};

}  // namespace beeloop::control
