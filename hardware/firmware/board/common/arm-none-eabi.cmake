# Toolchain for the Cortex-M4F board targets (stm32f4, mps2_an386): Debian's
# gcc-arm-none-eabi with newlib (libnewlib-arm-none-eabi) and libstdc++
# (libstdc++-arm-none-eabi-newlib).
#   cmake -S hardware/firmware/board/stm32f4 -B build/firmware-stm32f4 \
#     -DCMAKE_TOOLCHAIN_FILE=$PWD/hardware/firmware/board/common/arm-none-eabi.cmake
# (an absolute path: CMake does not resolve a relative one against the working
# directory). Without the option, the board's CMakeLists.txt uses this file.
set(CMAKE_SYSTEM_NAME Generic)
set(CMAKE_SYSTEM_PROCESSOR arm)

set(CMAKE_C_COMPILER arm-none-eabi-gcc)
set(CMAKE_CXX_COMPILER arm-none-eabi-g++)
set(CMAKE_ASM_COMPILER arm-none-eabi-gcc)
find_program(BEELOOP_ARM_OBJCOPY arm-none-eabi-objcopy REQUIRED)
find_program(BEELOOP_ARM_SIZE arm-none-eabi-size REQUIRED)

# The compiler check cannot link a bare-metal program without a linker script.
set(CMAKE_TRY_COMPILE_TARGET_TYPE STATIC_LIBRARY)

# Cortex-M4F: these flags also pick the hard-float multilib of newlib and
# libstdc++ at link time, so they go on every compile and link line.
set(BEELOOP_ARM_CPU_FLAGS "-mcpu=cortex-m4 -mthumb -mfloat-abi=hard -mfpu=fpv4-sp-d16")
set(CMAKE_C_FLAGS_INIT "${BEELOOP_ARM_CPU_FLAGS}")
set(CMAKE_CXX_FLAGS_INIT "${BEELOOP_ARM_CPU_FLAGS}")
set(CMAKE_ASM_FLAGS_INIT "${BEELOOP_ARM_CPU_FLAGS}")

# Never pick up the host's headers or libraries.
set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)
set(CMAKE_FIND_ROOT_PATH_MODE_LIBRARY ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_INCLUDE ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_PACKAGE ONLY)
