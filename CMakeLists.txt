cmake_minimum_required(VERSION 3.25)
project(beeloop VERSION 1.0.0 LANGUAGES C CXX
        DESCRIPTION "Hardware-in-the-loop framework for optical-flow sensing on a robotic bee")

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

include(GNUInstallDirs)
list(APPEND CMAKE_MODULE_PATH "${CMAKE_CURRENT_SOURCE_DIR}/cmake")

# The build tree mirrors the install tree (lib/, lib/beeloop/plugins, bin/), so
# the plugin loader finds plugins relative to libbeeloop_core.so in both.
set(CMAKE_LIBRARY_OUTPUT_DIRECTORY "${PROJECT_BINARY_DIR}/${CMAKE_INSTALL_LIBDIR}")
set(CMAKE_ARCHIVE_OUTPUT_DIRECTORY "${PROJECT_BINARY_DIR}/${CMAKE_INSTALL_LIBDIR}")
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY "${PROJECT_BINARY_DIR}/${CMAKE_INSTALL_BINDIR}")
set(BEELOOP_PLUGIN_SUBDIR "${CMAKE_INSTALL_LIBDIR}/beeloop/plugins")
set(BEELOOP_PLUGIN_OUTPUT_DIRECTORY "${PROJECT_BINARY_DIR}/${BEELOOP_PLUGIN_SUBDIR}")
# Installed binaries find libbeeloop_*.so through a relative RPATH.
set(CMAKE_INSTALL_RPATH "$ORIGIN/../${CMAKE_INSTALL_LIBDIR};$ORIGIN/../..;$ORIGIN")
set(CMAKE_BUILD_WITH_INSTALL_RPATH OFF)

option(BEELOOP_BUILD_TESTS "Build the GoogleTest suite" ON)
option(BEELOOP_BUILD_BENCHMARKS "Build the Google Benchmark programs" ON)
option(BEELOOP_WARNINGS_AS_ERRORS "Treat compiler warnings in our code as errors" OFF)
# Helpers working on one part can build only that part: -DBEELOOP_PARTS="core;flow".
set(BEELOOP_PARTS "core;physics;control;flow;environment;sensors;hardware;plugins"
    CACHE STRING "Parts of the tree to build")

set(BEELOOP_WARNING_FLAGS -Wall -Wextra -Wpedantic -Wshadow -Wnon-virtual-dtor)
if(BEELOOP_WARNINGS_AS_ERRORS)
  list(APPEND BEELOOP_WARNING_FLAGS -Werror)
endif()

# Python tests that import numpy or scipy run Debian's interpreter, where the README's set-up
# installs them (python3-numpy, python3-scipy), whatever python3 comes first on PATH.
if(EXISTS /usr/bin/python3)
  set(BEELOOP_TEST_PYTHON /usr/bin/python3)
else()
  find_package(Python3 REQUIRED COMPONENTS Interpreter)
  set(BEELOOP_TEST_PYTHON ${Python3_EXECUTABLE})
endif()

find_package(Threads REQUIRED)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(yaml-cpp REQUIRED)
find_package(fmt REQUIRED)
find_package(CLI11 REQUIRED)
if(BEELOOP_BUILD_TESTS)
  find_package(GTest REQUIRED)
  enable_testing()
  include(GoogleTest)
endif()
if(BEELOOP_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
endif()

include(BeeloopHelpers)

foreach(part IN ITEMS core physics control flow environment sensors hardware plugins)
  if(part IN_LIST BEELOOP_PARTS AND EXISTS "${CMAKE_CURRENT_SOURCE_DIR}/${part}/CMakeLists.txt")
    add_subdirectory(${part})
  endif()
endforeach()

# The test helpers, after the parts its own tests load (beeloop_add_test links
# its in-tree target into every test, whichever parts BEELOOP_PARTS names;
# beeloop::testing is installed for plugin projects).
add_subdirectory(testing)

if(BEELOOP_BUILD_BENCHMARKS)
  add_subdirectory(benchmarks)
endif()
if(BEELOOP_BUILD_TESTS AND EXISTS "${CMAKE_CURRENT_SOURCE_DIR}/tests/CMakeLists.txt")
  add_subdirectory(tests)
endif()
# libFuzzer targets for the parsers (docs/fuzzing.md): clang, with the `fuzz` preset's flags.
option(BEELOOP_FUZZ "Build the libFuzzer targets in tests/fuzz (clang only)" OFF)
if(BEELOOP_FUZZ)
  add_subdirectory(tests/fuzz)
endif()

include(BeeloopPackaging OPTIONAL)
