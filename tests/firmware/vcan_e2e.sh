#!/usr/bin/env bash
# End-to-end firmware tests on a real vcan0 (run by tests/vcan/run-vcan-tests.sh, inside the QEMU
# guest where this host has no CAN). Each check prints "e2e: PASS/FAIL <what>"; exit 1 on any FAIL.
#   1. two processes, lock-step, disturbed spiral: auv-fw --lockstep and auv-sim can --can vcan0;
#      no missed step, position RMS after the transient under E2E_RMS_BOUND_M.
#   2. determinism: the one-process run (virtual bus) gives the same setpoint frames as (1).
#   3. replay: canplayer replays the one-process log into a fresh auv-fw --lockstep, which sends
#      the same setpoint frames again (its config has a fixed nonce seed, so the recorded arm
#      handshake completes again).
#   4. real time: auv-fw and auv-sim can --realtime for E2E_RT_DURATION_S simulated seconds;
#      the firmware reports jitter statistics, its LoopTiming frames reach the bus, and the
#      vehicle tracks.
# Usage: vcan_e2e.sh AUV_FW AUV_SIM SCENARIO FW_CONFIG
set -uo pipefail
fw="$1"; sim="$2"; scenario="$3"; fwcfg="$4"
iface="${AUV_E2E_IFACE:-vcan0}"
dur="${E2E_DURATION_S:-20}"
rt_dur="${E2E_RT_DURATION_S:-22}"
bound="${E2E_RMS_BOUND_M:-0.05}"
work="$(mktemp -d /tmp/auv-fw-e2e.XXXXXX)"
CHECK_TAG=e2e
. "$(dirname "$0")/vcan_checks.sh"  # pass, fail, value, field, ok, finish
setpoints() { grep -E ' 10[0-2]#' "$1" | awk '{print $3}'; }

echo "e2e: work dir $work, interface $iface, ${dur} s lock-step, ${rt_dur} s real time"
# A fixed nonce seed ([authority] nonce_seed): the replay in (3) re-runs the recorded arm handshake
# against a fresh auv-fw, which must draw the same challenge (bench replay only; docs/protocol.md).
sed -e 's/^nonce_seed = .*/nonce_seed = 20261215/' "$fwcfg" >"$work/fw_fixed_seed.toml"
grep -q '^nonce_seed = 20261215' "$work/fw_fixed_seed.toml" || fail "could not fix the nonce seed"
fwcfg="$work/fw_fixed_seed.toml"

# 1. Two processes, lock-step.
"$fw" --config "$fwcfg" --can "$iface" --lockstep --idle-timeout-s 5 --log "$work/fw_lockstep.log" \
  >"$work/fw_lockstep.out" 2>&1 &
fw_pid=$!
sleep 1
"$sim" can "$scenario" --set "sim.duration_s=$dur" --fw-config "$fwcfg" --can "$iface" \
  --out "$work/two" >"$work/sim_two.out" 2>&1
sim_rc=$?
wait "$fw_pid"; fw_rc=$?
cat "$work/sim_two.out"
if [ "$sim_rc" -eq 0 ] && [ "$fw_rc" -eq 0 ]; then pass "two-process lock-step run completed"; else
  fail "two-process lock-step run (sim exit $sim_rc, fw exit $fw_rc)"; cat "$work/fw_lockstep.out"; fi
rms="$(value position_rms_m "$work/sim_two.out")"
if awk -v r="$rms" -v b="$bound" 'BEGIN { exit !(r != "" && r + 0 < b + 0) }'; then
  pass "tracking: position RMS $rms m < $bound m"; else fail "tracking: position RMS '$rms' m, bound $bound m"; fi

# 2. One process, same scenario: the same setpoint frames, byte for byte.
"$sim" can "$scenario" --set "sim.duration_s=$dur" --fw-config "$fwcfg" --out "$work/one" \
  >"$work/sim_one.out" 2>&1 || fail "one-process run exited $?"
setpoints "$work/one/traffic.log" >"$work/sp_one.txt"
setpoints "$work/two/traffic.log" >"$work/sp_two.txt"
n_one=$(wc -l <"$work/sp_one.txt")
if [ "$n_one" -gt 0 ] && cmp -s "$work/sp_one.txt" "$work/sp_two.txt"; then
  pass "determinism: one-process and two-process setpoints identical ($n_one frames)"; else
  fail "determinism: setpoints differ ($n_one vs $(wc -l <"$work/sp_two.txt") frames)"
  diff "$work/sp_one.txt" "$work/sp_two.txt" | head -5; fi

# 3. Replay the one-process log with canplayer into a fresh firmware.
"$fw" --config "$fwcfg" --can "$iface" --lockstep --idle-timeout-s 3 --log "$work/fw_replay.log" \
  >"$work/fw_replay.out" 2>&1 &
fw_pid=$!
sleep 1
# Only the plant's side of the log: the recorded firmware's own frames (0x011, 0x021, 0x100-0x102,
# 0x400-0x406, 0x700) on the bus would be a second firmware, which auv-fw now detects and
# failsafes on (docs/firmware.md, "Fault matrix").
grep -Ev ' (011|021|10[0-2]|40[0-6]|700)#' "$work/one/traffic.log" >"$work/plant_side.log"
canplayer -I "$work/plant_side.log" "$iface=vcan0" || fail "canplayer exited $?"
wait "$fw_pid" || fail "replayed auv-fw exited $?"
# The replayed firmware's own sends: setpoint frames in its log (the recorded ones were stripped
# from the replay above), then its clean stop's three disarmed, zero
# frames (ThrusterSetpoints0..2: byte 1's armed bit clear, thrust bytes zero).
setpoints "$work/fw_replay.log" >"$work/sp_replay_all.txt"
head -n -3 "$work/sp_replay_all.txt" >"$work/sp_replay.txt"
if [ "$n_one" -gt 0 ] && cmp -s "$work/sp_one.txt" "$work/sp_replay.txt"; then
  pass "replay: canplayer into auv-fw gives the same setpoints ($n_one frames)"; else
  fail "replay: setpoints differ ($n_one vs $(wc -l <"$work/sp_replay.txt") frames)"
  diff "$work/sp_one.txt" "$work/sp_replay.txt" | head -5; fi
stop_frames=0
# A file, not process substitution: the vcan guest has no /dev/fd.
tail -n 3 "$work/sp_replay_all.txt" >"$work/sp_stop.txt"
while read -r f; do
  d="${f#*#}"
  if [ $(( 0x${d:2:2} & 0x10 )) -eq 0 ] && [ -z "$(echo "${d:4}" | tr -d 0)" ]; then
    stop_frames=$((stop_frames + 1)); fi
done <"$work/sp_stop.txt"
if [ "$stop_frames" -eq 3 ]; then pass "stop: auv-fw's last setpoint frames are disarmed and zero"; else
  fail "stop: $stop_frames of the last 3 setpoint frames disarmed and zero"; tail -n 3 "$work/sp_replay_all.txt"; fi

# 4. Real time, two processes, each on its own clock. The guest's emulated (TCG) timing stalls
# for up to ~0.2 s when the host is busy, longer than the 100 ms AHRS timeout, so this run relaxes
# the fast sensors' and the heartbeat timeouts, and gives the navigation filter a 500 ms fusion
# horizon and IMU timeout (a stall beyond 200 ms makes it stale); everything else is the default.
sed -e 's/^depth_timeout_ms = .*/depth_timeout_ms = 1000.0/' \
    -e 's/^ahrs_timeout_ms = .*/ahrs_timeout_ms = 1000.0/' \
    -e 's/^fusion_delay_ms = .*/fusion_delay_ms = 500.0/' \
    -e 's/^imu_max_rate_hz = .*/imu_max_rate_hz = 100.0/' \
    -e 's/^imu_timeout_ms = .*/imu_timeout_ms = 500.0/' \
    -e 's/^simulator_timeout_ms = .*/simulator_timeout_ms = 5000.0/' "$fwcfg" >"$work/fw_rt.toml"
"$fw" --config "$work/fw_rt.toml" --can "$iface" --duration-s "$((rt_dur + 3))" >"$work/fw_rt.out" 2>&1 &
fw_pid=$!
sleep 1
"$sim" can "$scenario" --set "sim.duration_s=$rt_dur" --fw-config "$fwcfg" --can "$iface" \
  --realtime --out "$work/rt" >"$work/sim_rt.out" 2>&1
sim_rc=$?
wait "$fw_pid"; fw_rc=$?
cat "$work/sim_rt.out" "$work/fw_rt.out"
[ "$sim_rc" -eq 0 ] && [ "$fw_rc" -eq 0 ] && pass "real-time run completed" ||
  fail "real-time run (sim exit $sim_rc, fw exit $fw_rc)"
jitter="$(value jitter_us "$work/fw_rt.out")"
periods="$(value periods "$work/fw_rt.out")"
[ -n "$jitter" ] && [ "${periods:-0}" -gt 0 ] && pass "real time: jitter reported ($jitter) over $periods periods" ||
  fail "real time: no jitter statistics"
# The statistics reach the wire: LoopTiming (ID 0x404, 1 Hz) frames in the simulator's log, the
# last one's jitter_max (bytes 4..5, little-endian, us) non-zero and at most the final summary's.
n_timing=$(grep -c ' 404#' "$work/rt/traffic.log" || true)
last_timing=$(grep ' 404#' "$work/rt/traffic.log" | tail -n1 | sed 's/.*404#//')
wire_max_us=0
[ -n "$last_timing" ] && wire_max_us=$(printf '%d' "0x$(echo "$last_timing" | cut -c11-12)$(echo "$last_timing" | cut -c9-10)")
summary_max_us=$(echo "$jitter" | sed -n 's/.*max \([0-9.]*\).*/\1/p')
if [ "$n_timing" -ge "$((rt_dur / 2))" ] &&
   awk -v w="$wire_max_us" -v s="$summary_max_us" 'BEGIN { exit !(w > 0 && w <= s + 1) }'; then
  pass "real time: $n_timing LoopTiming frames, jitter max on the wire $wire_max_us us (summary $summary_max_us us)"; else
  fail "real time: LoopTiming frames $n_timing, wire jitter max '$wire_max_us' us, summary '$summary_max_us' us"; fi
rt_rms="$(value position_rms_m "$work/sim_rt.out")"
rt_bound="${E2E_RT_RMS_BOUND_M:-0.5}"
if awk -v r="$rt_rms" -v b="$rt_bound" 'BEGIN { exit !(r != "" && r + 0 < b + 0) }'; then
  pass "real time tracking: position RMS $rt_rms m < $rt_bound m"; else
  fail "real time tracking: position RMS '$rt_rms' m, bound $rt_bound m"; fi

# No false alarm: none of the time or bus-node faults in the clean lock-step, replay and real-time
# runs (docs/firmware.md, "Time base" and "Fault matrix").
for run in fw_lockstep fw_replay fw_rt; do
  tr="$(value time_rules "$work/$run.out")"; bn="$(value bus_nodes "$work/$run.out")"
  irr="$(echo "$tr" | awk '{print $2}')"; tf="$(echo "$tr" | awk '{print $8}')"
  ff="$(echo "$bn" | awk '{print $4}')"; ds="$(echo "$bn" | awk '{print $8}')"
  if [ -n "$tr" ] && [ "$irr$tf$ff$ds" = "0000" ]; then
    pass "$run: no time or bus-node fault (time_rules: $tr; bus_nodes: $bn)"; else
    fail "$run: time_rules '$tr' bus_nodes '$bn'"; fi
done

finish
