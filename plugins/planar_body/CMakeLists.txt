if(TARGET beeloop_physics)
  beeloop_add_plugin(NAME planar_body SOURCES planar_body_plugin.cpp LIBRARIES beeloop::physics)
endif()
