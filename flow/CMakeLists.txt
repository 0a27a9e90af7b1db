find_package(OpenCV REQUIRED COMPONENTS core imgproc video)

beeloop_add_library(NAME flow
  SOURCES
    src/flow_algorithm.cpp
    src/image_interpolation.cpp
    src/lucas_kanade.cpp
    src/lucas_kanade_opencv.cpp
    src/make_flow_algorithm.cpp
    src/rigid_motion.cpp
    src/synthetic.cpp
  PRIVATE_DEPS ${OpenCV_LIBS} Eigen3::Eigen)
# Only image.hpp (header-only) is used from core.
target_include_directories(beeloop_flow PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/core/include>)
# sqrt must not set errno, or GCC will not vectorise the per-pixel solve. No
# reassociation flags: results stay bit-identical to the written order.
set_source_files_properties(src/lucas_kanade.cpp PROPERTIES COMPILE_OPTIONS "-fno-math-errno;-fno-trapping-math")

beeloop_add_test(NAME flow_test
  SOURCES
    test/flow_algorithm_test.cpp
    test/image_interpolation_test.cpp
    test/lucas_kanade_test.cpp
    test/lucas_kanade_opencv_test.cpp
    test/make_flow_algorithm_test.cpp
    test/measured_instructions_test.cpp
    test/natural_texture_accuracy_test.cpp
    test/rigid_motion_test.cpp
    test/response_input_test.cpp
    test/rotational_response_test.cpp
    test/synthetic_test.cpp
  DEPS beeloop::flow Eigen3::Eigen ${OpenCV_LIBS})
if(TARGET flow_test)
  # test/ for the shared fixtures; src/ for the internal kernels tested on their own.
  target_include_directories(flow_test PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/test ${CMAKE_CURRENT_SOURCE_DIR}/src)
  # Photographic textures of the natural-texture accuracy suite (test/data/textures/README.md).
  target_compile_definitions(flow_test PRIVATE
    BEELOOP_FLOW_TEXTURE_DIR="${CMAKE_CURRENT_SOURCE_DIR}/test/data/textures"
    # The ARM binary's measured instructions, which core/measured_instructions.hpp holds.
    BEELOOP_BOARD_INSTRUCTIONS_CSV="${PROJECT_SOURCE_DIR}/docs/data/board_instructions.csv")
endif()
