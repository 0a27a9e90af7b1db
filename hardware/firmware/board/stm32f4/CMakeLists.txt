# Bare-metal firmware for the NUCLEO-F446RE bridge board: the portable
# firmware core (hardware/firmware/src) plus this board's HAL. A standalone
# project, cross-compiled with arm-none-eabi-gcc:
#   cmake -S hardware/firmware/board/stm32f4 -B build/firmware-stm32f4 \
#     -DCMAKE_TOOLCHAIN_FILE=$PWD/hardware/firmware/board/common/arm-none-eabi.cmake
#   cmake --build build/firmware-stm32f4
# Produces beeloop_firmware_stm32f4.elf / .bin / .map and prints their size.
#
# CMake resolves a relative CMAKE_TOOLCHAIN_FILE against the build tree and
# then this source tree, never the working directory: give an absolute path,
# or none, and this file's own toolchain is used.
cmake_minimum_required(VERSION 3.22)
if(NOT CMAKE_TOOLCHAIN_FILE)
  set(CMAKE_TOOLCHAIN_FILE "${CMAKE_CURRENT_SOURCE_DIR}/../common/arm-none-eabi.cmake")
endif()
project(beeloop_firmware_stm32f4 LANGUAGES C CXX)

if(NOT CMAKE_CROSSCOMPILING OR NOT CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  message(FATAL_ERROR
    "beeloop_firmware_stm32f4 is cross-compiled: configure with "
    "-DCMAKE_TOOLCHAIN_FILE=${CMAKE_CURRENT_SOURCE_DIR}/../common/arm-none-eabi.cmake "
    "(Debian packages gcc-arm-none-eabi libnewlib-arm-none-eabi "
    "libstdc++-arm-none-eabi-newlib); found ${CMAKE_CXX_COMPILER_ID} "
    "${CMAKE_CXX_COMPILER}")
endif()

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)

set(BEELOOP_STM32F4_BAUD 2000000 CACHE STRING
  "USART2 baud rate to the ST-LINK virtual COM port (the host's serial config must match)")

get_filename_component(firmware_dir "${CMAKE_CURRENT_SOURCE_DIR}/../.." ABSOLUTE)
get_filename_component(common_dir "${CMAKE_CURRENT_SOURCE_DIR}/../common" ABSOLUTE)
set(linker_script "${CMAKE_CURRENT_SOURCE_DIR}/stm32f446re.ld")
set(target beeloop_firmware_stm32f4)

add_executable(${target}
  ${firmware_dir}/src/firefly_chip.cpp
  ${firmware_dir}/src/protocol.cpp
  ${firmware_dir}/src/firmware_core.cpp
  ${firmware_dir}/src/fixed_flow.cpp
  ${firmware_dir}/src/hover_law.cpp
  src/startup.cpp
  src/system_clock.cpp
  src/tim2_micros_clock.cpp
  src/gpio_adc_chip_bus.cpp
  src/usart2_serial_link.cpp
  ${common_dir}/src/stack_paint.cpp
  src/main.cpp)
set_target_properties(${target} PROPERTIES SUFFIX ".elf"
                      LINK_DEPENDS "${linker_script};${common_dir}/cortex_m_sections.ld")
# core/include for beeloop/core/firefly_array.hpp alone: the chip's array and binning
# limits, freestanding, shared with the host's sensor model.
target_include_directories(${target} PRIVATE
  ${firmware_dir}/include
  ${firmware_dir}/../../core/include
  ${common_dir}/include
  ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_compile_definitions(${target} PRIVATE BEELOOP_STM32F4_BAUD=${BEELOOP_STM32F4_BAUD})
# -g costs no flash: debug info stays in the .elf, for gdb over OpenOCD / st-util.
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

add_custom_command(TARGET ${target} POST_BUILD
  COMMAND ${BEELOOP_ARM_OBJCOPY} -O binary $<TARGET_FILE:${target}>
          $<TARGET_FILE_DIR:${target}>/${target}.bin
  COMMAND ${BEELOOP_ARM_SIZE} $<TARGET_FILE:${target}>
  COMMENT "${target}: .bin and size"
  VERBATIM)
# The hover law's floats as the host-compiled core computes them (no fused
# multiply-adds): the same bits on the board and on the host.
set_source_files_properties(${firmware_dir}/src/hover_law.cpp PROPERTIES COMPILE_OPTIONS
                            "-ffp-contract=off")
