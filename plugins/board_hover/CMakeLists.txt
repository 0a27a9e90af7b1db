if(NOT TARGET beeloop_hardware OR NOT TARGET beeloop_control)
  return()
endif()
# The paper's hover law computed on the bridge board (hardware/firmware/
# hover_law.hpp); K designed here, as hover_controller designs it.
beeloop_add_plugin(NAME board_hover SOURCES board_hover_plugin.cpp
                   LIBRARIES beeloop::hardware beeloop::control fmt::fmt)
target_include_directories(board_hover PRIVATE ${PROJECT_SOURCE_DIR}/plugins/hover_controller)
