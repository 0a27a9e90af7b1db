if(TARGET beeloop_sensors)
  beeloop_add_plugin(NAME imu_plugins SOURCES imu_plugins.cpp LIBRARIES beeloop::sensors)
  if(BEELOOP_BUILD_TESTS)
    beeloop_add_test(NAME imu_plugins_test SOURCES test/imu_plugins_test.cpp
                     DEPS beeloop::core beeloop::testing beeloop::sensors)
    target_compile_definitions(imu_plugins_test PRIVATE
                               BEELOOP_PLUGIN_DIR="$<TARGET_FILE_DIR:imu_plugins>")
    add_dependencies(imu_plugins_test imu_plugins)
  endif()
endif()
