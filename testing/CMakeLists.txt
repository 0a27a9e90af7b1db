# beeloop::testing: the helpers for testing a plugin (beeloop/testing/*.hpp),
# installed with the package so that a researcher's plugin project tests its
# classes with the same code as this tree's own tests. Header-only.
#
# Two targets over the same headers:
# - beeloop_test_utilities (in-tree only): the include folder and nothing
#   else. beeloop_add_test links it into every test, whichever parts
#   BEELOOP_PARTS builds, for the helpers that need no beeloop library
#   (temp_dir.hpp, files.hpp, run_command.hpp).
# - beeloop::testing (exported): the same folder plus what the other helpers
#   use: beeloop::core (loading and running a plugin), beeloop::flow (the
#   analytic texture of frames.hpp and fake_environment.hpp) and GoogleTest.
add_library(beeloop_test_utilities INTERFACE)
add_library(beeloop::test_utilities ALIAS beeloop_test_utilities)
target_include_directories(beeloop_test_utilities INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_compile_features(beeloop_test_utilities INTERFACE cxx_std_20)

if(NOT "core" IN_LIST BEELOOP_PARTS OR NOT "flow" IN_LIST BEELOOP_PARTS)
  return()
endif()
if(NOT TARGET GTest::gmock)
  find_package(GTest QUIET)
endif()
add_library(beeloop_testing INTERFACE)
add_library(beeloop::testing ALIAS beeloop_testing)
set_target_properties(beeloop_testing PROPERTIES EXPORT_NAME testing)
target_include_directories(beeloop_testing INTERFACE
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_compile_features(beeloop_testing INTERFACE cxx_std_20)
target_link_libraries(beeloop_testing INTERFACE beeloop::core beeloop::flow GTest::gmock GTest::gtest)
install(TARGETS beeloop_testing EXPORT beeloopTargets)
install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})

# The helpers' own tests; the harness is tried on the bundled plugins.
if(BEELOOP_BUILD_TESTS)
  set(sources test/frames_test.cpp test/fake_environment_test.cpp test/parameter_error_test.cpp
              test/controller_inputs_test.cpp)
  set(bundled flow_plugins virtual_firefly hover_controller planar_body)
  set(have_bundled ON)
  foreach(plugin IN LISTS bundled)
    if(NOT TARGET ${plugin})
      set(have_bundled OFF)
    endif()
  endforeach()
  if(have_bundled)
    list(APPEND sources test/plugin_harness_test.cpp)
  endif()
  beeloop_add_test(NAME testing_test SOURCES ${sources} DEPS beeloop::testing)
  if(have_bundled)
    add_dependencies(testing_test ${bundled})
  endif()
endif()
