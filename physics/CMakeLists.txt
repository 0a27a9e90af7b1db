# Planar RoboBee body physics (paper Section II-D, eqs. (1)-(3)). Eigen only.
beeloop_add_library(NAME physics
  SOURCES src/body_parameters.cpp src/planar_state.cpp src/body_model.cpp src/flight_volume.cpp
  DEPS Eigen3::Eigen)

beeloop_add_test(NAME physics_test
  SOURCES test/body_parameters_test.cpp test/planar_state_test.cpp test/body_model_test.cpp
          test/flight_volume_test.cpp
  DEPS beeloop::physics)
