# Core: interfaces, plugin loader, configuration, scheduler, recording.
# Knows nothing of any domain type.
configure_file(version.hpp.in ${CMAKE_CURRENT_BINARY_DIR}/include/beeloop/core/version.hpp @ONLY)

beeloop_add_library(NAME core
  SOURCES src/parameters.cpp src/component.cpp src/plugin_loader.cpp src/config.cpp
          src/atomic_file.cpp src/simulation.cpp src/json_writer.cpp src/timeseries_writer.cpp src/run_folder.cpp
          src/image_header.cpp src/recording.cpp src/run_recorder.cpp src/frame_log.cpp
          src/replay.cpp
  DEPS Threads::Threads ${CMAKE_DL_LIBS}
  PRIVATE_DEPS yaml-cpp fmt::fmt)
target_include_directories(beeloop_core PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_BINARY_DIR}/include>)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/include/beeloop/core/version.hpp
        DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/beeloop/core)

# Plotting script: share/beeloop/python in both build and install trees.
configure_file(python/beeloop_plot.py ${PROJECT_BINARY_DIR}/share/beeloop/python/beeloop_plot.py COPYONLY)
install(FILES python/beeloop_plot.py DESTINATION ${CMAKE_INSTALL_DATADIR}/beeloop/python)
# What every script there imports (core/sweep's included), beside them.
configure_file(python/beeloop_script.py ${PROJECT_BINARY_DIR}/share/beeloop/python/beeloop_script.py
               COPYONLY)
install(FILES python/beeloop_script.py DESTINATION ${CMAKE_INSTALL_DATADIR}/beeloop/python)
# `beeloop compare`'s figure (Fig. 10 style, several runs), the same way.
configure_file(python/beeloop_compare.py ${PROJECT_BINARY_DIR}/share/beeloop/python/beeloop_compare.py
               COPYONLY)
install(FILES python/beeloop_compare.py DESTINATION ${CMAKE_INSTALL_DATADIR}/beeloop/python)
# The column and metric names the scripts use (generated: `beeloop columns --python`,
# `beeloop metrics --python`), and
# the reader of recorded frames (frames.bfl).
foreach(module IN ITEMS beeloop_columns.py beeloop_metrics.py beeloop_frames.py beeloop_sweep_medians.py
                        beeloop_paper_reproduction.py beeloop_optimize.py)
  configure_file(python/${module} ${PROJECT_BINARY_DIR}/share/beeloop/python/${module} COPYONLY)
  install(FILES python/${module} DESTINATION ${CMAKE_INSTALL_DATADIR}/beeloop/python)
endforeach()

# `beeloop plugin new`'s templates, compiled into the CLI as a generated header.
set(BEELOOP_PLUGIN_TEMPLATES CMakeLists.txt.in config.yaml.in)
foreach(slot IN ITEMS environment sensor imu flow controller plant)
  list(APPEND BEELOOP_PLUGIN_TEMPLATES ${slot}.cpp.in ${slot}_test.cpp.in)
endforeach()
list(APPEND BEELOOP_PLUGIN_TEMPLATES controller.py.in controller_test.py.in flow.py.in flow_test.py.in)
list(TRANSFORM BEELOOP_PLUGIN_TEMPLATES PREPEND ${CMAKE_CURRENT_SOURCE_DIR}/cli/templates/)
set(plugin_templates_header ${CMAKE_CURRENT_BINARY_DIR}/cli_generated/plugin_templates.hpp)
add_custom_command(OUTPUT ${plugin_templates_header}
  COMMAND ${CMAKE_COMMAND} -DOUTPUT=${plugin_templates_header}
          "-DTEMPLATES=${BEELOOP_PLUGIN_TEMPLATES}" -P ${CMAKE_CURRENT_SOURCE_DIR}/cli/embed_templates.cmake
  DEPENDS ${BEELOOP_PLUGIN_TEMPLATES} ${CMAKE_CURRENT_SOURCE_DIR}/cli/embed_templates.cmake
  COMMENT "Embedding the templates of beeloop plugin new" VERBATIM)

find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs)
find_package(PNG REQUIRED)
# Image files without imgcodecs at start-up (image_io/image_io.hpp says why):
# PNG through libpng, other formats through a module loaded when one is read.
add_library(beeloop_image_io STATIC image_io/image_io.cpp)
set_target_properties(beeloop_image_io PROPERTIES POSITION_INDEPENDENT_CODE ON)
target_compile_options(beeloop_image_io PRIVATE ${BEELOOP_WARNING_FLAGS})
target_include_directories(beeloop_image_io PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/image_io)
target_link_libraries(beeloop_image_io PUBLIC opencv_core PRIVATE beeloop::core PNG::PNG
                                                                    ${CMAKE_DL_LIBS})
add_library(beeloop_imgcodecs MODULE image_io/imgcodecs_module.cpp)
target_compile_options(beeloop_imgcodecs PRIVATE ${BEELOOP_WARNING_FLAGS})
target_link_libraries(beeloop_imgcodecs PRIVATE opencv_core opencv_imgcodecs)
set_target_properties(beeloop_imgcodecs PROPERTIES
  LIBRARY_OUTPUT_DIRECTORY "${PROJECT_BINARY_DIR}/${CMAKE_INSTALL_LIBDIR}/beeloop")
install(TARGETS beeloop_imgcodecs LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}/beeloop)

add_executable(beeloop cli/main.cpp cli/compare.cpp cli/plugin_scaffold.cpp ${plugin_templates_header})
target_include_directories(beeloop PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/cli_generated)
target_compile_options(beeloop PRIVATE ${BEELOOP_WARNING_FLAGS})
target_link_libraries(beeloop PRIVATE beeloop::core beeloop_image_io CLI11::CLI11 fmt::fmt
                                      opencv_core opencv_imgproc)
add_dependencies(beeloop beeloop_imgcodecs)
target_link_libraries(beeloop PRIVATE yaml-cpp)  # compare reads metrics.json (JSON is YAML)
install(TARGETS beeloop RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

# `beeloop optimize`: runs share/beeloop/python/beeloop_optimize.py (Optuna).
add_executable(beeloop-optimize cli/optimize_main.cpp)
target_compile_options(beeloop-optimize PRIVATE ${BEELOOP_WARNING_FLAGS})
target_link_libraries(beeloop-optimize PRIVATE beeloop::core CLI11::CLI11 fmt::fmt)
add_dependencies(beeloop-optimize beeloop)
install(TARGETS beeloop-optimize RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

add_subdirectory(sweep)

if(BEELOOP_BUILD_TESTS)
  add_subdirectory(test)
endif()

# The Python package (pybind11, Debian's pybind11-dev): docs/python.md.
option(BEELOOP_PYTHON "Build the beeloop Python package (needs pybind11)" ON)
if(BEELOOP_PYTHON)
  # For Debian's interpreter, whatever python3 comes first on PATH: the one the
  # README's set-up gives numpy, and the package (BEELOOP_TEST_PYTHON).
  set(PYBIND11_FINDPYTHON ON)
  set(Python_EXECUTABLE ${BEELOOP_TEST_PYTHON})
  find_package(pybind11 CONFIG REQUIRED)
  add_subdirectory(pybind)
endif()
