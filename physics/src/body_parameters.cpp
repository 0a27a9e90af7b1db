#include "beeloop/physics/body_parameters.hpp"

#include <cmath>
#include <sstream>
#include <stdexcept>

namespace beeloop::physics {
namespace {

void RequirePositive(const char* name, double value) {
  if (!std::isfinite(value) || value <= 0.0) {
    std::ostringstream message;
    message << "BodyParameters." << name << ": expected a finite value > 0, found " << value;
    throw std::invalid_argument(message.str());
  }
}

}  // namespace

void BodyParameters::Validate() const {
  RequirePositive("mass_kg", mass_kg);
  RequirePositive("inertia_zz_kgm2", inertia_zz_kgm2);
  RequirePositive("air_density_kgpm3", air_density_kgpm3);
  RequirePositive("drag_coefficient", drag_coefficient);
  RequirePositive("area_m2", area_m2);
  RequirePositive("gravity_mps2", gravity_mps2);
  if (drag_model != DragModel::kPaperSuperposition && drag_model != DragModel::kRelativeVelocity) {
    throw std::invalid_argument(
        "BodyParameters.drag_model: expected kPaperSuperposition or "
        "kRelativeVelocity, found an out-of-range value");
  }
}

double BodyParameters::TerminalVelocityMps() const {
  return std::sqrt(WeightN() / DragFactorNs2pm2());
}

}  // namespace beeloop::physics
