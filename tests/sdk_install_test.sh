#!/usr/bin/env bash
# The researcher's path: install beeloop, then, against the installed package
# only (find_package(beeloop), beeloop_add_plugin, beeloop::testing):
#  1. the installed example plugin (share/beeloop/examples) is built and run
#     with an installed config (share/beeloop/configs) through BEELOOP_PLUGIN_PATH;
#  2. for each of the six slots, `beeloop plugin new` writes a project that
#     builds with no CMAKE_BUILD_TYPE given (Release is used), passes its own
#     test, and runs its config (the hover job with it in its slot) to completion.
set -euo pipefail
build="$1" src="$2"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
prefix="$work/prefix"
beeloop="$prefix/bin/beeloop"
SECONDS=0
cmake --install "$build" --prefix "$prefix" > "$work/install.log"
unset BEELOOP_DATA_DIR BEELOOP_PLUGIN_PATH

# What a researcher starts from is installed.
share="$prefix/share/beeloop"
for f in examples/block_matching_flow/CMakeLists.txt examples/block_matching_flow/block_matching_flow.cpp \
         configs/hover.yaml configs/sweeps/quick.yaml; do
  [ -f "$share/$f" ] || { echo "not installed: share/beeloop/$f" >&2; exit 1; }
done
for h in beeloop/testing/plugin_harness.hpp beeloop/testing/frames.hpp beeloop/testing/controller_inputs.hpp \
         beeloop/testing/fake_environment.hpp beeloop/testing/parameter_error.hpp beeloop/testing/temp_dir.hpp \
         beeloop/hardware/firefly_device.hpp beeloop/firmware/protocol.hpp beeloop/firmware/chip_bus.hpp; do
  [ -f "$prefix/include/$h" ] || { echo "not installed: include/$h" >&2; exit 1; }
done

# Built against a sanitizer build of beeloop (the asan preset), a project needs
# the same flags: an executable that links the instrumented libraries must
# load the sanitizer runtime first. Empty for the release preset.
cache_value() { sed -n "s/^$1:[A-Z]*=//p" "$build/CMakeCache.txt"; }
same_flags=(-DCMAKE_CXX_FLAGS="$(cache_value CMAKE_CXX_FLAGS)"
            -DCMAKE_EXE_LINKER_FLAGS="$(cache_value CMAKE_EXE_LINKER_FLAGS)"
            -DCMAKE_SHARED_LINKER_FLAGS="$(cache_value CMAKE_SHARED_LINKER_FLAGS)")

# A project configured with no CMAKE_BUILD_TYPE builds Release (-O3), not CMake's -O0.
expect_release() {  # build folder, target
  grep -q '^CMAKE_BUILD_TYPE:STRING=Release$' "$1/CMakeCache.txt" ||
    { echo "$1: CMAKE_BUILD_TYPE is not Release by default" >&2; exit 1; }
  # Read whole, not piped into grep -q: an early exit of grep would fail the pipe (pipefail).
  local commands
  commands="$(ninja -C "$1" -t commands "$2")"
  [[ "$commands" == *" -O3 "* ]] || { echo "$1: $2 is not compiled with -O3" >&2; exit 1; }
}

# 1. The installed example, built out of its read-only installed folder.
cmake -S "$share/examples/block_matching_flow" -B "$work/plugin" -G Ninja \
  -DCMAKE_PREFIX_PATH="$prefix" "${same_flags[@]}" > "$work/configure.log"
cmake --build "$work/plugin" -j 2 > "$work/build.log"
expect_release "$work/plugin" block_matching_flow
export BEELOOP_PLUGIN_PATH="$work/plugin"
"$beeloop" plugins | tee "$work/plugins.txt"
grep -q "block_matching" "$work/plugins.txt"
grep -q max_shift_px <<< "$("$beeloop" plugins --describe block_matching)"
"$beeloop" run "$share/configs/hover.yaml" --set flow.plugin=block_matching \
  --set run.duration_s=3 --set run.plot=false -q -o "$work/run"
grep -q '"status": "completed"' "$work/run/metrics.json"
grep -q "$work/plugin/block_matching_flow.so" "$work/run/metadata.json"
unset BEELOOP_PLUGIN_PATH
echo "example plugin: built and run (${SECONDS} s so far)"

# 2. The scaffold, one project per slot.
for slot in environment sensor imu flow controller plant; do
  start=$SECONDS
  name="my_$slot"
  project="$work/new/$name"
  "$beeloop" plugin new --slot "$slot" "$name" -o "$project" > "$work/new_$slot.txt"
  cmake -S "$project" -B "$project/build" -G Ninja -DCMAKE_PREFIX_PATH="$prefix" "${same_flags[@]}" \
    > "$work/configure_$slot.log"
  cmake --build "$project/build" -j 2 > "$work/build_$slot.log" ||
    { cat "$work/build_$slot.log" >&2; exit 1; }
  expect_release "$project/build" "$name"
  ctest --test-dir "$project/build" --output-on-failure > "$work/ctest_$slot.log" ||
    { cat "$work/ctest_$slot.log" >&2; exit 1; }
  # Its own test ran, all of it: "100% tests passed, 0 tests failed out of N", N >= 3.
  grep -Eq '100% tests passed, 0 tests failed out of ([3-9]|[1-9][0-9])' "$work/ctest_$slot.log" ||
    { cat "$work/ctest_$slot.log" >&2; exit 1; }
  # Its config, from the project folder as the printed next steps say.
  (cd "$project" && "$beeloop" run "$name.yaml" --set run.plot=false -q -o "$work/runs/$name")
  grep -q '"status": "completed"' "$work/runs/$name/metrics.json" ||
    { cat "$work/runs/$name/metrics.json" >&2; exit 1; }
  grep -q "$project/build/$name.so" "$work/runs/$name/metadata.json"
  echo "plugin new --slot $slot: built Release, $(grep -Eo 'out of [0-9]+' "$work/ctest_$slot.log" | \
    cut -d' ' -f3) tests passed, hover job completed ($((SECONDS - start)) s)"
done

# The hardware part is installed too: the bench tool finds the installed
# plugin and LUT and talks to the emulated board.
"$beeloop" hardware probe "$share/configs/hover_hwil_emulated.yaml" --frames 5 | tee "$work/probe.txt"
grep -q "chip probe: answered" "$work/probe.txt"
echo "ok: out-of-tree plugins built against $prefix and run (${SECONDS} s)"
