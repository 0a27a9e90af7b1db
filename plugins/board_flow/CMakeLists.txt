if(NOT TARGET beeloop_hardware)
  return()
endif()
# The flow computed on the bridge board (hardware/firmware): IFlow over the
# board's link, the emulated board's or a real one's.
beeloop_add_plugin(NAME board_flow SOURCES board_flow_plugin.cpp
                   LIBRARIES beeloop::hardware fmt::fmt)
