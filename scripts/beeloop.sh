#!/usr/bin/env bash
# One entry point for a fresh Debian 12 machine (run as root, or with sudo
# available): installs what is missing from Debian's packages, builds, and
#   demo       runs the main job: beeloop run configs/hover.yaml (+ plot)
#   test       runs the whole test suite (Release preset)
#   test-asan  builds and runs the suite under ASan + UBSan
#   firmware   cross-compiles the STM32F4 bridge-board firmware
#              (hardware/firmware/board/stm32f4) and prints its size
#   qemu       cross-compiles the firmware for QEMU's mps2-an386
#              (hardware/firmware/board/mps2_an386) and runs the tests that
#              drive the ARM binary under qemu-system-arm (after `test`'s build)
#   fuzz       builds the parsers' libFuzzer targets with clang (ASan + UBSan)
#              and runs each for $BEELOOP_FUZZ_SECONDS (default 20; docs/fuzzing.md)
#   mutate [--quick] [AREA|ID ...]
#              mutation testing: each mutant of tests/mutation/mutants.toml is
#              built into a copy of the tree (build/mutate) and must make a test
#              fail; prints a table and the score (docs/testing.md)
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$here"
mode="${1:-demo}"
shift || true

packages=(build-essential cmake ninja-build pkg-config git
  libeigen3-dev libopencv-dev libassimp-dev libyaml-cpp-dev
  libgtest-dev libgmock-dev googletest libbenchmark-dev
  libcli11-dev libfmt-dev libxxhash-dev libpng-dev
  libegl-dev libgl-dev libgles-dev libegl-mesa0 libgl1-mesa-dri libgbm-dev
  libx11-dev libxrandr-dev libxext-dev libxpresent-dev xvfb
  python3 python3-matplotlib python3-numpy python3-dev pybind11-dev python3-pybind11
  python3-yaml python3-optuna)

# The test modes also start a private single-node SLURM cluster (slurm_test) and a
# PostgreSQL server (optimize: two workers on one study), check the 6-DOF hover LQR
# against scipy (control.rigid_hover_care), and execute the notebook
# docs/examples/design_search.ipynb (docs.notebook).
test_packages=(slurmctld slurmd slurm-client munge python3-scipy python3-pytest postgresql python3-psycopg2
  python3-nbconvert python3-ipykernel)

# Only the firmware mode needs the cross toolchain.
firmware_packages=(gcc-arm-none-eabi libnewlib-arm-none-eabi libstdc++-arm-none-eabi-newlib)
# ... and the qemu mode, the emulator of the ARM board.
qemu_packages=("${firmware_packages[@]}" qemu-system-arm)

# Only the fuzz mode needs clang and its libFuzzer runtime (docs/fuzzing.md).
fuzz_packages=(clang libclang-rt-14-dev)

install_missing() {
  local missing=() p
  for p in "$@"; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
  done
  if ((${#missing[@]})); then
    echo "== installing: ${missing[*]}"
    local sudo_cmd=""
    [ "$(id -u)" -ne 0 ] && sudo_cmd="sudo"
    $sudo_cmd apt-get update -qq
    DEBIAN_FRONTEND=noninteractive $sudo_cmd apt-get install -y -qq --no-install-recommends "${missing[@]}"
  fi
}
install_missing "${packages[@]}"

jobs="${BEELOOP_JOBS:-$(nproc)}"
build() {
  local preset="$1"
  cmake --preset "$preset" >/dev/null
  cmake --build --preset "$preset" -j "$jobs"
}

# The Python package (docs/python.md), importable by Debian's python3 with no
# PYTHONPATH: a .pth file in its site-packages names this checkout's
# build/release/python (the last checkout set up wins).
link_python_package() {
  local site pth sudo_cmd=""
  site="$(/usr/bin/python3 -c 'import site; print(site.getsitepackages()[0])')"
  pth="$site/beeloop.pth"
  if [ "$(cat "$pth" 2>/dev/null)" != "$here/build/release/python" ]; then
    [ "$(id -u)" -ne 0 ] && sudo_cmd="sudo"
    $sudo_cmd mkdir -p "$site"
    echo "$here/build/release/python" | $sudo_cmd tee "$pth" >/dev/null
  fi
}

case "$mode" in
  demo)
    build release
    link_python_package
    ./build/release/bin/beeloop run configs/hover.yaml
    echo "== plot: runs/hover/plot.png"
    ;;
  test)
    install_missing "${test_packages[@]}"
    build release
    link_python_package
    ctest --preset release
    ;;
  test-asan)
    install_missing "${test_packages[@]}"
    build asan
    # BEELOOP_ASAN_EXCLUDE: a ctest regex of tests to leave out (.ci/run: those
    # whose subject is not memory safety and that its release leg runs).
    ctest --preset asan ${BEELOOP_ASAN_EXCLUDE:+--exclude-regex "$BEELOOP_ASAN_EXCLUDE"}
    ;;
  firmware)
    install_missing "${firmware_packages[@]}"
    # An absolute toolchain path: CMake does not resolve a relative one against the cwd.
    cmake -S hardware/firmware/board/stm32f4 -B build/firmware-stm32f4 -G Ninja \
      -DCMAKE_TOOLCHAIN_FILE="$here/hardware/firmware/board/common/arm-none-eabi.cmake" >/dev/null
    cmake --build build/firmware-stm32f4 -j "$jobs"
    echo "== firmware: build/firmware-stm32f4/beeloop_firmware_stm32f4.{elf,bin}"
    arm-none-eabi-size build/firmware-stm32f4/beeloop_firmware_stm32f4.elf
    # Flash and RAM against the part's limits, from the linker map (fails when over).
    python3 scripts/firmware_memory.py build/firmware-stm32f4/beeloop_firmware_stm32f4.map
    ;;
  qemu)
    install_missing "${qemu_packages[@]}" "${test_packages[@]}"
    cmake -S hardware/firmware/board/mps2_an386 -B build/firmware-mps2 -G Ninja \
      -DCMAKE_TOOLCHAIN_FILE="$here/hardware/firmware/board/common/arm-none-eabi.cmake" >/dev/null
    cmake --build build/firmware-mps2 -j "$jobs"
    python3 scripts/firmware_memory.py build/firmware-mps2/beeloop_firmware_mps2_an386.map
    build release
    BEELOOP_QEMU_FIRMWARE="$here/build/firmware-mps2/beeloop_firmware_mps2_an386.elf" \
      ctest --preset release -R '^QemuBoardTest[.]' --no-tests=error
    ;;
  fuzz)
    # libFuzzer targets for the parsers under ASan + UBSan, each for a bounded time (docs/fuzzing.md).
    install_missing "${fuzz_packages[@]}"
    build fuzz
    tests/fuzz/run_fuzzers.sh build/fuzz "${BEELOOP_FUZZ_SECONDS:-20}"
    ;;
  mutate)
    install_missing "${test_packages[@]}"
    python3 scripts/mutate.py "$@"
    ;;
  *)
    echo "usage: $0 [demo|test|test-asan|firmware|qemu|fuzz|mutate [--quick] [AREA|ID ...]]" >&2
    exit 2
    ;;
esac
