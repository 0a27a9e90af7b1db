#!/usr/bin/env bash
# Run one shipped configuration end to end, shortened, and check the run
# folder: every file present, a completed status, and a plot.
set -euo pipefail
beeloop="$1" config="$2" out="$3"
rm -rf "$out"
"$beeloop" run "$config" --set run.duration_s="${BEELOOP_TEST_DURATION_S:-4}" -o "$out"
for f in config.yaml timeseries.csv metrics.json metadata.json plot.png; do
  [ -s "$out/$f" ] || { echo "missing $out/$f" >&2; exit 1; }
done
grep -q '"status": "completed"' "$out/metrics.json" || { cat "$out/metrics.json" >&2; exit 1; }
# The resolved configuration reproduces the run byte for byte.
"$beeloop" run "$out/config.yaml" --set run.plot=false -o "$out/again" -q
cmp "$out/timeseries.csv" "$out/again/timeseries.csv"
cmp "$out/metrics.json" "$out/again/metrics.json"
echo "ok: $config"
