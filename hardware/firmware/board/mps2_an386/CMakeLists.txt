# The bridge-board firmware for QEMU's mps2-an386 (a Cortex-M4 with FPU, the
# NUCLEO build's core and compiler flags), for running the ARM binary in CI:
# the portable firmware core and the Cortex-M start-up shared with the
# STM32F4 board, plus this board's UART (CMSDK APB UART0 on QEMU's
# -serial) and clock (CMSDK APB timer 0). The board carries no FireflySmall:
# its chip bus is a synthetic chip (src/synthetic_chip_bus.hpp). A standalone
# project, cross-compiled with arm-none-eabi-gcc:
#   cmake -S hardware/firmware/board/mps2_an386 -B build/firmware-mps2 \
#     -DCMAKE_TOOLCHAIN_FILE=$PWD/hardware/firmware/board/common/arm-none-eabi.cmake
#   cmake --build build/firmware-mps2
#   qemu-system-arm -machine mps2-an386 -display none -monitor none -serial pty \
#     -icount shift=0 -kernel build/firmware-mps2/beeloop_firmware_mps2_an386.elf
cmake_minimum_required(VERSION 3.22)
if(NOT CMAKE_TOOLCHAIN_FILE)
  set(CMAKE_TOOLCHAIN_FILE "${CMAKE_CURRENT_SOURCE_DIR}/../common/arm-none-eabi.cmake")
endif()
project(beeloop_firmware_mps2_an386 LANGUAGES C CXX)

include(${CMAKE_CURRENT_SOURCE_DIR}/../common/firmware_target.cmake)
set(target beeloop_firmware_mps2_an386)
beeloop_firmware_target(${target} "${CMAKE_CURRENT_SOURCE_DIR}/mps2_an386.ld"
  SOURCES src/startup.cpp src/main.cpp)
target_include_directories(${target} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
