#!/usr/bin/env bash
# One entry point for a fresh Debian 12 machine (run as root, or with sudo
# available): installs what is missing from Debian's packages, builds, and
#   demo       runs the main job: beeloop run configs/hover.yaml (+ plot)
#   test       runs the whole test suite (Release preset)
#   test-asan  builds and runs the suite under ASan + UBSan
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$here"
mode="${1:-demo}"

packages=(build-essential cmake ninja-build pkg-config git
  libeigen3-dev libopencv-dev libassimp-dev libyaml-cpp-dev
  libgtest-dev libgmock-dev googletest libbenchmark-dev
  libcli11-dev libfmt-dev
  libegl-dev libgl-dev libgles-dev libegl-mesa0 libgl1-mesa-dri libgbm-dev
  python3 python3-matplotlib python3-numpy)

missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]})); then
  echo "== installing: ${missing[*]}"
  sudo_cmd=""
  [ "$(id -u)" -ne 0 ] && sudo_cmd="sudo"
  $sudo_cmd apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo_cmd apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi

jobs="${BEELOOP_JOBS:-$(nproc)}"
build() {
  local preset="$1"
  cmake --preset "$preset" >/dev/null
  cmake --build --preset "$preset" -j "$jobs"
}

case "$mode" in
  demo)
    build release
    ./build/release/bin/beeloop run configs/hover.yaml
    echo "== plot: runs/hover/plot.png"
    ;;
  test)
    build release
    ctest --preset release
    ;;
  test-asan)
    build asan
    ctest --preset asan
    ;;
  *)
    echo "usage: $0 [demo|test|test-asan]" >&2
    exit 2
    ;;
esac
