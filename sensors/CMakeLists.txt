# Virtual Centeye FireflySmall sensor and its intensity LUT (paper Section II-B).
# xxHash (XXH3-64) checksums LUT files of format 3 at memory speed (docs/sensor.md).
find_package(PkgConfig REQUIRED)
pkg_check_modules(XXHASH REQUIRED IMPORTED_TARGET GLOBAL libxxhash)  # the LUT fuzzer too
beeloop_add_library(NAME sensors
  SOURCES
    src/calibration_csv.cpp
    src/colour_grid.cpp
    src/default_lut.cpp
    src/firefly_model.cpp
    src/gaussian_sampler.cpp
    src/gyro_model.cpp
    src/intensity_lut.cpp
    src/synthetic_response.cpp
  PRIVATE_DEPS ${CMAKE_DL_LIBS} PkgConfig::XXHASH)
# Image type only; header-only, so no link dependency on core.
target_include_directories(beeloop_sensors PUBLIC
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/core/include>)
target_compile_definitions(beeloop_sensors PRIVATE
  BEELOOP_SENSORS_INSTALL_LUT_DIR="${CMAKE_INSTALL_FULL_DATADIR}/beeloop/luts")

find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs)

# beeloop-calibrate: the main `beeloop calibrate ...` dispatches to it (git-style).
add_library(beeloop_sensors_lut_plot STATIC tools/lut_plot.cpp)
target_compile_options(beeloop_sensors_lut_plot PRIVATE ${BEELOOP_WARNING_FLAGS})
target_include_directories(beeloop_sensors_lut_plot PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/tools)
target_link_libraries(beeloop_sensors_lut_plot PUBLIC beeloop::sensors ${OpenCV_LIBS})

add_executable(beeloop-calibrate tools/beeloop_calibrate.cpp)
target_compile_options(beeloop-calibrate PRIVATE ${BEELOOP_WARNING_FLAGS})
target_link_libraries(beeloop-calibrate PRIVATE beeloop_sensors_lut_plot CLI11::CLI11)
install(TARGETS beeloop-calibrate RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

# The default LUT: the synthetic model sampled on a 26^3 grid, then the same
# nearest-neighbour build a bench calibration goes through (CSV included).
set(beeloop_build_lut_dir "${PROJECT_BINARY_DIR}/share/beeloop/luts")
set(BEELOOP_DEFAULT_LUT "${beeloop_build_lut_dir}/firefly_synthetic.lut" PARENT_SCOPE)
set(synthetic_csv "${PROJECT_BINARY_DIR}/share/beeloop/calibration/firefly_synthetic_samples.csv")
add_custom_command(
  OUTPUT "${synthetic_csv}"
  COMMAND ${CMAKE_COMMAND} -E make_directory "${PROJECT_BINARY_DIR}/share/beeloop/calibration"
  COMMAND beeloop-calibrate synthetic-samples -o "${synthetic_csv}"
  DEPENDS beeloop-calibrate
  COMMENT "Sampling the synthetic FireflySmall response model"
  VERBATIM)
add_custom_command(
  OUTPUT "${beeloop_build_lut_dir}/firefly_synthetic.lut"
  COMMAND ${CMAKE_COMMAND} -E make_directory "${beeloop_build_lut_dir}"
  COMMAND beeloop-calibrate build-lut "${synthetic_csv}" -o "${beeloop_build_lut_dir}/firefly_synthetic.lut"
          --provenance "SYNTHETIC FireflySmall model (docs/sensor.md), not a bench calibration"
  DEPENDS beeloop-calibrate "${synthetic_csv}"
  COMMENT "Building the default (synthetic) intensity LUT"
  VERBATIM)
add_custom_target(beeloop_default_lut ALL DEPENDS "${beeloop_build_lut_dir}/firefly_synthetic.lut")
install(FILES "${beeloop_build_lut_dir}/firefly_synthetic.lut"
        DESTINATION ${CMAKE_INSTALL_DATADIR}/beeloop/luts)

# Regenerates docs/images/lut_response.png's source image in the build tree (not ALL).
add_custom_target(beeloop_lut_plot
  COMMAND beeloop-calibrate plot-lut "${beeloop_build_lut_dir}/firefly_synthetic.lut"
          -o "${PROJECT_BINARY_DIR}/share/beeloop/lut_response.png"
  DEPENDS beeloop_default_lut
  VERBATIM)

if(BEELOOP_BUILD_TESTS)
  beeloop_add_test(NAME sensors_test
    SOURCES
      test/calibration_csv_test.cpp
      test/colour_grid_test.cpp
      test/default_lut_test.cpp
      test/firefly_model_test.cpp
      test/fnv1a_test.cpp
      test/gaussian_sampler_test.cpp
      test/gyro_model_test.cpp
      test/intensity_lut_test.cpp
      test/synthetic_response_test.cpp
    DEPS beeloop::sensors)
  add_dependencies(sensors_test beeloop_default_lut)

  beeloop_add_test(NAME sensors_calibrate_tool_test
    SOURCES test/beeloop_calibrate_test.cpp
    DEPS beeloop::sensors ${OpenCV_LIBS})
  target_compile_definitions(sensors_calibrate_tool_test PRIVATE
    BEELOOP_CALIBRATE_EXE="$<TARGET_FILE:beeloop-calibrate>")
  add_dependencies(sensors_calibrate_tool_test beeloop-calibrate)
endif()

if(BEELOOP_BUILD_BENCHMARKS)
  add_executable(sensors_benchmark benchmark/sensors_benchmark.cpp)
  target_compile_options(sensors_benchmark PRIVATE ${BEELOOP_WARNING_FLAGS})
  target_link_libraries(sensors_benchmark PRIVATE beeloop::sensors benchmark::benchmark)
endif()
