# Fixture plugins live outside the bundled plugin folder; tests point
# BEELOOP_PLUGIN_PATH at them.
set(BEELOOP_FIXTURE_DIR "${PROJECT_BINARY_DIR}/tests/fixture_plugins")
set(BEELOOP_BAD_FIXTURE_DIR "${PROJECT_BINARY_DIR}/tests/bad_plugins")
beeloop_add_plugin(NAME beeloop_fixtures SOURCES fixtures/fixture_plugins.cpp
                   OUTPUT_DIRECTORY ${BEELOOP_FIXTURE_DIR} NO_INSTALL)
beeloop_add_plugin(NAME beeloop_fixture_declared SOURCES fixtures/declared_params_plugin.cpp
                   OUTPUT_DIRECTORY ${BEELOOP_FIXTURE_DIR} NO_INSTALL)
foreach(bad IN ITEMS ABI_VERSION DESCRIPTOR_SIZE MISSING_HOOK THROWING_CONSTRUCTOR WRONG_SLOT
                    PLANAR_FRAMEWORK)
  string(TOLOWER ${bad} lower)
  beeloop_add_plugin(NAME bad_${lower} SOURCES fixtures/bad_plugins.cpp
                     OUTPUT_DIRECTORY ${BEELOOP_BAD_FIXTURE_DIR} NO_INSTALL)
  target_compile_definitions(bad_${lower} PRIVATE BEELOOP_BAD_${bad})
endforeach()
# Libraries that crash the process that opens them: only probes may touch them.
set(BEELOOP_HOSTILE_FIXTURE_DIR "${PROJECT_BINARY_DIR}/tests/hostile_plugins")
foreach(bad IN ITEMS CRASHING_CONSTRUCTOR WILD_DESCRIPTOR)
  string(TOLOWER ${bad} lower)
  beeloop_add_plugin(NAME bad_${lower} SOURCES fixtures/bad_plugins.cpp
                     OUTPUT_DIRECTORY ${BEELOOP_HOSTILE_FIXTURE_DIR} NO_INSTALL)
  target_compile_definitions(bad_${lower} PRIVATE BEELOOP_BAD_${bad})
endforeach()

beeloop_add_test(NAME core_test
  SOURCES plugin_loader_test.cpp config_test.cpp config_roundtrip_test.cpp simulation_test.cpp
          atomic_file_test.cpp frame_log_test.cpp geometry_test.cpp
  DEPS beeloop::core fmt::fmt yaml-cpp Eigen3::Eigen)
target_compile_definitions(core_test PRIVATE
  BEELOOP_FIXTURE_DIR="${BEELOOP_FIXTURE_DIR}"
  BEELOOP_BAD_FIXTURE_DIR="${BEELOOP_BAD_FIXTURE_DIR}"
  BEELOOP_HOSTILE_FIXTURE_DIR="${BEELOOP_HOSTILE_FIXTURE_DIR}"
  BEELOOP_CLI="$<TARGET_FILE:beeloop>")
add_dependencies(core_test beeloop_fixtures beeloop_fixture_declared bad_abi_version bad_descriptor_size bad_missing_hook
                 bad_throwing_constructor bad_wrong_slot bad_crashing_constructor
                 bad_wild_descriptor bad_planar_framework beeloop)

# The JSON writer is internal to beeloop_core (core/src), so its test reaches for the header there.
beeloop_add_test(NAME json_writer_test SOURCES json_writer_test.cpp
                 DEPS beeloop::core fmt::fmt yaml-cpp)
target_include_directories(json_writer_test PRIVATE ${PROJECT_SOURCE_DIR}/core/src)
# So is the calibration pan's average, shared by the loop and the replay.
beeloop_add_test(NAME pan_average_test SOURCES pan_average_test.cpp DEPS beeloop::core)
target_include_directories(pan_average_test PRIVATE ${PROJECT_SOURCE_DIR}/core/src)

# The image header reader, checked against what OpenCV's encoders write.
beeloop_add_test(NAME image_header_test SOURCES image_header_test.cpp
                 DEPS beeloop::core ${OpenCV_LIBS})
target_include_directories(image_header_test SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})

# docs/paper-reproduction.md's generated blocks are current for
# docs/data/table1_summary.csv, and the script is right on a synthetic sweep.
find_package(Python3 COMPONENTS Interpreter)
if(Python3_Interpreter_FOUND)
  add_test(NAME paper_reproduction_test
           COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/beeloop_paper_reproduction_test.py
           WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
endif()
# Fig. 11's axes and its points beyond them (matplotlib: Debian's interpreter).
add_test(NAME sweep_plot_test
         COMMAND ${BEELOOP_TEST_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/beeloop_sweep_plot_test.py
         WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})

# The PNG reader and writer that keep imgcodecs out of start-up, against imgcodecs.
find_package(OpenCV REQUIRED COMPONENTS core imgcodecs)
find_package(PNG REQUIRED)
beeloop_add_test(NAME image_io_test SOURCES image_io_test.cpp
                 DEPS beeloop_image_io beeloop::core PNG::PNG ${OpenCV_LIBS})
add_dependencies(image_io_test beeloop_imgcodecs)
