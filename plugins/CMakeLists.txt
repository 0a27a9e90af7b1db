# Thin adapters, one folder per loadable .so: each wires a domain library to a
# core interface and declares its YAML parameters.
foreach(plugin IN ITEMS flow imu planar_body rigid_body hover_controller rigid_hover meadow virtual_firefly
                       centeye_firefly board_flow board_hover python)
  if(EXISTS "${CMAKE_CURRENT_SOURCE_DIR}/${plugin}/CMakeLists.txt")
    add_subdirectory(${plugin})
  endif()
endforeach()
