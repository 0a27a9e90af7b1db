#!/usr/bin/env bash
# Whole-run timings of two beeloop builds, in turn (docs/performance.md):
# start-up (1-tick runs), the 120 s hover job, 20 s runs at 120 Hz per sensor
# size for the stage means, and 120 s LK points at 128 and 256 px. The machine's
# speed drifts by minutes, so each measurement runs A then B and the ratios are
# what to read.
#
#   benchmarks/time_whole_runs.sh OLD/bin/beeloop NEW/bin/beeloop OUT_DIR
#
# Writes OUT_DIR/whole_runs.csv: kind, binary, round, px, wall_s and the
# metadata's per-tick stage means in us (render and other are blank for builds
# older than beeloop 0.4.0, whose plant figure includes other).
set -euo pipefail
if [ $# -ne 3 ]; then
  echo "usage: $0 BEELOOP_A BEELOOP_B OUT_DIR" >&2
  exit 2
fi
declare -A bin=([a]="$1" [b]="$2")
out="$3"
cfg="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)/configs/hover.yaml"
mkdir -p "$out"
csv="$out/whole_runs.csv"
echo "kind,binary,round,px,wall_s,sensor_us,render_us,flow_us,controller_us,plant_us,other_us,busy_us" >"$csv"

# run KIND ROUND PX WHICH ARGS...: one timed run, one CSV row.
run() {
  local kind="$1" round="$2" px="$3" which="$4"
  shift 4
  local dir="$out/$kind-$px-$which" start end
  rm -rf "$dir"
  start=$(date +%s.%N)
  if ! "${bin[$which]}" run "$cfg" --set run.plot=false "$@" -o "$dir" -q >"$dir.log" 2>&1; then
    echo "$kind round $round, $px px, binary $which failed: see $dir.log" >&2
    return 0
  fi
  end=$(date +%s.%N)
  /usr/bin/python3 - "$kind" "$which" "$round" "$px" "$start" "$end" \
      "$dir/metadata.json" >>"$csv" <<'PY'
import json, sys
kind, which, rnd, px, start, end, meta = sys.argv[1:8]
wall = float(end) - float(start)
t = json.load(open(meta))["timing"]
us = lambda k: f"{t[k] * 1e6:.1f}" if k in t else ""
keys = ["sensor_mean_s", "render_mean_s", "flow_mean_s", "controller_mean_s",
        "plant_mean_s", "other_mean_s", "busy_mean_s"]
print(",".join([kind, which, rnd, px, f"{wall:.2f}"] + [us(k) for k in keys]))
PY
}

for r in 1 2 3 4 5; do
  for w in a b; do run startup $r 64 $w --set run.duration_s=0.01; done
done
for r in 1 2 3; do
  for w in a b; do run hover $r 64 $w; done
done
for px in 32 64 128 256; do
  for w in a b; do
    run stage20 1 $px $w --set run.duration_s=20 --set sensor.resolution_px=$px \
      --set run.loop_rate_hz=120
  done
done
for px in 128 256; do
  for w in a b; do
    run point120 1 $px $w --set sensor.resolution_px=$px --set run.loop_rate_hz=120
  done
done
echo "written: $csv"
