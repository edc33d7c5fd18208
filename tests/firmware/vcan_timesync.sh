#!/usr/bin/env bash
# The vehicle's one time base on a real vcan0 (run by tests/vcan/run-vcan-tests.sh, inside the
# QEMU guest where this host has no CAN). auv-fw runs in real time and is the bus's time master
# (TimeSync every 500 ms); auv-sim can --realtime runs with its own clock 7.3 s off
# (--clock-offset-s) and follows TimeSync; its DVL cannot follow (node config time.free_running,
# its sample_time 3 s off again) and auv-fw stamps it on reception ([time.dvl] stamp = "receive",
# 107.5 ms latency). Checks (each prints "timesync: PASS/FAIL <what>"; exit 1 on any FAIL):
#   1. both processes complete; the simulator synchronized, its offset estimate within 5 ms of
#      the true -7.3 s (in the emulated guest it is about 1 ms short: auv-fw's step compute time
#      there, between its `now` and the send), and it stamped samples in its own clock before;
#   2. auv-fw saw fresh, correctly stamped samples: the followed sensors' samples taken before
#      the simulator synchronized arrived stale (9 s old), the latest ones are fresh; the
#      receive-stamped DVL was never stale on arrival;
#   3. the vehicle armed (after the lock), tracked, and the position RMS is under the bound.
# Usage: vcan_timesync.sh AUV_FW AUV_SIM SCENARIO FW_CONFIG NODE_CONFIG
set -uo pipefail
fw="$1"; sim="$2"; scenario="$3"; fwcfg="$4"; nodecfg="$5"
iface="${AUV_E2E_IFACE:-vcan0}"
dur="${TIMESYNC_DURATION_S:-12}"
offset_s="${TIMESYNC_CLOCK_OFFSET_S:-7.3}"
bound="${TIMESYNC_RMS_BOUND_M:-1.0}"
work="$(mktemp -d /tmp/auv-timesync.XXXXXX)"
CHECK_TAG=timesync
. "$(dirname "$0")/vcan_checks.sh"  # pass, fail, value, field, ok, finish

echo "timesync: work dir $work, interface $iface, ${dur} s real time, simulator clock ${offset_s} s off"

# Real-time timeouts relaxed as in vcan_e2e.sh (the guest's emulated timing stalls for up to
# ~0.2 s); the DVL stamped on reception with the simulated DVL's validity-to-frame latency
# (middle of its 100 ms ping to the frame: 47.5 + 60 ms).
sed -e 's/^depth_timeout_ms = .*/depth_timeout_ms = 1000.0/' \
    -e 's/^ahrs_timeout_ms = .*/ahrs_timeout_ms = 1000.0/' \
    -e 's/^simulator_timeout_ms = .*/simulator_timeout_ms = 5000.0/' \
    -e '/^\[time.dvl\]/,/^receive_latency_ms/{s/^stamp = .*/stamp = "receive"/;s/^receive_latency_ms = .*/receive_latency_ms = 107.5/}' \
    "$fwcfg" >"$work/fw.toml"
grep -A1 '^\[time.dvl\]' "$work/fw.toml" | grep -q 'stamp = "receive"' || fail "fw config: time.dvl not set"
# Arm and start once the simulator has locked (third TimeSync, ~1.5 s): before, its samples are
# 7.3 s off and auv-fw would refuse to arm.
sed -e 's/^free_running = \[\]/free_running = ["dvl"]/' \
    -e 's/^free_running_offset_ms = .*/free_running_offset_ms = 3000.0/' \
    -e 's/^arm_at_s = .*/arm_at_s = 3.0/' \
    -e 's/^start_trajectory_at_s = .*/start_trajectory_at_s = 3.5/' "$nodecfg" >"$work/node.toml"
grep -q '^free_running = \["dvl"\]' "$work/node.toml" || fail "node config: free_running not set"

"$fw" --config "$work/fw.toml" --can "$iface" --duration-s "$((dur + 3))" >"$work/fw.out" 2>&1 &
fw_pid=$!
sleep 1
"$sim" can "$scenario" --set "sim.duration_s=$dur" --set "sim.transient_s=2.0" \
  --fw-config "$work/fw.toml" --node-config "$work/node.toml" --can "$iface" --realtime \
  --clock-offset-s "$offset_s" --out "$work/rt" >"$work/sim.out" 2>&1
sim_rc=$?
wait "$fw_pid"; fw_rc=$?
cat "$work/sim.out" "$work/fw.out"

# 1. Both ran; the simulator followed.
[ "$sim_rc" -eq 0 ] && [ "$fw_rc" -eq 0 ] && pass "real-time run completed" ||
  fail "real-time run (sim exit $sim_rc, fw exit $fw_rc)"
synced="$(value time_sync_synchronized "$work/sim.out")"
err_us="$(field time_sync_error_us 2 "$work/sim.out")"
unsynced="$(value unsynchronized_samples "$work/sim.out")"
if [ "$synced" = "yes" ] && ok "a != \"\" && a < 5000 && a > -5000" "$err_us"; then
  pass "simulator synchronized, offset error $err_us us"; else
  fail "simulator synchronized '$synced', offset error '$err_us' us"; fi
ok "a > 0" "${unsynced:-0}" && pass "simulator stamped $unsynced samples in its own clock before the lock" ||
  fail "no samples before the lock ('$unsynced')"
n_ts=$(grep -c ' 011#' "$work/rt/traffic.log" || true)
ok "a >= 2 * (b - 2)" "$n_ts" "$dur" && pass "$n_ts TimeSync frames on the bus" ||
  fail "only $n_ts TimeSync frames on the bus"

# 2. auv-fw's view: time_<sensor>: stamp S samples N stale_on_arrival K age_ms last L mean M max X
for s in ahrs depth position; do
  line="$(value "time_$s" "$work/fw.out")"
  stale=$(echo "$line" | awk '{print $6}')
  last=$(echo "$line" | awk '{print $9}')
  max=$(echo "$line" | awk '{print $13}')
  if ok "a > 0 && b > 8000" "$stale" "$max" && ok "a >= 0 && a < 500" "$last"; then
    pass "$s: $stale samples from before the lock arrived stale (max age $max ms), latest $last ms old"; else
    fail "$s: '$line'"; fi
done
line="$(value time_dvl "$work/fw.out")"
if [ "$(echo "$line" | awk '{print $2}')" = "receive" ] &&
   ok "a == 0 && b >= 107 && b < 600" "$(echo "$line" | awk '{print $6}')" "$(echo "$line" | awk '{print $13}')"; then
  pass "dvl stamped on reception, never stale: '$line'"; else fail "dvl: '$line'"; fi
n_sent="$(value time_syncs_sent "$work/fw.out")"
ok "a >= b" "${n_sent:-0}" "$n_ts" && pass "auv-fw sent $n_sent TimeSync frames" ||
  fail "auv-fw sent '$n_sent' TimeSync frames, the simulator logged $n_ts"

# 3. The vehicle armed after the lock and tracked.
accepted="$(value commands "$work/fw.out" | awk '{print $2}')"
rms="$(value position_rms_m "$work/sim.out")"
if ok "a >= 2" "${accepted:-0}" && ok "a != \"\" && a + 0 < b + 0" "$rms" "$bound"; then
  pass "armed and tracked: $accepted commands accepted, position RMS $rms m < $bound m"; else
  fail "commands accepted '$accepted', position RMS '$rms' m (bound $bound m)"; fi

finish
