# Hover controller (paper Section II-E): linearisation, pole placement (KNV / MATLAB `place`),
# LQR, flow-based state estimate. Eigen only, plus beeloop::physics for the model parameters.
beeloop_add_library(NAME control
  SOURCES src/linearization.cpp src/pole_placement.cpp src/lqr.cpp src/flow_state_estimator.cpp
          src/hover_controller.cpp
  DEPS Eigen3::Eigen beeloop::physics)
# InvalidConfigField; header-only, so no link dependency on core.
target_include_directories(beeloop_control PUBLIC
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/core/include>)

beeloop_add_test(NAME control_test
  SOURCES test/linearization_test.cpp test/pole_placement_test.cpp test/lqr_test.cpp
          test/flow_state_estimator_test.cpp test/hover_controller_test.cpp
  DEPS beeloop::control)
