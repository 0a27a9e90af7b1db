#include "beeloop/physics/rigid_body_model.hpp"

#include <cmath>
#include <sstream>
#include <stdexcept>
#include <string>

namespace beeloop::physics {
namespace {

double SignedSquare(double v) { return v * std::abs(v); }

void RequirePositive(const char* field, double value) {
  if (!std::isfinite(value) || value <= 0.0) {
    std::ostringstream message;
    message << "RigidBodyParameters: " << field << " must be finite and > 0, found " << value;
    throw std::invalid_argument(message.str());
  }
}

}  // namespace

std::string_view ToString(RigidDragModel model) {
  switch (model) {
    case RigidDragModel::kNone:
      return "none";
    case RigidDragModel::kPaper:
      return "paper";
    case RigidDragModel::kStrokeAveraged:
      return "stroke_averaged";
  }
  return "unknown";
}

Eigen::Quaterniond RigidState::PlanarOrientation(double psi_rad) {
  // At psi = 0 the body's columns in world coordinates are x_b = Z, y_b = X, z_b = Y; psi turns
  // the body about z_b = +Y, which tilts x_b towards +X (docs/frames.md).
  Eigen::Matrix3d hover;
  hover << 0, 1, 0,  //
      0, 0, 1,       //
      1, 0, 0;
  return Eigen::Quaterniond(Eigen::AngleAxisd(psi_rad, Eigen::Vector3d::UnitY())) *
         Eigen::Quaterniond(hover);
}

RigidStateVector RigidState::ToVector() const {
  RigidStateVector v;
  v << position_world_m, orientation.w(), orientation.x(), orientation.y(), orientation.z(),
      velocity_world_mps, angular_velocity_body_radps;
  return v;
}

RigidState RigidState::FromVector(const RigidStateVector& v) {
  RigidState s;
  s.position_world_m = v.segment<3>(0);
  s.orientation = Eigen::Quaterniond(v(3), v(4), v(5), v(6));
  s.velocity_world_mps = v.segment<3>(7);
  s.angular_velocity_body_radps = v.segment<3>(10);
  return s;
}

bool RigidState::IsFinite() const { return ToVector().allFinite(); }

void RigidBodyParameters::Validate() const {
  RequirePositive("mass_kg", mass_kg);
  RequirePositive("inertia_kgm2.x (about x_b)", inertia_kgm2.x());
  RequirePositive("inertia_kgm2.y (about y_b)", inertia_kgm2.y());
  RequirePositive("inertia_kgm2.z (about z_b)", inertia_kgm2.z());
  if (!std::isfinite(gravity_mps2) || gravity_mps2 < 0.0) {
    std::ostringstream message;
    message << "RigidBodyParameters: gravity_mps2 must be finite and >= 0, found " << gravity_mps2;
    throw std::invalid_argument(message.str());
  }
  if (drag_model == RigidDragModel::kPaper) {
    RequirePositive("air_density_kgpm3", air_density_kgpm3);
    RequirePositive("drag_coefficient", drag_coefficient);
    RequirePositive("area_m2", area_m2);
  } else if (drag_model == RigidDragModel::kStrokeAveraged) {
    RequirePositive("wing_drag_Nspm", wing_drag_Nspm);
    RequirePositive("wing_offset_m", wing_offset_m);
    RequirePositive("body_thickness_m", body_thickness_m);
    RequirePositive("wing_length_m", wing_length_m);
  }
}

double RigidBodyParameters::RotationalDragNms() const {
  const double arm = 0.5 * body_thickness_m + 2.0 / 3.0 * wing_length_m;
  return arm * arm * wing_drag_Nspm;
}

RigidBodyModel::RigidBodyModel(const RigidBodyParameters& parameters) : parameters_(parameters) {
  parameters_.Validate();
}

BodyWrench RigidBodyModel::AeroWrenchBody(const RigidState& state,
                                          const Eigen::Vector3d& wind_world_mps) const {
  BodyWrench wrench;
  const Eigen::Quaterniond q = state.orientation.normalized();
  const Eigen::Vector3d velocity_body = q.conjugate() * state.velocity_world_mps;
  const Eigen::Vector3d wind_body = q.conjugate() * wind_world_mps;
  switch (parameters_.drag_model) {
    case RigidDragModel::kNone:
      break;
    case RigidDragModel::kPaper: {
      // Eqs. (1)-(2) per body axis; the planar model's x_b and y_b terms, and the same for z_b.
      const double k = parameters_.DragFactorNs2pm2();
      for (int i = 0; i < 3; ++i) {
        wrench.force_N(i) = k * (SignedSquare(wind_body(i)) - SignedSquare(velocity_body(i)));
      }
      break;
    }
    case RigidDragModel::kStrokeAveraged: {
      const Eigen::Vector3d r_w(parameters_.wing_offset_m, 0.0, 0.0);
      const Eigen::Vector3d& omega = state.angular_velocity_body_radps;
      const Eigen::Vector3d u = velocity_body - wind_body + omega.cross(r_w);
      // b_w was measured in the stroke plane only: no drag along the lift axis.
      const Eigen::Vector3d f(0.0, -parameters_.wing_drag_Nspm * u.y(),
                              -parameters_.wing_drag_Nspm * u.z());
      wrench.force_N = f;
      wrench.torque_Nm = r_w.cross(f);
      wrench.torque_Nm.x() -= parameters_.RotationalDragNms() * omega.x();
      break;
    }
  }
  return wrench;
}

RigidStateVector RigidBodyModel::Derivative(const RigidState& state,
                                            const RigidInput& input) const {
  const Eigen::Quaterniond q = state.orientation.normalized();
  const Eigen::Vector3d& omega = state.angular_velocity_body_radps;
  const Eigen::Vector3d& inertia = parameters_.inertia_kgm2;
  const BodyWrench aero = AeroWrenchBody(state, input.wind_world_mps);

  const Eigen::Vector3d force_body = Eigen::Vector3d(input.thrust_N, 0.0, 0.0) + aero.force_N;
  const Eigen::Vector3d acceleration_world =
      q * force_body / parameters_.mass_kg - Eigen::Vector3d(0.0, 0.0, parameters_.gravity_mps2);
  // Euler's equations: J omega' = tau - omega x (J omega).
  const Eigen::Vector3d momentum_body = inertia.cwiseProduct(omega);
  const Eigen::Vector3d angular_acceleration =
      (input.torque_body_Nm + aero.torque_Nm - omega.cross(momentum_body)).cwiseQuotient(inertia);
  // q' = 1/2 q (0, omega).
  const Eigen::Quaterniond q_dot_product =
      q * Eigen::Quaterniond(0.0, omega.x(), omega.y(), omega.z());

  RigidStateVector derivative;
  derivative << state.velocity_world_mps, 0.5 * q_dot_product.w(), 0.5 * q_dot_product.x(),
      0.5 * q_dot_product.y(), 0.5 * q_dot_product.z(), acceleration_world, angular_acceleration;
  return derivative;
}

void RigidBodyModel::CheckStep(double dt_s) {
  if (!std::isfinite(dt_s) || dt_s <= 0.0) {
    std::ostringstream message;
    message << "RigidBodyModel::Step: expected a finite time step dt_s > 0, found " << dt_s;
    throw std::invalid_argument(message.str());
  }
}

RigidState RigidBodyModel::Normalised(const RigidStateVector& v) {
  RigidState s = RigidState::FromVector(v);
  s.orientation.normalize();
  return s;
}

RigidState RigidBodyModel::Step(const RigidState& state, const RigidInput& input, double dt_s,
                                Integrator integrator) const {
  CheckStep(dt_s);
  const RigidStateVector s = state.ToVector();
  switch (integrator) {
    case Integrator::kEuler:
      return Normalised(s + dt_s * Derivative(state, input));
    case Integrator::kSemiImplicitEuler: {
      const RigidStateVector d = Derivative(state, input);
      RigidState next = state;
      next.velocity_world_mps += dt_s * d.segment<3>(7);
      next.angular_velocity_body_radps += dt_s * d.segment<3>(10);
      next.position_world_m += dt_s * next.velocity_world_mps;
      // The exact rotation of the new body rate over the step, applied in body axes.
      const Eigen::Vector3d rotation = dt_s * next.angular_velocity_body_radps;
      const double angle = rotation.norm();
      if (angle > 0.0) {
        next.orientation =
            next.orientation * Eigen::Quaterniond(Eigen::AngleAxisd(angle, rotation / angle));
      }
      next.orientation.normalize();
      return next;
    }
    case Integrator::kRk4: {
      const auto f = [&](const RigidStateVector& v) {
        return Derivative(RigidState::FromVector(v), input);
      };
      const RigidStateVector k1 = f(s);
      const RigidStateVector k2 = f(s + 0.5 * dt_s * k1);
      const RigidStateVector k3 = f(s + 0.5 * dt_s * k2);
      const RigidStateVector k4 = f(s + dt_s * k3);
      return Normalised(s + dt_s / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4));
    }
  }
  throw std::invalid_argument("RigidBodyModel::Step: unknown Integrator value");
}

double RigidBodyModel::KineticEnergyJ(const RigidState& state) const {
  const Eigen::Vector3d& omega = state.angular_velocity_body_radps;
  return 0.5 * parameters_.mass_kg * state.velocity_world_mps.squaredNorm() +
         0.5 * omega.dot(parameters_.inertia_kgm2.cwiseProduct(omega));
}

Eigen::Vector3d RigidBodyModel::AngularMomentumWorld(const RigidState& state) const {
  return state.orientation.normalized() *
         parameters_.inertia_kgm2.cwiseProduct(state.angular_velocity_body_radps);
}

}  // namespace beeloop::physics
