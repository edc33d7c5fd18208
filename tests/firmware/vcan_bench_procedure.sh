#!/usr/bin/env bash
# docs/deploy.md, "Operating the bench, step by step", re-run as written on a real vcan0 (run by
# tests/vcan/run-vcan-tests.sh inside the QEMU guest: vcan.bench_procedure). Each numbered block
# below is the step of the same number in the procedure; every auv-topside command must succeed
# the first time (exit 0, "resent":false, the firmware's CommandReply `accepted`) and the
# firmware must refuse no frame in the whole session (ControllerFaults.rx_reject_count 0 in
# every status, auv-fw's summary rx_rejected_* 0, both before and after its restart).
# Each check prints "bench: PASS/FAIL <what>"; exit 1 on any FAIL.
# Usage: vcan_bench_procedure.sh AUV_FW AUV_SIM AUV_TOPSIDE AUV_CAN_DECODE AUV_PLOT_PY DBC
#                                SCENARIO FW_CONFIG NODE_CONFIG
# AUV_BENCH_FLOAT_S (default 0): the plant floats disarmed this long before step 3's arm (a
# measured run of the ten-minute float: AUV_BENCH_FLOAT_S=600, docs/deploy.md).
set -uo pipefail
fw="$1"; sim="$2"; top="$3"; decode="$4"; plot="$5"; dbc="$6"; scenario="$7"; fwcfg="$8"; nodecfg="$9"
iface="${AUV_TOPSIDE_IFACE:-vcan0}"
float_s="${AUV_BENCH_FLOAT_S:-0}"
work="$(mktemp -d /tmp/auv-bench.XXXXXX)"
CHECK_TAG=bench
. "$(dirname "$0")/vcan_checks.sh"  # pass, fail, value, field, ok, finish
# The guest is emulated (TCG) and stalls under host load: a generous reply timeout.
T=("$top" --interface "$iface" --timeout-s 10)
pids=()
fw_pid=""
cleanup() { for p in "${pids[@]}" $fw_pid; do kill "$p" 2>/dev/null; done; wait 2>/dev/null; }
trap cleanup EXIT
echo "bench: work dir $work, interface $iface"
export MPLCONFIGDIR="$work/matplotlib"  # the guest's root (and so ~/.config) is read-only

# The procedure's configs: the simulator's scripted topside off (deploy.md, "Operating the
# bench"), the firmware with heartbeat.require_topside = true. Relaxed sensor, filter and
# heartbeat timeouts for the emulated guest only (as in vcan_topside.sh).
sed -e 's/^depth_timeout_ms = .*/depth_timeout_ms = 1000.0/' \
    -e 's/^ahrs_timeout_ms = .*/ahrs_timeout_ms = 1000.0/' \
    -e 's/^fusion_delay_ms = .*/fusion_delay_ms = 500.0/' \
    -e 's/^imu_max_rate_hz = .*/imu_max_rate_hz = 100.0/' \
    -e 's/^imu_timeout_ms = .*/imu_timeout_ms = 500.0/' \
    -e 's/^simulator_timeout_ms = .*/simulator_timeout_ms = 5000.0/' \
    -e 's/^topside_timeout_ms = .*/topside_timeout_ms = 5000.0/' \
    -e 's/^require_topside = .*/require_topside = true/' \
    -e 's/^kind = "gsta_tde" .*/kind = "nominal_gsta"/' "$fwcfg" >"$work/fw.toml"
sed -e 's/^arm_at_s = .*/arm_at_s = -1.0/' \
    -e 's/^start_trajectory_at_s = .*/start_trajectory_at_s = -1.0/' \
    -e 's/^topside = .*/topside = false/' "$nodecfg" >"$work/bench_node.toml"
grep -q '^require_topside = true' "$work/fw.toml" && grep -q '^arm_at_s = -1.0' "$work/bench_node.toml" ||
  fail "could not edit the configs"
# This bench's configured controller is nominal_gsta, so the procedure's `select gsta_tde`
# changes it and the restart visibly loses the selection.
default_controller=nominal_gsta
grep -q '^kind = "nominal_gsta"' "$work/fw.toml" || fail "could not set the configured controller"

# rejects FILE: the firmware's rx_reject_count in every status object of FILE (one per line).
rejects() { sed -n 's/.*"rx_reject_count":\([0-9]*\).*/\1/p' "$1" | sort -u | tr '\n' ' '; }
# step NAME ARGS...: one auv-topside --json command that must succeed first time.
step() {
  local name="$1"; shift
  "${T[@]}" --json "$@" >"$work/$name.json" 2>"$work/$name.err"
  local rc=$?
  if [ "$rc" -eq 0 ] && grep -q '"ok":true' "$work/$name.json" &&
     grep -q '"resent":false' "$work/$name.json" && grep -q '"outcome":"accepted"' "$work/$name.json"; then
    pass "$name: $(cat "$work/$name.json")"; return 0
  fi
  fail "$name: exit $rc, not accepted first time"; cat "$work/$name.json" "$work/$name.err"; return 1
}
start_fw() {
  "$fw" --config "$work/fw.toml" --can "$iface" --duration-s $((600 + float_s)) --log "$work/$1.log" \
    >"$work/$1.out" 2>&1 &
  fw_pid=$!
}

# 1. Start the firmware and the simulator as a bench plant (--bench: until it is stopped).
start_fw fw1
"$sim" can "$scenario" --fw-config "$work/fw.toml" --node-config "$work/bench_node.toml" \
  --can "$iface" --realtime --bench --out "$work/sim" >"$work/sim.out" 2>&1 &
sim_pid=$!
pids+=("$sim_pid")

# 2. The console kept open: `auv-topside -i vcan0 watch` (here --json, recorded). Check: mode
# disarmed, every node operational/ok and not stale, every sensor ok and not stale, no rejects.
ready=0
for _ in $(seq 1 40); do
  if "${T[@]}" --json status --listen-s 1.5 >"$work/status0.json" 2>"$work/status0.err" &&
     grep -q '"mode":"disarmed"' "$work/status0.json" && ! grep -q '"position":null' "$work/status0.json" &&
     grep -q '"simulator":{"state":"operational","health":"ok"' "$work/status0.json"; then
    ready=1; break
  fi
  sleep 1
done
[ "$ready" -eq 1 ] && pass "status: firmware and simulator up, disarmed, every sensor heard" ||
  { fail "status: not ready"; cat "$work/status0.json" "$work/status0.err" "$work/fw1.out" "$work/sim.out"; }
"${T[@]}" --json watch --period-s 0.5 >"$work/watch.jsonl" 2>"$work/watch.err" &
watch_pid=$!
pids+=("$watch_pid")
sleep 3
"${T[@]}" --json status --listen-s 1.5 >"$work/status1.json" 2>&1
if grep -q '"mode":"disarmed"' "$work/status1.json" && ! grep -q '"stale":true' "$work/status1.json" &&
   grep -q '"firmware":{"state":"operational","health":"ok"' "$work/status1.json" &&
   grep -q '"topside":{"state":"operational","health":"ok"' "$work/status1.json" &&
   ! grep -q '"valid":false' "$work/status1.json" && [ "$(rejects "$work/status1.json")" = "0 " ] &&
   grep -q '"active_causes":\[\],"latched_causes":"none"' "$work/status1.json"; then
  pass "watch check: disarmed, nodes operational/ok, sensors ok, none stale, no active failsafe cause, rx_reject 0"
else fail "watch check"; cat "$work/status1.json"; fi

# The plant as long as wanted: after a long disarmed float the vehicle is still at the surface,
# every sensor valid and fresh, no failsafe cause active, so step 3 arms it.
if [ "$float_s" -gt 0 ]; then
  sleep "$float_s"
  "${T[@]}" --json status --listen-s 1.5 >"$work/status_float.json" 2>&1
  if grep -q '"mode":"disarmed"' "$work/status_float.json" && ! grep -q '"stale":true' "$work/status_float.json" &&
     ! grep -q '"valid":false' "$work/status_float.json" &&
     grep -q '"active_causes":\[\]' "$work/status_float.json"; then
    pass "after ${float_s} s disarmed: every sensor valid and fresh, no active failsafe cause"
  else fail "after ${float_s} s disarmed"; cat "$work/status_float.json"; fi
fi

# 3. select gsta_tde (disarmed), arm, start, hold, disarm; and a refused command says why.
"${T[@]}" --json start >"$work/start_disarmed.json" 2>"$work/start_disarmed.err"; rc=$?
if [ "$rc" -eq 1 ] && grep -q 'start refused by auv-fw: refused_wrong_mode' "$work/start_disarmed.err" &&
   grep -q 'mode disarmed' "$work/start_disarmed.err"; then
  pass "start while disarmed refused: $(cat "$work/start_disarmed.err")"
else fail "start while disarmed (exit $rc)"; cat "$work/start_disarmed.json" "$work/start_disarmed.err"; fi
step select select gsta_tde && grep -q '"controller":"gsta_tde"' "$work/select.json" ||
  fail "select: controller not gsta_tde"
step arm arm && grep -q '"mode":"armed_hold"' "$work/arm.json" || fail "arm: mode not armed_hold"
step start start && grep -q '"mode":"tracking"' "$work/start.json" || fail "start: mode not tracking"
sleep 2
if "${T[@]}" --json watch --count 3 --period-s 0.3 >"$work/watch3.json" 2>&1 &&
   [ "$(grep -c '"mode":"tracking","controller":"gsta_tde"' "$work/watch3.json")" -eq 3 ] &&
   grep -q '"armed":true' "$work/watch3.json" && [ "$(rejects "$work/watch3.json")" = "0 " ]; then
  pass "watch while tracking: gsta_tde, armed, rx_reject 0"
else fail "watch while tracking"; cat "$work/watch3.json"; fi

# 4. The loop as a plot (no display: --png over --duration-s).
/usr/bin/python3 "$plot" --dbc "$dbc" --interface "$iface" 'ControllerError.*' 'ThrusterSetpoints0.*' \
  --png "$work/live.png" --duration-s 3 >"$work/plot_live.out" 2>&1; rc=$?
[ "$rc" -eq 0 ] && [ "$(stat -c %s "$work/live.png" 2>/dev/null || echo 0)" -gt 10000 ] &&
  pass "auv-plot --interface --png: $(cat "$work/plot_live.out")" || { fail "auv-plot live (exit $rc)"; cat "$work/plot_live.out"; }

step hold hold && grep -q '"mode":"armed_hold"' "$work/hold.json" || fail "hold: mode not armed_hold"
step disarm disarm && grep -q '"mode":"disarmed"' "$work/disarm.json" || fail "disarm: mode not disarmed"

# Restart of the firmware (deploy.md check 5): it comes back disarmed with its configured
# controller; the open watch console says the selection is lost; select works first time.
kill -TERM "$fw_pid"; wait "$fw_pid" 2>/dev/null; fw_pid=""
sleep 1
start_fw fw2
back=0
for _ in $(seq 1 30); do
  if "${T[@]}" --json status --listen-s 1.5 >"$work/status2.json" 2>/dev/null &&
     grep -q '"mode":"disarmed"' "$work/status2.json"; then back=1; break; fi
  sleep 1
done
if [ "$back" -eq 1 ] && grep -q "\"controller\":\"$default_controller\"" "$work/status2.json"; then
  pass "after the restart: disarmed, controller $default_controller (the configured one)"
else fail "after the restart"; cat "$work/status2.json"; fi
sleep 2
if grep -q '"firmware_restarts":1' "$work/watch.jsonl" &&
   grep -q 'the selection gsta_tde made before is lost: select it again' "$work/watch.jsonl"; then
  pass "watch noticed the restart: $(grep -o '"notice":"[^"]*"' "$work/watch.jsonl" | tail -n1)"
else fail "watch did not notice the restart"; tail -n 2 "$work/watch.jsonl"; fi
step select_again select gsta_tde || true
sleep 1
"${T[@]}" --json status --listen-s 1.5 >"$work/status3.json" 2>&1
[ "$(rejects "$work/status3.json")" = "0 " ] && pass "after the restart: rx_reject 0" ||
  { fail "after the restart: rx_reject $(rejects "$work/status3.json")"; cat "$work/status3.json"; }
# Step 1's end: Ctrl-C (SIGINT) stops the bench plant, which writes its summary, scored from the
# trajectory the firmware started, and its can_steps.csv.
kill -INT "$sim_pid"; wait "$sim_pid" 2>/dev/null
rms="$(sed -n 's/^position_rms_m: \([0-9.]*\)$/\1/p' "$work/sim.out")"
if [ -n "$rms" ] && [ "$(wc -l <"$work/sim/can_steps.csv" 2>/dev/null || echo 0)" -gt 100 ]; then
  pass "bench plant stopped by SIGINT: position_rms_m $rms, $(wc -l <"$work/sim/can_steps.csv") rows in can_steps.csv"
else fail "bench plant summary after SIGINT: position_rms_m '$rms'"; tail -n 30 "$work/sim.out"; fi

# With the plant gone the disarmed firmware's failsafe triggers are active, not latched: the
# status lists them with their ages (simulator_heartbeat after its 5 s timeout, sensor sooner).
sleep 8
"${T[@]}" --json status --listen-s 1.5 >"$work/status4.json" 2>&1
causes="$(grep -o '"active_causes":\[[^]]*\],"latched_causes":"[a-z_,]*"' "$work/status4.json")"
age="$(echo "$causes" | sed -n 's/.*{"cause":"simulator_heartbeat","age_s":\([0-9.e+]*\)}.*/\1/p')"
if echo "$causes" | grep -q '"latched_causes":"none"' && echo "$causes" | grep -q '"cause":"sensor"' &&
   [ -n "$age" ] && awk -v a="$age" 'BEGIN { exit !(a > 0 && a < 60) }'; then
  pass "plant stopped: status lists $causes"
else fail "plant stopped: active causes '$causes'"; cat "$work/status4.json"; fi
kill "$watch_pid" 2>/dev/null
sleep 1
kill -TERM "$fw_pid"; wait "$fw_pid" 2>/dev/null; fw_pid=""

# No rejects anywhere: every status the watch console recorded, and both auv-fw summaries.
[ "$(rejects "$work/watch.jsonl")" = "0 " ] && pass "watch: rx_reject 0 in every snapshot" ||
  fail "watch: rx_reject values $(rejects "$work/watch.jsonl")"
for run in fw1 fw2; do
  bad="$(grep -E '^rx_rejected_[a-z_]+: [1-9]' "$work/$run.out" | tr '\n' ' ')"
  if grep -q '^rx_rejected_' "$work/$run.out" && [ -z "$bad" ]; then
    pass "$run summary: every rx_rejected_* 0"
  else
    fail "$run summary: $bad"
    # Which frames: the decode of the firmware's log, refused frames with the lines around them.
    "$decode" --max-counter-delta 8 "$work/$run.log" | grep -n -B4 -A2 REJECTED | head -n 60
    grep -n 'refused since' "$work/$run.out" | head -n 5
  fi
done

# Mode changes are log lines (auv-fw's stderr): armed, tracking, hold, disarmed.
for line in 'mode disarmed -> armed' 'tracking: the trajectory started' 'hold: holding the pose' 'mode armed -> disarmed'; do
  grep -q "$line" "$work/fw1.out" && pass "auv-fw logged: $(grep -m1 "$line" "$work/fw1.out")" ||
    fail "auv-fw did not log '$line'"
done

# 5. After the run, from the firmware's log: the frames and the signals as CSV, a plot.
"$decode" --csv "$work/fw1.log" >"$work/frames.csv" 2>"$work/frames.err" &&
  "$decode" --signals "$work/fw1.log" >"$work/signals.csv" 2>>"$work/frames.err" &&
  [ "$(wc -l <"$work/signals.csv")" -gt 100 ] &&
  pass "auv-can-decode --csv / --signals: $(wc -l <"$work/frames.csv") frames, $(wc -l <"$work/signals.csv") signal rows" ||
  { fail "auv-can-decode of the firmware log"; cat "$work/frames.err"; }
/usr/bin/python3 "$plot" --dbc "$dbc" "$work/fw1.log" 'ControllerError.*' 'ControllerStatus.mode' \
  --png "$work/run.png" >"$work/plot_log.out" 2>&1 && [ -s "$work/run.png" ] &&
  pass "auv-plot of the log: $(cat "$work/plot_log.out")" || { fail "auv-plot of the log"; cat "$work/plot_log.out"; }
# The firmware's log by its .log name with python-can's LogReader, in time order.
if /usr/bin/python3 - "$work/fw1.log" >"$work/pycan.out" 2>&1 <<'PY'
import sys
import can
ts = [m.timestamp for m in can.LogReader(sys.argv[1])]
back = [b - a for a, b in zip(ts, ts[1:]) if b < a]
print(f"{len(ts)} frames, {len(back)} steps back in time"
      + (f", largest {-min(back) * 1e3:.1f} ms" if back else ""))
sys.exit(1 if len(ts) < 1000 or back else 0)
PY
then pass "python-can LogReader reads fw1.log in time order: $(cat "$work/pycan.out")"
else fail "python-can LogReader on fw1.log: $(cat "$work/pycan.out")"; fi
grep -q '^log_frames: .* out_of_order 0$' "$work/fw1.out" && pass "auv-fw: $(grep '^log_frames:' "$work/fw1.out")" ||
  fail "auv-fw log order: $(grep '^log_frames:' "$work/fw1.out")"
# The modes the firmware reported, in order, never failsafe.
"$decode" --no-counter-check "$work/fw1.log" | sed -n 's/.*ControllerStatus .* mode=[0-9]* (\([a-z_]*\)).*/\1/p' |
  uniq | tr '\n' ' ' | sed 's/ $//' >"$work/modes.txt"
[ "$(cat "$work/modes.txt")" = "disarmed armed_hold tracking armed_hold disarmed" ] &&
  pass "modes in the firmware log: $(cat "$work/modes.txt")" || fail "modes in the firmware log: '$(cat "$work/modes.txt")'"

finish
