#!/usr/bin/env bash
# Run one shipped configuration end to end, shortened, and check the run
# folder: every file present, a completed status, and a plot. Extra arguments
# go to both runs (a bench config is run with --set sensor.transport=emulated).
set -euo pipefail
beeloop="$1" config="$2" out="$3"
shift 3
rm -rf "$out"
# The display the run will use: the file's, unless the extra arguments set it
# (the bench configs run offscreen here).
display_x11=false
if grep -q "display: x11" "$config"; then display_x11=true; fi
for arg in "$@"; do
  if [ "$arg" = sensor.display=x11 ]; then
    display_x11=true
  elif [ "${arg#sensor.display=}" != "$arg" ]; then
    display_x11=false
  fi
done
if $display_x11; then
  # The stimulus display needs an X server: the test brings its own Xvfb
  # (-displayfd picks a free display number and writes it once ready).
  command -v Xvfb >/dev/null || { echo "Xvfb not installed: apt-get install xvfb" >&2; exit 1; }
  fdfile="$(mktemp)"
  Xvfb -displayfd 5 -screen 0 640x480x24 -nolisten tcp -noreset 5>"$fdfile" 2>/dev/null &
  xvfb_pid=$!
  trap 'kill "$xvfb_pid" 2>/dev/null; wait "$xvfb_pid" 2>/dev/null; rm -f "$fdfile"' EXIT
  for _ in $(seq 100); do [ -s "$fdfile" ] && break; sleep 0.1; done
  [ -s "$fdfile" ] || { echo "Xvfb did not start" >&2; exit 1; }
  export DISPLAY=":$(head -n 1 "$fdfile")"
fi
"$beeloop" validate "$config" "$@" >/dev/null
# Bench configs fail a real-time run that misses deadlines (deadline_policy:
# auto); here they run on the emulated board on cores shared with other tests,
# so misses are a warning (tests/run_folder_test.cpp checks the policy itself).
"$beeloop" run "$config" --set run.duration_s="${BEELOOP_TEST_DURATION_S:-4}" -o "$out" \
  --set run.deadline_policy=warn "$@"
for f in config.yaml timeseries.csv metrics.json metadata.json plot.png; do
  [ -s "$out/$f" ] || { echo "missing $out/$f" >&2; exit 1; }
done
# Several sensors, or body rates fitted to the flow: every sensor's flow in plot_sensors.png.
if grep -qE '^sensors:|rate_fit: (optical_axis|three_axes)' "$config"; then
  [ -s "$out/plot_sensors.png" ] || { echo "missing $out/plot_sensors.png" >&2; exit 1; }
fi
[ ! -e "$out/incomplete.json" ] || { echo "$out/incomplete.json left behind" >&2; exit 1; }
grep -q '"status": "completed"' "$out/metrics.json" || { cat "$out/metrics.json" >&2; exit 1; }
# The resolved configuration reproduces the run byte for byte.
"$beeloop" run "$out/config.yaml" --set run.plot=false -o "$out/again" -q
# The same settings, but for the provenance comments and the two set here.
settings() { grep -vE '^#|^  output_dir:|^  plot:' "$1"; }
diff <(settings "$out/config.yaml") <(settings "$out/again/config.yaml")
if grep -q '"clock": "real_time"' "$out/metadata.json"; then
  # Paced to wall time with a device's clock in the loop: the frame intervals
  # differ from run to run, so the bytes do (the hardware tests bound by how much).
  echo "ok: $config (real time: same resolved configuration; series not compared)"
  exit 0
fi
cmp "$out/timeseries.csv" "$out/again/timeseries.csv"
cmp "$out/metrics.json" "$out/again/metrics.json"
echo "ok: $config"
