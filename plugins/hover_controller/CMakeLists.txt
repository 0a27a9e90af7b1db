if(TARGET beeloop_control)
  beeloop_add_plugin(NAME hover_controller SOURCES hover_controller_plugin.cpp
                     LIBRARIES beeloop::control)
endif()
