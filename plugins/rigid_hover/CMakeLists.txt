if(TARGET beeloop_control)
  beeloop_add_plugin(NAME rigid_hover SOURCES rigid_hover_plugin.cpp LIBRARIES beeloop::control)
endif()
