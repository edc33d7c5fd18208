#!/usr/bin/env bash
# The simulator as a bench plant on a real vcan0 (run by tests/vcan/run-vcan-tests.sh, inside the
# QEMU guest where this host has no CAN): auv-fw and `auv-sim can --realtime --bench` with the
# scripted topside (arm 0.5 s, start 1 s) run past the scenario's own end (here set to 6 s), then
# SIGINT stops the plant and it must still write its summary and can_steps.csv: "stopped: by
# SIGINT", a finite position RMS (never "nan"), one CSV row per 50 ms period it ran, and the
# folder given by --out.
# Each check prints "bench: PASS/FAIL <what>"; exit 1 on any FAIL.
# Usage: vcan_bench.sh AUV_FW AUV_SIM SCENARIO FW_CONFIG NODE_CONFIG
set -uo pipefail
fw="$1"; sim="$2"; scenario="$3"; fwcfg="$4"; nodecfg="$5"
iface="${AUV_BENCH_IFACE:-vcan0}"
run_s="${AUV_BENCH_RUN_S:-15}"
work="$(mktemp -d /tmp/auv-bench.XXXXXX)"
CHECK_TAG=bench
. "$(dirname "$0")/vcan_checks.sh"  # pass, fail, value, field, ok, finish
pids=()
cleanup() { for p in "${pids[@]}"; do kill "$p" 2>/dev/null; done; wait 2>/dev/null; }
trap cleanup EXIT
echo "bench: work dir $work, interface $iface"

# Relaxed timeouts for the emulated guest (as in vcan_e2e.sh).
sed -e 's/^depth_timeout_ms = .*/depth_timeout_ms = 1000.0/' \
    -e 's/^ahrs_timeout_ms = .*/ahrs_timeout_ms = 1000.0/' \
    -e 's/^fusion_delay_ms = .*/fusion_delay_ms = 500.0/' \
    -e 's/^imu_max_rate_hz = .*/imu_max_rate_hz = 100.0/' \
    -e 's/^imu_timeout_ms = .*/imu_timeout_ms = 500.0/' \
    -e 's/^simulator_timeout_ms = .*/simulator_timeout_ms = 5000.0/' "$fwcfg" >"$work/fw.toml"

"$fw" --config "$work/fw.toml" --can "$iface" --duration-s $((run_s + 60)) >"$work/fw.out" 2>&1 &
pids+=($!)
sleep 1
# The scenario's own end is 6 s: --bench must run past it.
"$sim" can "$scenario" --set sim.duration_s=6 --set sim.transient_s=2 --fw-config "$work/fw.toml" --node-config "$nodecfg" \
  --can "$iface" --realtime --bench --out "$work/out" >"$work/sim.out" 2>"$work/sim.err" &
sim_pid=$!
sleep "$run_s"
kill -INT "$sim_pid"
wait "$sim_pid"
rc=$?
[ "$rc" -eq 0 ] && pass "SIGINT: auv-sim exited 0" || { fail "SIGINT: auv-sim exited $rc"; cat "$work/sim.err"; }
grep -q '^stopped: by SIGINT after ' "$work/sim.out" && pass "summary: $(grep '^stopped:' "$work/sim.out")" ||
  { fail "summary: no 'stopped: by SIGINT' line"; cat "$work/sim.out" "$work/sim.err"; }
grep -q '^mode: .*bench (until stopped)' "$work/sim.out" && pass "mode line names the bench" ||
  fail "mode line: $(grep '^mode:' "$work/sim.out")"
rms=$(value position_rms_m "$work/sim.out")
ok 'a ~ /^[0-9]+\.[0-9]+$/' "$rms" && pass "position_rms_m $rms (finite)" ||
  fail "position_rms_m '$rms' is not a number"
grep -qi 'nan m RMS' "$work/sim.out" && fail "the summary prints a nan RMS" || pass "no nan RMS"
ran=$(field stopped 4 "$work/sim.out")
rows=$(($(wc -l <"$work/out/can_steps.csv" 2>/dev/null || echo 1) - 1))
steps=$(value steps "$work/sim.out")
[ -s "$work/out/can_steps.csv" ] && [ "$rows" -eq "${steps:-0}" ] &&
  pass "can_steps.csv: $rows rows, one per step of the summary" ||
  fail "can_steps.csv: $rows rows, summary steps '${steps:-}'"
ok 'a > 7.0' "${ran:-0}" && pass "ran ${ran} s, past the scenario's 6 s" ||
  fail "ran '${ran:-}' s, not past the scenario's 6 s"
[ -s "$work/out/traffic.log" ] && pass "traffic.log in --out" || fail "no traffic.log in --out"
finish
