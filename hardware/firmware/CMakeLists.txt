# The bridge board's firmware core: portable, freestanding C++ (no exceptions,
# no heap), built here for the host (the chip layer of the GPIO driver, the
# emulated board) and cross-compiled for the board in board/ (a separate
# CMake project with its own toolchain; `scripts/beeloop.sh firmware`).
beeloop_add_library(NAME firmware
  SOURCES src/firefly_chip.cpp src/fixed_flow.cpp src/hover_law.cpp src/protocol.cpp
    src/firmware_core.cpp)
# The hover law's floats: no fused multiply-adds, so that this build and the
# ARM binary (board/) give the same bits.
set_source_files_properties(src/hover_law.cpp PROPERTIES COMPILE_OPTIONS "-ffp-contract=off")
# The chip's array and binning limits (beeloop/core/firefly_array.hpp, freestanding and
# header-only) are shared with the sensor model; no link dependency on core.
target_include_directories(beeloop_firmware PUBLIC
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/core/include>)

if(BEELOOP_BUILD_TESTS)
  beeloop_add_test(NAME firmware_test
    SOURCES test/protocol_test.cpp test/firefly_chip_test.cpp test/firmware_core_test.cpp
      test/fixed_flow_test.cpp
    DEPS beeloop::firmware)
  # The board's fixed-point flow against the host's float flow library, on
  # the flow suite's natural textures.
  find_package(OpenCV REQUIRED COMPONENTS core imgproc)  # the suite's Fourier shifts
  beeloop_add_test(NAME fixed_flow_accuracy_test
    SOURCES test/fixed_flow_accuracy_test.cpp
    DEPS beeloop::firmware beeloop::flow ${OpenCV_LIBS})
  if(TARGET fixed_flow_accuracy_test)
    target_include_directories(fixed_flow_accuracy_test PRIVATE ${PROJECT_SOURCE_DIR}/flow/test)
    target_compile_definitions(fixed_flow_accuracy_test PRIVATE
      BEELOOP_FLOW_TEXTURE_DIR="${PROJECT_SOURCE_DIR}/flow/test/data/textures")
  endif()
endif()
