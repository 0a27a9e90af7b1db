if(TARGET beeloop_environment)
  beeloop_add_plugin(NAME meadow SOURCES meadow_plugin.cpp LIBRARIES beeloop::environment)
endif()
