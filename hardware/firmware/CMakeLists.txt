# The bridge board's firmware core: portable, freestanding C++ (no exceptions,
# no heap), built here for the host (the chip layer of the GPIO driver, the
# emulated board) and cross-compiled for the board in board/ (a separate
# CMake project with its own toolchain; `scripts/beeloop.sh firmware`).
beeloop_add_library(NAME firmware
  SOURCES src/firefly_chip.cpp src/protocol.cpp src/firmware_core.cpp)
# The chip's array and binning limits (beeloop/core/firefly_array.hpp, freestanding and
# header-only) are shared with the sensor model; no link dependency on core.
target_include_directories(beeloop_firmware PUBLIC
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/core/include>)

if(BEELOOP_BUILD_TESTS)
  beeloop_add_test(NAME firmware_test
    SOURCES test/protocol_test.cpp test/firefly_chip_test.cpp test/firmware_core_test.cpp
    DEPS beeloop::firmware)
endif()
