# Whole-system tests that cross parts: the SDK install test and the configs/
# runs. Unit tests live beside their part (core/test, flow/test, ...).

# Docs and code comments describe the project as it is: no history, machine paths or issue numbers.
add_test(NAME docs.no_history
         COMMAND ${BEELOOP_TEST_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/docs_check.py ${PROJECT_SOURCE_DIR})
set_tests_properties(docs.no_history PROPERTIES TIMEOUT 60)
# Every mutant's snippet is in its file exactly once (scripts/mutate.py --dry-run): a
# change that reformats a mutated line fails here, not at the next full mutation run.
add_test(NAME mutation.list_matches_the_tree
         COMMAND ${BEELOOP_TEST_PYTHON} ${PROJECT_SOURCE_DIR}/scripts/mutate.py --dry-run
                 --work ${PROJECT_BINARY_DIR}/mutate-dry-run)
set_tests_properties(mutation.list_matches_the_tree PROPERTIES TIMEOUT 120)
# The firmware builds' flash and RAM check (scripts/firmware_memory.py) on maps with known sizes.
add_test(NAME firmware.memory_script
         COMMAND ${BEELOOP_TEST_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/firmware_memory_test.py)
set_tests_properties(firmware.memory_script PROPERTIES TIMEOUT 60)

if(NOT TARGET beeloop)
  return()  # a partial build (BEELOOP_PARTS without core) has no CLI to drive
endif()

# The notebook docs/examples/design_search.ipynb, executed (Debian's
# python3-nbconvert and python3-ipykernel): a cell that raises fails the test.
if(BEELOOP_PYTHON)
  add_test(NAME docs.notebook
           COMMAND ${BEELOOP_TEST_PYTHON} -m nbconvert --to notebook --execute
                   --ExecutePreprocessor.timeout=600 --output-dir ${PROJECT_BINARY_DIR}/tests/notebook
                   ${PROJECT_SOURCE_DIR}/docs/examples/design_search.ipynb)
  set_tests_properties(docs.notebook PROPERTIES TIMEOUT 900 ENVIRONMENT
    "PYTHONPATH=${PROJECT_BINARY_DIR}/python;MPLBACKEND=Agg;LP_NUM_THREADS=0")
endif()

# Build a plugin out of tree against the *installed* package and run it.
add_test(NAME sdk.out_of_tree_plugin
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/sdk_install_test.sh ${PROJECT_BINARY_DIR} ${PROJECT_SOURCE_DIR})
set_tests_properties(sdk.out_of_tree_plugin PROPERTIES TIMEOUT 900)

# Every file in configs/ is run (shortened) by a test: configs/ holds runnable YAML only.
file(GLOB BEELOOP_CONFIGS CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/configs/*.yaml)
# Configs for a real bench are validated as they are and run with the same
# settings on its emulation: a serial board's on the emulated board, GPIO
# lines' through the same GPIO driver on an emulated GPIO chip; the monitor
# becomes the offscreen display.
foreach(config IN LISTS BEELOOP_CONFIGS)
  get_filename_component(stem ${config} NAME_WE)
  file(READ ${config} text)
  set(extra)
  if(text MATCHES "transport: serial")
    set(extra --set sensor.transport=emulated --set sensor.display=offscreen)
  elseif(text MATCHES "transport: gpio")
    set(extra --set sensor.transport=emulated_gpio --set sensor.display=offscreen)
  endif()
  add_test(NAME configs.${stem}
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/run_config_test.sh $<TARGET_FILE:beeloop> ${config}
                   ${PROJECT_BINARY_DIR}/test_runs/${stem} ${extra})
  set_tests_properties(configs.${stem} PROPERTIES TIMEOUT 600)
endforeach()

# `beeloop optimize` end to end, and its front and hypervolume (Optuna: python3-optuna).
add_test(NAME optimize
         COMMAND ${BEELOOP_TEST_PYTHON} -m pytest -q -p no:cacheprovider
                 ${CMAKE_CURRENT_SOURCE_DIR}/optimize_test.py)
set_tests_properties(optimize PROPERTIES TIMEOUT 600 ENVIRONMENT
  "PYTHONPATH=${PROJECT_BINARY_DIR}/share/beeloop/python;BEELOOP_CLI=$<TARGET_FILE:beeloop>;BEELOOP_SOURCE_DIR=${PROJECT_SOURCE_DIR};BEELOOP_FIXTURE_DIR=${PROJECT_BINARY_DIR}/tests/fixture_plugins;LP_NUM_THREADS=0")

# scripts/reprice_sweep.py: a sweep's cost columns from a short run of its grid.
add_test(NAME sweeps.reprice
         COMMAND ${BEELOOP_TEST_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/reprice_sweep_test.py
                 $<TARGET_FILE:beeloop> ${PROJECT_SOURCE_DIR} ${PROJECT_BINARY_DIR}/test_runs/reprice)
set_tests_properties(sweeps.reprice PROPERTIES TIMEOUT 600)

# Every optimize file in configs/optimize/ is checked, every end of its space (--check).
file(GLOB BEELOOP_OPTIMIZE_FILES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/configs/optimize/*.yaml)
foreach(file IN LISTS BEELOOP_OPTIMIZE_FILES)
  get_filename_component(stem ${file} NAME_WE)
  add_test(NAME optimize.${stem}.check COMMAND beeloop-optimize ${file} --check)
  set_tests_properties(optimize.${stem}.check PROPERTIES TIMEOUT 120)
endforeach()

# The planar configs give the outputs saved from beeloop 0.4.0 (tests/planar_reference/).
add_test(NAME planar_reference
         COMMAND ${BEELOOP_TEST_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/planar_reference/planar_reference.py
                 check $<TARGET_FILE:beeloop> ${PROJECT_SOURCE_DIR}/configs
                 ${CMAKE_CURRENT_SOURCE_DIR}/data/planar_reference
                 ${PROJECT_BINARY_DIR}/test_runs/planar_reference)
set_tests_properties(planar_reference PROPERTIES TIMEOUT 900 SKIP_RETURN_CODE 77)
# 16 points of Table I against the summary the 0.4 build wrote (docs/data/).
add_test(NAME planar_reference.table1_points
         COMMAND ${BEELOOP_TEST_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/planar_reference/planar_reference.py
                 sweep $<TARGET_FILE:beeloop> ${PROJECT_SOURCE_DIR}/configs
                 ${PROJECT_SOURCE_DIR}/docs/data/table1_summary.csv
                 ${PROJECT_BINARY_DIR}/test_runs/planar_reference_table1)
set_tests_properties(planar_reference.table1_points PROPERTIES TIMEOUT 900 SKIP_RETURN_CODE 77)

# The closed loop through the real plugins (needs every part).
if(TARGET flow_plugins AND TARGET meadow AND TARGET virtual_firefly AND TARGET hover_controller
   AND TARGET planar_body)
  beeloop_add_test(NAME closed_loop_test SOURCES closed_loop_test.cpp DEPS beeloop::core fmt::fmt)
  add_dependencies(closed_loop_test flow_plugins imu_plugins meadow virtual_firefly hover_controller planar_body)

  find_package(OpenCV REQUIRED COMPONENTS core imgcodecs)
  beeloop_add_test(NAME hover_3d_test SOURCES hover_3d_test.cpp DEPS beeloop::core fmt::fmt)
  target_compile_definitions(hover_3d_test PRIVATE BEELOOP_CLI="$<TARGET_FILE:beeloop>")
  add_dependencies(hover_3d_test beeloop flow_plugins imu_plugins meadow virtual_firefly hover_controller
                   planar_body rigid_body rigid_hover)

  beeloop_add_test(NAME render_attitude_test SOURCES render_attitude_test.cpp
                   DEPS beeloop::core beeloop::testing fmt::fmt)
  add_dependencies(render_attitude_test meadow virtual_firefly)

  beeloop_add_test(NAME cli_test SOURCES cli_test.cpp DEPS beeloop::flow fmt::fmt ${OpenCV_LIBS})
  target_compile_definitions(cli_test PRIVATE BEELOOP_CLI="$<TARGET_FILE:beeloop>"
                             BEELOOP_HAS_PYTHON_PLUGIN=$<BOOL:$<TARGET_EXISTS:python>>)
  add_dependencies(cli_test beeloop beeloop-calibrate flow_plugins imu_plugins meadow virtual_firefly
                   hover_controller planar_body)

  beeloop_add_test(NAME plugin_contract_test SOURCES plugin_contract_test.cpp
                   DEPS beeloop::core beeloop::sensors beeloop::testing fmt::fmt)
  add_dependencies(plugin_contract_test flow_plugins imu_plugins meadow virtual_firefly hover_controller
                   planar_body)
  if(TARGET centeye_firefly)
    add_dependencies(plugin_contract_test centeye_firefly)
  endif()

  beeloop_add_test(NAME virtual_firefly_test SOURCES virtual_firefly_test.cpp
                   DEPS beeloop::core beeloop::testing fmt::fmt)
  add_dependencies(virtual_firefly_test virtual_firefly)

  beeloop_add_test(NAME replay_test SOURCES replay_test.cpp DEPS beeloop::core fmt::fmt)
  target_compile_definitions(replay_test PRIVATE BEELOOP_CLI="$<TARGET_FILE:beeloop>")
  add_dependencies(replay_test beeloop flow_plugins imu_plugins meadow virtual_firefly hover_controller
                   planar_body)
  if(TARGET replay_benchmark)
    target_compile_definitions(replay_test PRIVATE
                               BEELOOP_REPLAY_BENCHMARK="$<TARGET_FILE:replay_benchmark>")
    add_dependencies(replay_test replay_benchmark)
  endif()

  beeloop_add_test(NAME metrics_test SOURCES metrics_test.cpp DEPS fmt::fmt)
  target_compile_definitions(metrics_test PRIVATE BEELOOP_CLI="$<TARGET_FILE:beeloop>")
  add_dependencies(metrics_test beeloop flow_plugins imu_plugins meadow virtual_firefly hover_controller
                   planar_body)

  beeloop_add_test(NAME run_folder_test SOURCES run_folder_test.cpp DEPS beeloop::core fmt::fmt)
  target_compile_definitions(run_folder_test PRIVATE BEELOOP_CLI="$<TARGET_FILE:beeloop>")
  add_dependencies(run_folder_test beeloop flow_plugins imu_plugins meadow virtual_firefly hover_controller
                   planar_body)
endif()

# `beeloop plugin new`'s output and refusals (building it: sdk.out_of_tree_plugin).
beeloop_add_test(NAME plugin_scaffold_test SOURCES plugin_scaffold_test.cpp DEPS fmt::fmt)
target_compile_definitions(plugin_scaffold_test PRIVATE BEELOOP_CLI="$<TARGET_FILE:beeloop>")
add_dependencies(plugin_scaffold_test beeloop)

# Hardware in the loop on the emulated bench, through the command line.
if(TARGET centeye_firefly AND TARGET beeloop-hardware AND TARGET flow_plugins AND TARGET meadow
   AND TARGET virtual_firefly AND TARGET hover_controller AND TARGET planar_body)
  beeloop_add_test(NAME hwil_test SOURCES hwil_test.cpp DEPS fmt::fmt)
  target_compile_definitions(hwil_test PRIVATE BEELOOP_CLI="$<TARGET_FILE:beeloop>")
  add_dependencies(hwil_test beeloop beeloop-hardware centeye_firefly flow_plugins imu_plugins meadow
                   virtual_firefly hover_controller planar_body)

  # `beeloop calibrate capture`, resumed after kill -9, and build-lut on its samples.
  beeloop_add_test(NAME calibration_capture_test SOURCES calibration_capture_test.cpp
                   DEPS fmt::fmt beeloop::sensors)
  target_compile_definitions(calibration_capture_test PRIVATE BEELOOP_CLI="$<TARGET_FILE:beeloop>")
  add_dependencies(calibration_capture_test beeloop beeloop-hardware beeloop-calibrate
                   centeye_firefly meadow)
endif()

# The flow slot on the emulated bridge board, through the command line.
if(TARGET board_flow AND TARGET board_hover AND TARGET centeye_firefly AND TARGET flow_plugins
   AND TARGET meadow AND TARGET virtual_firefly AND TARGET hover_controller AND TARGET planar_body)
  beeloop_add_test(NAME board_flow_test SOURCES board_flow_test.cpp DEPS fmt::fmt)
  target_compile_definitions(board_flow_test PRIVATE BEELOOP_CLI="$<TARGET_FILE:beeloop>")
  add_dependencies(board_flow_test beeloop board_flow board_hover centeye_firefly flow_plugins
                   imu_plugins meadow virtual_firefly hover_controller planar_body)
  # The ARM firmware under qemu-system-arm (scripts/beeloop.sh qemu builds the
  # image and names it in BEELOOP_QEMU_FIRMWARE; skipped without it).
  if(TARGET beeloop-hardware)
    beeloop_add_test(NAME qemu_board_test SOURCES qemu_board_test.cpp DEPS fmt::fmt)
    target_compile_definitions(qemu_board_test PRIVATE BEELOOP_CLI="$<TARGET_FILE:beeloop>")
    add_dependencies(qemu_board_test beeloop beeloop-hardware board_flow board_hover flow_plugins
                     imu_plugins meadow virtual_firefly hover_controller planar_body)
  endif()
endif()

# The cost models through real runs against hand-worked figures.
if(TARGET flow_plugins AND TARGET meadow AND TARGET virtual_firefly AND TARGET hover_controller
   AND TARGET planar_body)
  beeloop_add_test(NAME cost_model_test SOURCES cost_model_test.cpp
                   DEPS fmt::fmt yaml-cpp beeloop::sensors beeloop::core)
  target_compile_definitions(cost_model_test PRIVATE BEELOOP_CLI="$<TARGET_FILE:beeloop>")
  add_dependencies(cost_model_test beeloop flow_plugins imu_plugins meadow virtual_firefly hover_controller
                   planar_body)
endif()

# `beeloop sweep --slurm` on a real single-node SLURM cluster that the test
# starts (tests/slurm/single_node_cluster.sh) and stops; the quick sweep
# through it against a local run, with a task cancelled and resubmitted.
if(TARGET flow_plugins AND TARGET meadow AND TARGET virtual_firefly AND TARGET hover_controller
   AND TARGET planar_body)
  beeloop_add_test(NAME slurm_test SOURCES slurm_test.cpp DEPS fmt::fmt)
  target_compile_definitions(slurm_test PRIVATE BEELOOP_CLI="$<TARGET_FILE:beeloop>")
  add_dependencies(slurm_test beeloop beeloop-sweep flow_plugins imu_plugins meadow virtual_firefly
                   hover_controller planar_body)
endif()

# `beeloop compare` on short real runs (LK and II through the whole loop) and on
# hand-made broken run folders.
if(TARGET flow_plugins AND TARGET meadow AND TARGET virtual_firefly AND TARGET hover_controller
   AND TARGET planar_body)
  beeloop_add_test(NAME compare_test SOURCES compare_test.cpp DEPS fmt::fmt)
  target_compile_definitions(compare_test PRIVATE BEELOOP_CLI="$<TARGET_FILE:beeloop>")
  add_dependencies(compare_test beeloop flow_plugins imu_plugins meadow virtual_firefly hover_controller
                   planar_body)
endif()

# Each pixel-integration mode's sensor image against an 8 x 8 supersampled reference.
if(TARGET beeloop::environment AND TARGET beeloop::sensors)
  beeloop_add_test(NAME pixel_integration_fidelity_test SOURCES pixel_integration_fidelity_test.cpp
                   DEPS beeloop::environment beeloop::sensors fmt::fmt)
  target_compile_definitions(pixel_integration_fidelity_test PRIVATE
    BEELOOP_TEST_DATA_ROOT="${PROJECT_BINARY_DIR}/${CMAKE_INSTALL_DATADIR}/beeloop")
endif()
# Our LK's reading of a small rendered turn against the analytic field, with
# and without its prefilter (docs/flow-algorithms.md).
if(TARGET beeloop::environment AND TARGET beeloop::sensors AND TARGET beeloop::flow)
  beeloop_add_test(NAME rendered_turn_test SOURCES rendered_turn_test.cpp
                   DEPS beeloop::environment beeloop::sensors beeloop::flow opencv_core opencv_imgproc)
  target_compile_definitions(rendered_turn_test PRIVATE
    BEELOOP_TEST_DATA_ROOT="${PROJECT_BINARY_DIR}/${CMAKE_INSTALL_DATADIR}/beeloop")
endif()
