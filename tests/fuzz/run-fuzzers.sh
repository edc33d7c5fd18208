#!/usr/bin/env bash
# Runs every libFuzzer harness of tests/fuzz/ for a fixed number of executions (CI: .ci/run;
# docs/testing.md, "Fuzzing"). Fails on any finding (crash, sanitizer report, invariant, timeout,
# out-of-memory) and when the total executions fall short of the minimum.
#
#   tests/fuzz/run-fuzzers.sh [--build DIR] [--scale F] [--jobs N] [--work DIR]
#     --build DIR  the fuzz preset's build tree (default build/fuzz)
#     --scale F    multiply every harness's run budget by F (default 1; e.g. 10 for a long run)
#     --jobs N     harnesses run at once (default 2, the CI machine's cores)
#     --work DIR   working corpora and crash artifacts (default: a fresh temporary directory);
#                  the checked-in seeds are copied there, never modified
#   AUV_FUZZ_MIN_TOTAL: minimum total executions (default 10000000 x scale)
#   AUV_FUZZ_MIN_RX: minimum executions of fuzz_rx_invariants (default 1000000 x scale)
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
root="$(cd "$here/../.." && pwd)"
build="$root/build/fuzz"
scale=1
jobs=2
work=""
while [ $# -gt 0 ]; do
  case "$1" in
    --build) build="$(cd "$2" && pwd)"; shift 2 ;;
    --scale) scale="$2"; shift 2 ;;
    --jobs) jobs="$2"; shift 2 ;;
    --work) work="$2"; shift 2 ;;
    -h|--help) sed -n '2,13p' "$0"; exit 0 ;;
    *) echo "run-fuzzers.sh: unknown option '$1' (try --help)" >&2; exit 2 ;;
  esac
done
[ -n "$work" ] || work="$(mktemp -d /tmp/auv-fuzz.XXXXXX)"
mkdir -p "$work"

# name[:instance]  runs  max_len  dictionary. Budgets from the measured cost per execution
# (docs/testing.md, "Fuzzing"): together >= 1e7 executions, >= 1e6 of them through the structure-
# aware receive harness (two instances with their own corpora and seeds, so the two cores share
# it), in about 6 to 7 minutes on 2 cores; longest first.
harnesses=(
  "fuzz_rx_invariants:1  500000   256 -"
  "fuzz_rx_invariants:2  500000   256 -"
  "fuzz_codec           7400000   128 -"
  "fuzz_candump         1500000   256 candump.dict"
  "fuzz_fw_config        120000 10240 toml_fw_config.dict"
  "fuzz_scenario          60000  8192 toml_scenario.dict"
  "fuzz_firmware_rx        3000  1024 -"
)
min_rx="${AUV_FUZZ_MIN_RX:-$(awk -v s="$scale" 'BEGIN{printf "%d", 1e6*s}')}"
min_total="${AUV_FUZZ_MIN_TOTAL:-$(awk -v s="$scale" 'BEGIN{printf "%d", 1e7*s}')}"
# A sanitizer report is symbolized when llvm-symbolizer is found (Debian: llvm-22).
for d in /usr/lib/llvm-22/bin /usr/lib/llvm-19/bin; do
  if [ -x "$d/llvm-symbolizer" ]; then export PATH="$d:$PATH"; break; fi
done
export ASAN_OPTIONS="${ASAN_OPTIONS:-abort_on_error=0:detect_leaks=1}"
export UBSAN_OPTIONS="${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}"

run_one() {  # name[:instance] runs max_len dict
  local name="${1%%:*}" label="${1/:/-}" runs="$2" max_len="$3" dict="$4"
  local instance=0
  [ "$1" = "$name" ] || instance="${1#*:}"
  local exe="$build/tests/fuzz/$name"
  local corpus="$work/corpus/$label"
  mkdir -p "$corpus" "$work/artifacts"
  cp -n "$here/corpus/$name"/* "$corpus"/ 2>/dev/null || true
  local args=(-runs="$runs" -max_len="$max_len" -timeout=10 -rss_limit_mb=2048
              -max_total_time=900 -print_final_stats=1 -artifact_prefix="$work/artifacts/$label-")
  [ "$instance" -eq 0 ] || args+=(-seed="$instance")
  [ "$dict" = "-" ] || args+=(-dict="$here/dict/$dict")
  local extra=()
  [ -d "$here/regressions/$name" ] && extra+=("$here/regressions/$name")
  local start end rc=0
  start=$(date +%s.%N)
  "$exe" "${args[@]}" "$corpus" "${extra[@]}" >"$work/$label.log" 2>&1 || rc=$?
  end=$(date +%s.%N)
  local execs
  execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$work/$label.log" | tail -1)
  printf '%s %s %s %s\n' "$label" "$rc" "${execs:-0}" "$(awk -v a="$start" -v b="$end" 'BEGIN{printf "%.1f", b-a}')" \
    >"$work/$label.result"
}

if [ ! -d "$build/tests/fuzz" ]; then
  echo "run-fuzzers.sh: no fuzzers in $build (cmake --preset fuzz && cmake --build --preset fuzz)" >&2
  exit 2
fi
echo "run-fuzzers.sh: work directory $work, scale $scale, $jobs at once"
pids=()
for h in "${harnesses[@]}"; do
  read -r name runs max_len dict <<<"$h"
  runs=$(awk -v r="$runs" -v s="$scale" 'BEGIN{printf "%d", r*s}')
  while [ "$(jobs -rp | wc -l)" -ge "$jobs" ]; do sleep 0.5; done
  run_one "$name" "$runs" "$max_len" "$dict" &
  pids+=($!)
done
wait "${pids[@]}" || true

total=0
rx_total=0
failed=0
printf '%-21s %5s %12s %8s %10s\n' harness rc executions wall_s exec_per_s
for h in "${harnesses[@]}"; do
  read -r entry _ <<<"$h"
  name="${entry%%:*}"
  label="${entry/:/-}"
  read -r _ rc execs secs <"$work/$label.result"
  printf '%-21s %5s %12s %8s %10.0f\n' "$label" "$rc" "$execs" "$secs" \
    "$(awk -v e="$execs" -v s="$secs" 'BEGIN{print (s > 0 ? e/s : 0)}')"
  total=$((total + execs))
  [ "$name" != fuzz_rx_invariants ] || rx_total=$((rx_total + execs))
  if [ "$rc" -ne 0 ]; then
    failed=1
    echo "---- $label: finding (exit $rc); last lines of $work/$label.log:"
    tail -n 60 "$work/$label.log"
    ls "$work/artifacts/$label-"* 2>/dev/null | sed 's/^/     reproducer: /'
    echo "     reproduce: $build/tests/fuzz/$name <reproducer>"
  fi
  sed -n 's/^fuzz_rx_invariants: /     /p' "$work/$label.log" | tail -1
done
echo "run-fuzzers.sh: $total executions in total (minimum $min_total), $rx_total through the structure-aware receive harness (minimum $min_rx)"
if [ "$failed" -ne 0 ]; then
  echo "run-fuzzers.sh: FAILED: a harness reported a finding (see above)" >&2
  exit 1
fi
if [ "$total" -lt "$min_total" ]; then
  echo "run-fuzzers.sh: FAILED: only $total executions, fewer than $min_total" >&2
  exit 1
fi
if [ "$rx_total" -lt "$min_rx" ]; then
  echo "run-fuzzers.sh: FAILED: only $rx_total receive-path executions, fewer than $min_rx" >&2
  exit 1
fi
echo "run-fuzzers.sh: clean"
