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

if(NOT CMAKE_CROSSCOMPILING OR NOT CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  message(FATAL_ERROR
    "beeloop_firmware_mps2_an386 is cross-compiled: configure with "
    "-DCMAKE_TOOLCHAIN_FILE=${CMAKE_CURRENT_SOURCE_DIR}/../common/arm-none-eabi.cmake")
endif()

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)

get_filename_component(firmware_dir "${CMAKE_CURRENT_SOURCE_DIR}/../.." ABSOLUTE)
get_filename_component(common_dir "${CMAKE_CURRENT_SOURCE_DIR}/../common" ABSOLUTE)
set(linker_script "${CMAKE_CURRENT_SOURCE_DIR}/mps2_an386.ld")
set(target beeloop_firmware_mps2_an386)

add_executable(${target}
  ${firmware_dir}/src/firefly_chip.cpp
  ${firmware_dir}/src/protocol.cpp
  ${firmware_dir}/src/firmware_core.cpp
  ${firmware_dir}/src/fixed_flow.cpp
  ${firmware_dir}/src/hover_law.cpp
  ${common_dir}/src/stack_paint.cpp
  src/startup.cpp
  src/main.cpp)
set_target_properties(${target} PROPERTIES SUFFIX ".elf"
                      LINK_DEPENDS "${linker_script};${common_dir}/cortex_m_sections.ld")
target_include_directories(${target} PRIVATE
  ${firmware_dir}/include
  ${firmware_dir}/../../core/include
  ${common_dir}/include
  ${CMAKE_CURRENT_SOURCE_DIR}/src)
# The NUCLEO build's flags (board/stm32f4/CMakeLists.txt).
target_compile_options(${target} PRIVATE
  -Os -g
  -ffunction-sections -fdata-sections
  -fno-exceptions -fno-rtti -fno-threadsafe-statics
  -Wall -Wextra)
target_link_options(${target} PRIVATE
  -T${linker_script} -L${common_dir}
  -nostartfiles
  -specs=nano.specs -specs=nosys.specs
  -Wl,--gc-sections
  -Wl,-Map=$<TARGET_FILE_DIR:${target}>/${target}.map
  -Wl,--print-memory-usage)
set_source_files_properties(${firmware_dir}/src/hover_law.cpp PROPERTIES COMPILE_OPTIONS
                            "-ffp-contract=off")
add_custom_command(TARGET ${target} POST_BUILD
  COMMAND ${BEELOOP_ARM_SIZE} $<TARGET_FILE:${target}>
  COMMENT "${target}: size"
  VERBATIM)
