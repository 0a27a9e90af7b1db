# What every board's firmware image shares: the portable firmware core, the
# Cortex-M start-up pieces of board/common, the compiler and linker flags,
# and the hover law's float contract. A board's CMakeLists.txt includes this
# file and adds its own sources (UART, clock, chip bus, vector table):
#   beeloop_firmware_target(NAME LINKER_SCRIPT SOURCES src/main.cpp ...)
# The image is NAME.elf with NAME.map beside it, and its size is printed.
# Include it after project(): it checks the compiler that project() found.
if(NOT CMAKE_CROSSCOMPILING OR NOT CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  message(FATAL_ERROR
    "${PROJECT_NAME} is cross-compiled: configure with "
    "-DCMAKE_TOOLCHAIN_FILE=${CMAKE_CURRENT_LIST_DIR}/arm-none-eabi.cmake "
    "(Debian packages gcc-arm-none-eabi libnewlib-arm-none-eabi "
    "libstdc++-arm-none-eabi-newlib); found ${CMAKE_CXX_COMPILER_ID} "
    "${CMAKE_CXX_COMPILER}")
endif()
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)

get_filename_component(BEELOOP_FIRMWARE_COMMON_DIR "${CMAKE_CURRENT_LIST_DIR}" ABSOLUTE)
get_filename_component(BEELOOP_FIRMWARE_DIR "${CMAKE_CURRENT_LIST_DIR}/../.." ABSOLUTE)

function(beeloop_firmware_target target linker_script)
  cmake_parse_arguments(PARSE_ARGV 2 arg "" "" "SOURCES")
  set(firmware_dir ${BEELOOP_FIRMWARE_DIR})
  set(common_dir ${BEELOOP_FIRMWARE_COMMON_DIR})
  add_executable(${target}
    ${firmware_dir}/src/firefly_chip.cpp
    ${firmware_dir}/src/protocol.cpp
    ${firmware_dir}/src/firmware_core.cpp
    ${firmware_dir}/src/fixed_flow.cpp
    ${firmware_dir}/src/hover_law.cpp
    ${common_dir}/src/cortex_m_runtime.cpp
    ${common_dir}/src/stack_paint.cpp
    ${arg_SOURCES})
  set_target_properties(${target} PROPERTIES SUFFIX ".elf"
                        LINK_DEPENDS "${linker_script};${common_dir}/cortex_m_sections.ld")
  # core/include for beeloop/core/firefly_array.hpp alone: the chip's array and
  # binning limits, freestanding, shared with the host's sensor model.
  target_include_directories(${target} PRIVATE
    ${firmware_dir}/include
    ${firmware_dir}/../../core/include
    ${common_dir}/include)
  # -g costs no flash: debug info stays in the .elf, for gdb.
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
  # The hover law's floats as the host-compiled core computes them (no fused
  # multiply-adds): the same bits on the board and on the host.
  set_source_files_properties(${firmware_dir}/src/hover_law.cpp PROPERTIES COMPILE_OPTIONS
                              "-ffp-contract=off")
  add_custom_command(TARGET ${target} POST_BUILD
    COMMAND ${BEELOOP_ARM_SIZE} $<TARGET_FILE:${target}>
    COMMENT "${target}: size"
    VERBATIM)
endfunction()
