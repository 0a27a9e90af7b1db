if(TARGET beeloop_physics)
  beeloop_add_plugin(NAME rigid_body SOURCES rigid_body_plugin.cpp LIBRARIES beeloop::physics)
endif()
