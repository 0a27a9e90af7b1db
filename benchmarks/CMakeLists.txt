# One Google Benchmark binary per study. Each is built only when the parts it
# measures are part of the build.
if(TARGET beeloop_flow AND EXISTS "${CMAKE_CURRENT_SOURCE_DIR}/flow_benchmark.cpp")
  find_package(OpenCV REQUIRED COMPONENTS core imgproc video)
  add_executable(flow_benchmark flow_benchmark.cpp)
  target_compile_options(flow_benchmark PRIVATE ${BEELOOP_WARNING_FLAGS})
  target_link_libraries(flow_benchmark PRIVATE beeloop::flow ${OpenCV_LIBS} benchmark::benchmark)
endif()
if(TARGET beeloop_environment AND EXISTS "${CMAKE_CURRENT_SOURCE_DIR}/render_benchmark.cpp")
  add_executable(render_benchmark render_benchmark.cpp)
  target_compile_options(render_benchmark PRIVATE ${BEELOOP_WARNING_FLAGS})
  target_link_libraries(render_benchmark PRIVATE beeloop::environment benchmark::benchmark)
endif()
if(TARGET beeloop_core AND EXISTS "${CMAKE_CURRENT_SOURCE_DIR}/replay_benchmark.cpp")
  # Any flow plugin on a run's recorded frames (frames.bfl), through the plugin interface.
  add_executable(replay_benchmark replay_benchmark.cpp)
  target_compile_options(replay_benchmark PRIVATE ${BEELOOP_WARNING_FLAGS})
  target_link_libraries(replay_benchmark PRIVATE beeloop::core fmt::fmt benchmark::benchmark)
endif()
if(TARGET beeloop_testing AND TARGET planar_body AND TARGET hover_controller
   AND EXISTS "${CMAKE_CURRENT_SOURCE_DIR}/loop_benchmark.cpp")
  # The plant and controller stages per tick, through the bundled plugins.
  add_executable(loop_benchmark loop_benchmark.cpp)
  target_compile_options(loop_benchmark PRIVATE ${BEELOOP_WARNING_FLAGS})
  target_link_libraries(loop_benchmark PRIVATE beeloop::testing benchmark::benchmark)
  add_dependencies(loop_benchmark planar_body hover_controller imu_plugins)
endif()
