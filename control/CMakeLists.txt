# Hover controllers (paper Section II-E): linearisation, pole placement (KNV / MATLAB `place`),
# LQR, flow-based state estimate. Eigen only, plus beeloop::physics for the model parameters.
beeloop_add_library(NAME control
  SOURCES src/linearization.cpp src/pole_placement.cpp src/lqr.cpp src/flow_state_estimator.cpp
          src/hover_controller.cpp src/rigid_hover.cpp src/flow_state_estimator_3d.cpp
  DEPS Eigen3::Eigen beeloop::physics)
# InvalidConfigField; header-only, so no link dependency on core.
target_include_directories(beeloop_control PUBLIC
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/core/include>)

beeloop_add_test(NAME control_test
  SOURCES test/linearization_test.cpp test/pole_placement_test.cpp test/lqr_test.cpp
          test/flow_state_estimator_test.cpp test/hover_controller_test.cpp
          test/rigid_hover_test.cpp test/flow_state_estimator_3d_test.cpp
  DEPS beeloop::control)

# The 6-DOF hover LQR against scipy's CARE solution on a hand-derived linear model.
if(BEELOOP_BUILD_TESTS)
  add_executable(rigid_hover_design_dump test/rigid_hover_design_dump.cpp)
  target_compile_options(rigid_hover_design_dump PRIVATE ${BEELOOP_WARNING_FLAGS})
  target_link_libraries(rigid_hover_design_dump PRIVATE beeloop::control)
  add_test(NAME control.rigid_hover_care
           COMMAND ${BEELOOP_TEST_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/test/rigid_hover_care_test.py
                   $<TARGET_FILE:rigid_hover_design_dump>)
endif()
