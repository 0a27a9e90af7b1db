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

set(BEELOOP_STM32F4_BAUD 2000000 CACHE STRING
  "USART2 baud rate to the ST-LINK virtual COM port (the host's serial config must match)")

include(${CMAKE_CURRENT_SOURCE_DIR}/../common/firmware_target.cmake)
set(target beeloop_firmware_stm32f4)
beeloop_firmware_target(${target} "${CMAKE_CURRENT_SOURCE_DIR}/stm32f446re.ld"
  SOURCES
    src/startup.cpp
    src/system_clock.cpp
    src/tim2_micros_clock.cpp
    src/gpio_adc_chip_bus.cpp
    src/usart2_serial_link.cpp
    src/main.cpp)
target_include_directories(${target} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_compile_definitions(${target} PRIVATE BEELOOP_STM32F4_BAUD=${BEELOOP_STM32F4_BAUD})
# The .bin to flash (st-flash write ... 0x08000000).
add_custom_command(TARGET ${target} POST_BUILD
  COMMAND ${BEELOOP_ARM_OBJCOPY} -O binary $<TARGET_FILE:${target}>
          $<TARGET_FILE_DIR:${target}>/${target}.bin
  COMMENT "${target}: .bin"
  VERBATIM)
