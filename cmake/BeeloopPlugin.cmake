# beeloop_add_plugin(NAME <name> SOURCES ... [LIBRARIES ...] [OUTPUT_DIRECTORY dir] [NO_INSTALL])
#
# Builds a loadable plugin library <name>.so that links beeloop::core, hides
# every symbol but the descriptor hook, and installs into lib/beeloop/plugins.
# Used inside this tree and by researchers' projects through find_package(beeloop).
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
