# beeloop_add_plugin(NAME <name> SOURCES ... [LIBRARIES ...] [OUTPUT_DIRECTORY dir] [NO_INSTALL])
#
# Builds a loadable plugin library <name>.so that links beeloop::core, hides
# every symbol but the descriptor hook, and installs into lib/beeloop/plugins.
# Used inside this tree and by researchers' projects through find_package(beeloop).
#
# A project that gives no CMAKE_BUILD_TYPE (single-configuration generators:
# Ninja, Makefiles) is built as Release: CMake's default is no flags at all,
# i.e. -O0, and a plugin's code runs inside every tick of the loop (block
# matching at -O0 took 7.6 ms of flow per tick against 1.3 ms as Release). Give
# -DCMAKE_BUILD_TYPE=Debug to step through a plugin in a debugger.
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type (beeloop's default: Release)" FORCE)
  message(STATUS "beeloop: no CMAKE_BUILD_TYPE given, building Release")
endif()

function(beeloop_add_plugin)
  cmake_parse_arguments(ARG "NO_INSTALL" "NAME;OUTPUT_DIRECTORY" "SOURCES;LIBRARIES" ${ARGN})
  if(NOT ARG_NAME OR NOT ARG_SOURCES)
    message(FATAL_ERROR "beeloop_add_plugin: NAME and SOURCES are required")
  endif()
  add_library(${ARG_NAME} MODULE ${ARG_SOURCES})
  if(TARGET beeloop_core)
    target_link_libraries(${ARG_NAME} PRIVATE beeloop_core ${ARG_LIBRARIES})
  else()
    target_link_libraries(${ARG_NAME} PRIVATE beeloop::core ${ARG_LIBRARIES})
  endif()
  # Plugins are found by their descriptor, not their file name: drop the lib prefix.
  set_target_properties(${ARG_NAME} PROPERTIES
    PREFIX ""
    CXX_VISIBILITY_PRESET hidden
    VISIBILITY_INLINES_HIDDEN ON
    CXX_STANDARD 20
    CXX_STANDARD_REQUIRED ON)
  if(DEFINED BEELOOP_WARNING_FLAGS)
    target_compile_options(${ARG_NAME} PRIVATE ${BEELOOP_WARNING_FLAGS})
  endif()
  if(ARG_OUTPUT_DIRECTORY)
    set_target_properties(${ARG_NAME} PROPERTIES LIBRARY_OUTPUT_DIRECTORY "${ARG_OUTPUT_DIRECTORY}")
  elseif(DEFINED BEELOOP_PLUGIN_OUTPUT_DIRECTORY)
    set_target_properties(${ARG_NAME} PROPERTIES LIBRARY_OUTPUT_DIRECTORY "${BEELOOP_PLUGIN_OUTPUT_DIRECTORY}")
  endif()
  if(NOT ARG_NO_INSTALL)
    if(NOT DEFINED BEELOOP_PLUGIN_INSTALL_DIR)
      set(BEELOOP_PLUGIN_INSTALL_DIR "${CMAKE_INSTALL_LIBDIR}/beeloop/plugins")
    endif()
    install(TARGETS ${ARG_NAME} LIBRARY DESTINATION "${BEELOOP_PLUGIN_INSTALL_DIR}")
  endif()
endfunction()
