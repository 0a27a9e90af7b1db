# RoboBee body physics: the planar model of paper Section II-D, eqs. (1)-(3), and the
# 6-DOF rigid body it is the constrained case of. Eigen only.
beeloop_add_library(NAME physics
  SOURCES src/body_parameters.cpp src/planar_state.cpp src/body_model.cpp src/flight_volume.cpp
          src/rigid_body_model.cpp
  DEPS Eigen3::Eigen)

beeloop_add_test(NAME physics_test
  SOURCES test/body_parameters_test.cpp test/planar_state_test.cpp test/body_model_test.cpp
          test/flight_volume_test.cpp test/rigid_body_model_test.cpp
  DEPS beeloop::physics)
