// Prints the default 6-DOF hover design as JSON, for rigid_hover_care_test.py to check against
// scipy's CARE solution on a linear model it derives on its own.
#include <Eigen/Core>
#include <iomanip>
#include <iostream>

#include "beeloop/control/rigid_hover.hpp"

namespace {

void PrintMatrix(const char* name, const Eigen::MatrixXd& m, bool last = false) {
  std::cout << "  \"" << name << "\": [";
  for (Eigen::Index i = 0; i < m.rows(); ++i) {
    std::cout << (i ? ", [" : "[");
    for (Eigen::Index j = 0; j < m.cols(); ++j) std::cout << (j ? ", " : "") << m(i, j);
    std::cout << "]";
  }
  std::cout << "]" << (last ? "\n" : ",\n");
}

}  // namespace

int main() {
  const beeloop::physics::RigidBodyParameters p;
  const beeloop::control::RigidHoverDesign design = beeloop::control::DesignRigidHover(p);
  std::cout << std::setprecision(17) << "{\n";
  std::cout << "  \"mass_kg\": " << p.mass_kg << ",\n  \"gravity_mps2\": " << p.gravity_mps2
            << ",\n  \"wing_drag_Nspm\": " << p.wing_drag_Nspm
            << ",\n  \"wing_offset_m\": " << p.wing_offset_m
            << ",\n  \"body_thickness_m\": " << p.body_thickness_m
            << ",\n  \"wing_length_m\": " << p.wing_length_m << ",\n";
  PrintMatrix("inertia_kgm2", p.inertia_kgm2.transpose());
  PrintMatrix("Q", design.Q);
  PrintMatrix("R", design.R);
  PrintMatrix("K", design.K);
  PrintMatrix("poles_re", design.closed_loop_poles.real().transpose());
  PrintMatrix("poles_im", design.closed_loop_poles.imag().transpose(), true);
  std::cout << "}\n";
}
