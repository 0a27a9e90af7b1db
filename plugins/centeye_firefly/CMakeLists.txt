if(NOT TARGET beeloop_hardware)
  message(WARNING "centeye_firefly (the hardware sensor plugin) and beeloop-hardware are not "
                  "built: BEELOOP_PARTS leaves out 'hardware'")
  return()
endif()

# Parameters -> device configuration, shared by the plugin and the bench tool
# (hardware/bench) so that both read a configuration the same way.
add_library(centeye_firefly_settings STATIC centeye_firefly_settings.cpp)
target_compile_options(centeye_firefly_settings PRIVATE ${BEELOOP_WARNING_FLAGS})
target_include_directories(centeye_firefly_settings PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(centeye_firefly_settings PUBLIC beeloop::core beeloop::hardware
                      PRIVATE fmt::fmt)
# display: x11 where the build has the X11 stimulus display (hardware/bench).
if(TARGET beeloop_x11_display)
  target_link_libraries(centeye_firefly_settings PUBLIC beeloop::x11_display)
  target_compile_definitions(centeye_firefly_settings PUBLIC BEELOOP_HAVE_X11_DISPLAY=1)
else()
  # The header alone (plain structs and declarations, no Xlib): the settings
  # read display_* keys the same way, and refuse display: x11.
  target_include_directories(centeye_firefly_settings PUBLIC
                             ${PROJECT_SOURCE_DIR}/hardware/bench/include)
  target_compile_definitions(centeye_firefly_settings PUBLIC BEELOOP_HAVE_X11_DISPLAY=0)
endif()
set_target_properties(centeye_firefly_settings PROPERTIES POSITION_INDEPENDENT_CODE ON
                      CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)

beeloop_add_plugin(NAME centeye_firefly SOURCES centeye_firefly_plugin.cpp
                   LIBRARIES centeye_firefly_settings beeloop::hardware fmt::fmt)

# The settings as a build without the X11 display compiles them, in every build: the
# refusal of display: x11 is tested without a second build of the project.
if(BEELOOP_BUILD_TESTS)
  beeloop_add_test(NAME centeye_firefly_settings_test
    SOURCES test/settings_without_x11_test.cpp centeye_firefly_settings.cpp
    DEPS beeloop::core beeloop::hardware beeloop::testing fmt::fmt)
  target_include_directories(centeye_firefly_settings_test PRIVATE
                             ${CMAKE_CURRENT_SOURCE_DIR} ${PROJECT_SOURCE_DIR}/hardware/bench/include)
  target_compile_definitions(centeye_firefly_settings_test PRIVATE BEELOOP_HAVE_X11_DISPLAY=0
                             BEELOOP_PLUGIN_DIR="$<TARGET_FILE_DIR:centeye_firefly>")
  add_dependencies(centeye_firefly_settings_test centeye_firefly beeloop_default_lut)
endif()
