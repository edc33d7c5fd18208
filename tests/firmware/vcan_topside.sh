#!/usr/bin/env bash
# The bench procedure with auv-topside alone, on a real vcan0 (run by tests/vcan/run-vcan-tests.sh,
# inside the QEMU guest where this host has no CAN). auv-fw and auv-sim run in real time, the
# simulator's scripted topside off (no arm, no start, no topside heartbeat) and the firmware with
# heartbeat.require_topside = true, so only auv-topside's heartbeat lets it arm. A background
# `auv-topside watch --json` keeps the topside heartbeat alive and records what it sees.
# Each check prints "topside: PASS/FAIL <what>"; exit 1 on any FAIL.
# While tracking, the live modes of the other bench tools run too: auv-can-decode --interface
# --csv and auv-plot --interface --png.
# Usage: vcan_topside.sh AUV_FW AUV_SIM AUV_TOPSIDE AUV_CAN_DECODE AUV_PLOT_PY DBC SCENARIO
#                        FW_CONFIG NODE_CONFIG
set -uo pipefail
fw="$1"; sim="$2"; top="$3"; decode="$4"; plot="$5"; dbc="$6"; scenario="$7"; fwcfg="$8"; nodecfg="$9"
iface="${AUV_TOPSIDE_IFACE:-vcan0}"
work="$(mktemp -d /tmp/auv-topside.XXXXXX)"
CHECK_TAG=topside
. "$(dirname "$0")/vcan_checks.sh"  # pass, fail, value, field, ok, finish
# The guest is emulated (TCG) and stalls under host load: generous acknowledgement timeout.
T=("$top" --interface "$iface" --timeout-s 10)
pids=()
cleanup() { for p in "${pids[@]}"; do kill "$p" 2>/dev/null; done; wait 2>/dev/null; }
trap cleanup EXIT
echo "topside: work dir $work, interface $iface"
export MPLCONFIGDIR="$work/matplotlib"  # the guest's root (and so ~/.config) is read-only

# Relaxed fast-sensor, navigation-filter and heartbeat timeouts for the emulated guest (as in
# vcan_e2e.sh);
# the topside heartbeat is required.
sed -e 's/^depth_timeout_ms = .*/depth_timeout_ms = 1000.0/' \
    -e 's/^ahrs_timeout_ms = .*/ahrs_timeout_ms = 1000.0/' \
    -e 's/^fusion_delay_ms = .*/fusion_delay_ms = 500.0/' \
    -e 's/^imu_max_rate_hz = .*/imu_max_rate_hz = 100.0/' \
    -e 's/^imu_timeout_ms = .*/imu_timeout_ms = 500.0/' \
    -e 's/^simulator_timeout_ms = .*/simulator_timeout_ms = 5000.0/' \
    -e 's/^topside_timeout_ms = .*/topside_timeout_ms = 5000.0/' \
    -e 's/^require_topside = .*/require_topside = true/' "$fwcfg" >"$work/fw.toml"
sed -e 's/^arm_at_s = .*/arm_at_s = -1.0/' \
    -e 's/^start_trajectory_at_s = .*/start_trajectory_at_s = -1.0/' \
    -e 's/^topside = .*/topside = false/' "$nodecfg" >"$work/node.toml"
grep -q '^require_topside = true' "$work/fw.toml" && grep -q '^arm_at_s = -1.0' "$work/node.toml" ||
  fail "could not edit the configs"

# Both run far longer than the checks take (about 100 s in the guest, more on a loaded host); the
# exit trap stops them.
"$fw" --config "$work/fw.toml" --can "$iface" --duration-s 400 --log "$work/fw.log" \
  >"$work/fw.out" 2>&1 &
pids+=($!)
"$sim" can "$scenario" --set sim.duration_s=390 --fw-config "$work/fw.toml" \
  --node-config "$work/node.toml" --can "$iface" --realtime --out "$work/sim" >"$work/sim.out" 2>&1 &
pids+=($!)

# 0. Wait until the firmware reports and every sensor has been heard.
ready=0
for _ in $(seq 1 30); do
  if "${T[@]}" --json status --listen-s 1.2 >"$work/status0.json" 2>"$work/status0.err" &&
     grep -q '"mode":"disarmed"' "$work/status0.json" && ! grep -q '"position":null' "$work/status0.json"; then
    ready=1; break
  fi
  sleep 1
done
[ "$ready" -eq 1 ] && pass "status: firmware disarmed, sensors heard" ||
  { fail "status: firmware not ready"; cat "$work/status0.json" "$work/status0.err" "$work/fw.out" "$work/sim.out"; }

# The keep-alive console: heartbeat and a record of the modes, until killed.
"${T[@]}" --json watch --period-s 0.25 >"$work/watch.jsonl" 2>"$work/watch.err" &
watch_pid=$!
pids+=("$watch_pid")
sleep 2

# run NAME EXPECTED_RC ARGS...: auv-topside --json ARGS, its exit status checked.
run() {
  local name="$1" want="$2"; shift 2
  "${T[@]}" --json "$@" >"$work/$name.json" 2>"$work/$name.err"
  local rc=$?
  if [ "$rc" -ne "$want" ]; then
    fail "$name: exit $rc, expected $want"; cat "$work/$name.json" "$work/$name.err"; return 1
  fi
  return 0
}
# 1. Refused: start while disarmed.
if run start_disarmed 1 start; then
  if grep -q 'start refused by auv-fw: refused_wrong_mode' "$work/start_disarmed.err" &&
     grep -q 'mode disarmed' "$work/start_disarmed.err" && grep -q '"ok":false' "$work/start_disarmed.json"; then
    pass "start while disarmed refused: $(cat "$work/start_disarmed.err")"
  else fail "start while disarmed: no clear message"; cat "$work/start_disarmed.err"; fi
fi
# 2. Select a controller while disarmed.
run select 0 select nominal_gsta && grep -q '"controller":"nominal_gsta"' "$work/select.json" &&
  pass "select nominal_gsta: $(cat "$work/select.json")" || fail "select nominal_gsta"
# 3. Arm.
run arm 0 arm && grep -q '"mode":"armed_hold"' "$work/arm.json" &&
  pass "arm: $(cat "$work/arm.json")" || fail "arm"
# 4. Refused: select while armed.
run select_armed 1 select pid && grep -q 'only while disarmed' "$work/select_armed.err" &&
  pass "select while armed refused: $(cat "$work/select_armed.err")" || fail "select while armed"
# 5. Start the trajectory.
run start 0 start && grep -q '"mode":"tracking"' "$work/start.json" &&
  pass "start: $(cat "$work/start.json")" || fail "start"
sleep 2
# 6. One-shot watch while tracking: every snapshot tracking with nominal_gsta, setpoints armed.
if run watch_once 0 watch --count 3 --period-s 0.3 && [ "$(wc -l <"$work/watch_once.json")" -eq 3 ] &&
   [ "$(grep -c '"mode":"tracking","controller":"nominal_gsta"' "$work/watch_once.json")" -eq 3 ] &&
   grep -q '"armed":true' "$work/watch_once.json"; then
  pass "watch --count 3: tracking, nominal_gsta, armed"
else fail "watch --count 3"; cat "$work/watch_once.json"; fi
# Text screen, non-interactive.
if "${T[@]}" watch --once >"$work/screen.txt" 2>&1 && grep -q '^mode        tracking' "$work/screen.txt" &&
   ! grep -q $'\x1b' "$work/screen.txt"; then
  pass "watch --once text screen (no ANSI without a terminal):"; sed 's/^/    /' "$work/screen.txt"
else fail "watch --once text screen"; cat "$work/screen.txt"; fi
# Live export and plot while tracking.
"$decode" --interface "$iface" --csv --count 400 >"$work/live.csv" 2>"$work/live_csv.err"
n_rows=$(grep -c ',ok,' "$work/live.csv" || true)
n_track=$(grep -c ',ControllerStatus,[0-9]*,ok,' "$work/live.csv" || true)
if [ "$(wc -l <"$work/live.csv")" -eq 401 ] && [ "$n_rows" -ge 390 ] && [ "$n_track" -gt 0 ]; then
  pass "auv-can-decode --interface --csv: 400 rows, $n_rows ok, $n_track ControllerStatus"
else fail "auv-can-decode --interface --csv: $n_rows ok rows"; head -n 3 "$work/live.csv"; cat "$work/live_csv.err"; fi
/usr/bin/python3 "$plot" --dbc "$dbc" --interface "$iface" 'ControllerError.*' ControllerStatus.mode \
  --png "$work/live.png" --duration-s 3 >"$work/plot.out" 2>&1; rc=$?
if [ "$rc" -eq 0 ] && [ "$(stat -c %s "$work/live.png" 2>/dev/null || echo 0)" -gt 10000 ] &&
   grep -q 'frames accepted' "$work/plot.out"; then
  pass "auv-plot --interface --png: $(stat -c %s "$work/live.png") bytes; $(cat "$work/plot.out")"
else fail "auv-plot --interface --png (exit $rc)"; cat "$work/plot.out"; fi
# 7. Hold, 8. disarm.
run hold 0 hold && grep -q '"mode":"armed_hold"' "$work/hold.json" &&
  pass "hold: $(cat "$work/hold.json")" || fail "hold"
run disarm 0 disarm && grep -q '"mode":"disarmed"' "$work/disarm.json" &&
  pass "disarm: $(cat "$work/disarm.json")" || fail "disarm"
sleep 1
kill "$watch_pid" 2>/dev/null

# 9. Usage errors exit 2, an absent interface 1.
"$top" select >/dev/null 2>&1; rc=$?
[ "$rc" -eq 2 ] && pass "missing argument exits 2" || fail "missing argument exited $rc"
"$top" --interface nosuch0 status >/dev/null 2>"$work/nosuch.err"; rc=$?
[ "$rc" -eq 1 ] && grep -q nosuch0 "$work/nosuch.err" && pass "absent interface exits 1: $(cat "$work/nosuch.err")" ||
  fail "absent interface exited $rc"

# 10. The modes the firmware reported, from its own log: in order disarmed, armed_hold, tracking,
# armed_hold, disarmed; never failsafe. And the background watch saw tracking.
"$decode" --no-counter-check "$work/fw.log" | sed -n 's/.*ControllerStatus .* mode=[0-9]* (\([a-z_]*\)).*/\1/p' |
  uniq | tr '\n' ' ' | sed 's/ $//' >"$work/modes.txt"
if [ "$(cat "$work/modes.txt")" = "disarmed armed_hold tracking armed_hold disarmed" ]; then
  pass "ControllerStatus modes in the firmware log: $(cat "$work/modes.txt")"
else fail "ControllerStatus modes in the firmware log: '$(cat "$work/modes.txt")'"; fi
n_watch=$(wc -l <"$work/watch.jsonl")
if [ "$n_watch" -gt 10 ] && grep -q '"mode":"tracking"' "$work/watch.jsonl" &&
   ! grep -q '"mode":"failsafe"' "$work/watch.jsonl"; then
  pass "background watch: $n_watch snapshots, tracking seen, no failsafe"
else fail "background watch: $n_watch snapshots"; tail -n 3 "$work/watch.jsonl"; cat "$work/watch.err"; fi

finish
