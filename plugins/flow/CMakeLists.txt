if(TARGET beeloop_flow)
  beeloop_add_plugin(NAME flow_plugins SOURCES flow_plugins.cpp LIBRARIES beeloop::flow)
endif()
