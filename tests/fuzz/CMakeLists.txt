# libFuzzer targets for the parsers (docs/fuzzing.md). Configured by the `fuzz`
# preset: clang, every library compiled with -fsanitize=address,undefined and
# -fsanitize=fuzzer-no-link (coverage for the fuzzer), the targets linked with
# -fsanitize=fuzzer (libFuzzer's main).
if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  message(FATAL_ERROR "BEELOOP_FUZZ needs clang (libFuzzer), found ${CMAKE_CXX_COMPILER_ID}: "
                      "cmake --preset fuzz")
endif()
if(NOT CMAKE_CXX_FLAGS MATCHES "fuzzer-no-link" OR NOT CMAKE_CXX_FLAGS MATCHES "address")
  message(FATAL_ERROR "BEELOOP_FUZZ needs the whole tree built with "
                      "-fsanitize=address,undefined,fuzzer-no-link in CMAKE_CXX_FLAGS: "
                      "cmake --preset fuzz")
endif()
foreach(part IN ITEMS core physics control flow environment sensors hardware plugins)
  if(NOT part IN_LIST BEELOOP_PARTS)
    message(FATAL_ERROR "BEELOOP_FUZZ needs every part (the config target loads every plugin); "
                        "BEELOOP_PARTS leaves out '${part}'")
  endif()
endforeach()

# Code no fuzzer reaches -- the domain libraries and plugin adapters, built only
# so that the config target can load the real plugins' parameter declarations,
# and the renderer half of the environment library -- is compiled without UBSan:
# UBSan makes Eigen code about five times slower to compile (lqr.cpp: 97 s at -O1
# against 23 s with ASan alone) and would cost the fuzz leg minutes for nothing.
# ASan stays on everywhere.
set(beeloop_fuzz_unreached_targets beeloop_physics beeloop_control beeloop_flow flow_plugins
    planar_body hover_controller meadow virtual_firefly centeye_firefly centeye_firefly_settings)
foreach(target IN LISTS beeloop_fuzz_unreached_targets)
  target_compile_options(${target} PRIVATE -fno-sanitize=undefined)
endforeach()
set_property(SOURCE src/renderer.cpp src/egl_context.cpp src/model_loader.cpp src/three_ds.cpp
                    src/meadow_assets.cpp
             DIRECTORY ${PROJECT_SOURCE_DIR}/environment
             APPEND PROPERTY COMPILE_OPTIONS -fno-sanitize=undefined)

# beeloop_add_fuzzer(NAME <name> SOURCES ... DEPS ...): bin/fuzz/<name>_fuzzer.
function(beeloop_add_fuzzer)
  cmake_parse_arguments(ARG "" "NAME" "SOURCES;DEPS" ${ARGN})
  set(target ${ARG_NAME}_fuzzer)
  add_executable(${target} ${ARG_SOURCES})
  target_compile_options(${target} PRIVATE ${BEELOOP_WARNING_FLAGS})
  target_include_directories(${target} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(${target} PRIVATE ${ARG_DEPS})
  target_link_options(${target} PRIVATE -fsanitize=fuzzer)
  set_target_properties(${target} PROPERTIES RUNTIME_OUTPUT_DIRECTORY "${PROJECT_BINARY_DIR}/bin/fuzz")
  set(beeloop_fuzzers ${beeloop_fuzzers} ${target} PARENT_SCOPE)
endfunction()

set(beeloop_fuzzers)
beeloop_add_fuzzer(NAME config SOURCES config_fuzzer.cpp DEPS beeloop::core)
beeloop_add_fuzzer(NAME sweep SOURCES sweep_fuzzer.cpp DEPS beeloop_sweep_internal)
beeloop_add_fuzzer(NAME scene SOURCES scene_fuzzer.cpp DEPS beeloop::environment)
beeloop_add_fuzzer(NAME calibration_csv SOURCES calibration_csv_fuzzer.cpp DEPS beeloop::sensors)
beeloop_add_fuzzer(NAME lut SOURCES lut_fuzzer.cpp DEPS beeloop::sensors PkgConfig::XXHASH)
beeloop_add_fuzzer(NAME firmware_protocol SOURCES firmware_protocol_fuzzer.cpp
                   DEPS beeloop::firmware)
beeloop_add_fuzzer(NAME firefly_link SOURCES firefly_link_fuzzer.cpp DEPS beeloop::hardware util)

# Seeds written by the project's own writers (LUT headers, CSVs, protocol
# messages); run_fuzzers.sh calls it to fill each target's corpus.
add_executable(beeloop_fuzz_seeds make_seeds.cpp)
target_compile_options(beeloop_fuzz_seeds PRIVATE ${BEELOOP_WARNING_FLAGS})
target_link_libraries(beeloop_fuzz_seeds PRIVATE beeloop::sensors beeloop::firmware)
set_target_properties(beeloop_fuzz_seeds PROPERTIES RUNTIME_OUTPUT_DIRECTORY "${PROJECT_BINARY_DIR}/bin/fuzz")

# Everything the fuzz leg needs, and nothing else: `cmake --build --preset fuzz`.
# The plugins are loaded by the config target; the meadow scene is a seed of the scene target.
add_custom_target(beeloop_fuzz)
add_dependencies(beeloop_fuzz ${beeloop_fuzzers} beeloop_fuzz_seeds flow_plugins imu_plugins planar_body
                 hover_controller meadow virtual_firefly centeye_firefly beeloop_meadow_assets)
