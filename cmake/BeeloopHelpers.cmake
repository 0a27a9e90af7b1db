# Functions shared by every part of the tree.

# beeloop_add_library(NAME <part> SOURCES ... [DEPS ...] [PRIVATE_DEPS ...])
# Creates the shared library beeloop_<part> with alias beeloop::<part>, public
# headers under <part>/include, and registers it for install/export.
function(beeloop_add_library)
  cmake_parse_arguments(ARG "" "NAME" "SOURCES;DEPS;PRIVATE_DEPS" ${ARGN})
  set(target beeloop_${ARG_NAME})
  add_library(${target} SHARED ${ARG_SOURCES})
  add_library(beeloop::${ARG_NAME} ALIAS ${target})
  set_target_properties(${target} PROPERTIES EXPORT_NAME ${ARG_NAME}
                                             VERSION ${PROJECT_VERSION}
                                             SOVERSION ${PROJECT_VERSION_MAJOR})
  target_include_directories(${target} PUBLIC
    $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
    $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
  target_compile_options(${target} PRIVATE ${BEELOOP_WARNING_FLAGS})
  target_link_libraries(${target} PUBLIC ${ARG_DEPS} PRIVATE ${ARG_PRIVATE_DEPS})
  install(TARGETS ${target} EXPORT beeloopTargets
          LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
          ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
  install(DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
endfunction()

# beeloop_add_test(NAME <name> SOURCES ... DEPS ...)
# One GoogleTest executable; every TEST in it becomes a ctest test. Each links
# beeloop::test_utilities (the include folder of testing/, header-only), so a
# test can use the helpers that need no beeloop library without its part's
# CMakeLists naming them; the others come with beeloop::testing.
function(beeloop_add_test)
  cmake_parse_arguments(ARG "" "NAME" "SOURCES;DEPS" ${ARGN})
  if(NOT BEELOOP_BUILD_TESTS)
    return()
  endif()
  add_executable(${ARG_NAME} ${ARG_SOURCES})
  target_compile_options(${ARG_NAME} PRIVATE ${BEELOOP_WARNING_FLAGS})
  target_link_libraries(${ARG_NAME} PRIVATE ${ARG_DEPS} beeloop::test_utilities
                        GTest::gtest GTest::gmock GTest::gtest_main)
  set_target_properties(${ARG_NAME} PROPERTIES RUNTIME_OUTPUT_DIRECTORY "${PROJECT_BINARY_DIR}/tests")
  gtest_discover_tests(${ARG_NAME} WORKING_DIRECTORY "${PROJECT_SOURCE_DIR}"
                       DISCOVERY_TIMEOUT 60
                       PROPERTIES ENVIRONMENT "BEELOOP_SOURCE_DIR=${PROJECT_SOURCE_DIR}")
endfunction()
include(BeeloopPlugin)
