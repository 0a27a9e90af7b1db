if(TARGET beeloop_sensors)
  beeloop_add_plugin(NAME virtual_firefly SOURCES virtual_firefly_plugin.cpp
                     LIBRARIES beeloop::sensors)
endif()
