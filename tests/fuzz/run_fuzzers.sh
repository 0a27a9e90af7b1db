#!/usr/bin/env bash
# Runs every libFuzzer target of a `fuzz` preset build for a bounded time.
#   tests/fuzz/run_fuzzers.sh BUILD_DIR SECONDS_PER_TARGET [TARGET...]
# Each target starts from a fresh temporary corpus seeded from the repo's own
# inputs (configs/, configs/sweeps/, the generated meadow scene, the hand-made
# seeds in tests/fuzz/corpus/<target>/ and those beeloop_fuzz_seeds writes with
# the project's writers). Prints executions and coverage per target; exits 1 on
# any finding (crash, sanitizer report, leak, timeout, out of memory), keeping
# the input under $BEELOOP_FUZZ_FINDINGS (default BUILD_DIR/fuzz-findings).
set -euo pipefail
if (($# < 2)); then
  echo "usage: $0 BUILD_DIR SECONDS_PER_TARGET [TARGET...]" >&2
  exit 2
fi
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
repo="$(cd "$here/../.." && pwd)"
build="$(cd "$1" && pwd)"
seconds="$2"
shift 2
all_targets=(config sweep scene calibration_csv lut firmware_protocol firefly_link)
targets=("${@:-${all_targets[@]}}")
bin="$build/bin/fuzz"
findings="${BEELOOP_FUZZ_FINDINGS:-$build/fuzz-findings}"

work="$(mktemp -d "${TMPDIR:-/tmp}/beeloop-fuzz-run.XXXXXX")"
trap 'rm -rf "$work"' EXIT
"$bin/beeloop_fuzz_seeds" "$work/generated"

# The repo's inputs for one target, copied (never fuzzed in place: libFuzzer
# writes what it finds into the first corpus folder).
seed() {
  local target="$1" dir="$work/corpus/$1" f
  mkdir -p "$dir"
  for f in "$here/corpus/$target"/* "$work/generated/$target"/*; do
    [ -f "$f" ] && cp "$f" "$dir/"
  done
  case "$target" in
    config) cp "$repo"/configs/*.yaml "$dir/" ;;
    sweep) cp "$repo"/configs/sweeps/*.yaml "$dir/" ;;
    scene)
      for f in "$build"/share/beeloop/scenes/*/*.yaml; do
        [ -f "$f" ] && cp "$f" "$dir/$(basename "$(dirname "$f")")_$(basename "$f")"
      done
      ;;
  esac
  return 0
}

# Leaks are findings too; UBSan reports abort (the preset builds with
# -fno-sanitize-recover=undefined) with a stack.
export ASAN_OPTIONS="${ASAN_OPTIONS:-abort_on_error=1:detect_leaks=1}"
export UBSAN_OPTIONS="${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}"
unset BEELOOP_PLUGIN_PATH

failed=()
printf '%-18s %10s %8s %8s %8s  %s\n' target executions exec/s cov ft result
for target in "${targets[@]}"; do
  exe="$bin/${target}_fuzzer"
  if [ ! -x "$exe" ]; then
    echo "no fuzzer $exe: build it with cmake --build --preset fuzz" >&2
    exit 2
  fi
  seed "$target"
  mkdir -p "$findings/$target" "$work/tmp/$target"
  log="$work/$target.log"
  # A fixed seed (BEELOOP_FUZZ_SEED, default 1): CI explores the same mutations
  # each time, so a finding is there on every run, not by chance on one; set
  # another seed, or 0 for a random one, to explore elsewhere (docs/fuzzing.md).
  options=(-max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 -print_final_stats=1
           -seed="${BEELOOP_FUZZ_SEED:-1}" -artifact_prefix="$findings/$target/")
  case "$target" in
    config | sweep | scene) options+=(-dict="$here/yaml.dict") ;;
  esac
  rc=0
  TMPDIR="$work/tmp/$target" "$exe" "${options[@]}" "$work/corpus/$target" >"$log" 2>&1 || rc=$?
  # A target that died early has no statistics: "?" (grep finding nothing is no error here).
  executions="$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -1)"
  rate="$(sed -n 's/^stat::average_exec_per_sec: *//p' "$log" | tail -1)"
  cov="$( (grep -o 'cov: [0-9]*' "$log" || true) | tail -1 | cut -d' ' -f2)"
  ft="$( (grep -o 'ft: [0-9]*' "$log" || true) | tail -1 | cut -d' ' -f2)"
  if ((rc == 0)); then
    result=ok
  else
    result="FINDING (exit $rc)"
    failed+=("$target")
  fi
  printf '%-18s %10s %8s %8s %8s  %s\n' "$target" "${executions:-?}" "${rate:-?}" "${cov:-?}" \
    "${ft:-?}" "$result"
  if ((rc != 0)); then
    kept="$findings/$target/fuzz.log"
    cp "$log" "$kept"
    echo "---- $target: last lines of the log (whole log: $kept)"
    (grep -v '^#[0-9]' "$log" || true) | tail -40
    for f in "$findings/$target"/{crash,leak,timeout,oom,slow-unit}-*; do
      [ -f "$f" ] && echo "---- $target: input kept in $f (rerun: $exe $f)"
    done
  fi
done

if ((${#failed[@]})); then
  echo "== fuzzing found problems in: ${failed[*]} (inputs under $findings)" >&2
  exit 1
fi
echo "== fuzzing: no findings (${#targets[@]} targets, ${seconds} s each)"
