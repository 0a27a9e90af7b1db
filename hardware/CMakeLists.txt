# Drivers for real parts and the emulators that test them on the same links.
# firmware/: the bridge board's portable core (also the chip layer of the
# direct-GPIO driver); bench/: what a bench operator runs and looks at (the
# X11 stimulus display, `beeloop hardware`, the capture journal); the rest:
# host-side drivers and the emulated bench.
add_subdirectory(firmware)

find_package(fmt REQUIRED)
beeloop_add_library(NAME hardware
  SOURCES
    src/chip_emulator.cpp
    src/firefly_device.cpp
    src/firefly_link.cpp
    src/frame_clock.cpp
    src/fpn_mask.cpp
    src/gpio_bus.cpp
    src/gpio_chip_emulator.cpp
    src/mcu_emulator.cpp
    src/serial_port.cpp
    src/shared_board.cpp
    src/stimulus_display.cpp
  DEPS beeloop::firmware beeloop::sensors Threads::Threads
  PRIVATE_DEPS fmt::fmt util)

if(BEELOOP_BUILD_TESTS)
  beeloop_add_test(NAME hardware_test
    SOURCES test/chip_emulator_test.cpp test/fpn_mask_test.cpp test/gpio_bus_test.cpp test/gpio_sim_test.cpp test/link_test.cpp test/protocol_faults_test.cpp
    DEPS beeloop::hardware fmt::fmt)
  add_dependencies(hardware_test beeloop_default_lut)
endif()

if(BEELOOP_BUILD_BENCHMARKS)
  add_executable(hardware_benchmark benchmark/hardware_benchmark.cpp)
  target_compile_options(hardware_benchmark PRIVATE ${BEELOOP_WARNING_FLAGS})
  target_link_libraries(hardware_benchmark PRIVATE beeloop::hardware benchmark::benchmark)
  add_dependencies(hardware_benchmark beeloop_default_lut)
endif()

add_subdirectory(bench)
