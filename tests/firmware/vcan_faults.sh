#!/usr/bin/env bash
# The fault matrix's bus subset on a real vcan0 (run inside the QEMU guest, docs/testing.md):
# auv-fw --lockstep and auv-sim can as two processes, while can-utils attack the bus.
#   1. cangen floods random frames (any 11-bit ID, 8 random bytes) through the whole run and
#      cansend adds frames with a bad CRC on the Sync and Command IDs: the run completes,
#      tracking stays under the bound, the firmware counts the refusals and logs a summary;
#   2. the arm Command captured from the bus is replayed with cansend mid-run: no mode change;
#   3. after the simulator stopped, a Sync with a valid CRC 100 s ahead starts no step;
#   4. when Syncs stop, auv-fw logs its stop and its last setpoint frames are disarmed and zero.
# Each check prints "faults: PASS/FAIL <what>"; exit 1 on any FAIL.
# Usage: vcan_faults.sh AUV_FW AUV_SIM SCENARIO FW_CONFIG
set -uo pipefail
fw="$1"; sim="$2"; scenario="$3"; fwcfg="$4"
iface="${AUV_E2E_IFACE:-vcan0}"
dur="${FAULTS_DURATION_S:-10}"
bound="${FAULTS_RMS_BOUND_M:-0.1}"
work="$(mktemp -d /tmp/auv-faults.XXXXXX)"
CHECK_TAG=faults
. "$(dirname "$0")/vcan_checks.sh"  # pass, fail, value, field, ok, finish

# CRC-8 SAE J1850 over (data ID low, data ID high, bytes 1..7), data ID = 1 << 11 | CAN ID
# (docs/protocol.md): prints the frame ID#DATA with byte 0 set.
frame_with_crc() {  # ID_HEX BYTES1_7_HEX(14 hex digits)
  /usr/bin/python3 - "$1" "$2" <<'PY'
import sys
can_id = int(sys.argv[1], 16); rest = bytes.fromhex(sys.argv[2])
data_id = (1 << 11) | can_id
crc = 0xFF
for b in bytes([data_id & 0xFF, data_id >> 8]) + rest:
    crc ^= b
    for _ in range(8):
        crc = ((crc << 1) ^ 0x1D) & 0xFF if crc & 0x80 else (crc << 1) & 0xFF
print("%03X#%02X%s" % (can_id, crc ^ 0xFF, rest.hex().upper()))
PY
}

echo "faults: work dir $work, interface $iface, ${dur} s lock-step under attack"
candump -L "$iface" >"$work/bus.log" 2>/dev/null &
dump_pid=$!
"$fw" --config "$fwcfg" --can "$iface" --lockstep --idle-timeout-s 4 >"$work/fw.out" 2>"$work/fw.err" &
fw_pid=$!
sleep 1
# 1. The flood: ~2000 random frames per second for the whole run.
cangen "$iface" -g 0.5 -I r -L 8 -D r -n 1000000 >/dev/null 2>&1 &
gen_pid=$!
"$sim" can "$scenario" --set "sim.duration_s=$dur" --fw-config "$fwcfg" --can "$iface" \
  --out "$work/two" >"$work/sim.out" 2>&1 &
sim_pid=$!
sleep 4
for i in 1 2 3 4 5; do
  cansend "$iface" 010#00112233445566$i$i
  cansend "$iface" 020#00112233445566$i$i
done
# 2. Replay the arm command the simulator's topside sent (command 1 in bits 12..15).
arm="$(awk '$3 ~ /^020#/ { d = substr($3, 5); if (substr(d, 3, 1) == "1") { print $3; exit } }' "$work/bus.log")"
if [ -n "$arm" ]; then cansend "$iface" "$arm"; fi
wait "$sim_pid"; sim_rc=$?
kill "$gen_pid" 2>/dev/null; wait "$gen_pid" 2>/dev/null
# 3. A valid Sync 100 s past the run's end (step index 7, sim_time = dur + 100 s in ms), counter 3.
future_ms=$(( (dur + 100) * 1000 ))
sync="$(frame_with_crc 010 "$(printf '%02X' $(( (3) | (7 << 4) )))0000$(printf '%02X%02X%02X%02X' $((future_ms & 255)) $(((future_ms >> 8) & 255)) $(((future_ms >> 16) & 255)) $(((future_ms >> 24) & 255)))")"
cansend "$iface" "$sync"
wait "$fw_pid"; fw_rc=$?
sleep 0.5
kill "$dump_pid" 2>/dev/null; wait "$dump_pid" 2>/dev/null
cat "$work/sim.out" "$work/fw.out" "$work/fw.err"

[ "$sim_rc" -eq 0 ] && [ "$fw_rc" -eq 0 ] && pass "run under attack completed" ||
  fail "run under attack (sim exit $sim_rc, fw exit $fw_rc)"
rms="$(value position_rms_m "$work/sim.out")"
ok 'a != "" && a + 0 < b + 0' "$rms" "$bound" && pass "tracking under the flood: $rms m < $bound m" ||
  fail "tracking under the flood: '$rms' m, bound $bound m"
# auv-fw's kernel filter (SocketCAN CAN_RAW_FILTER, its receive IDs) drops the flood's other IDs
# before they reach it; what reaches it fails the CRC.
crc="$(value rx_rejected_bad_crc "$work/fw.out")"
ok 'a + 0 >= 10' "${crc:-0}" && pass "refusals counted: bad_crc $crc" || fail "refusals: bad_crc '$crc'"
grep -q 'refused since the last report:.*bad_crc' "$work/fw.err" && pass "refusal summary logged" ||
  fail "no refusal summary in auv-fw's log"
# The replayed arm: the vehicle is already armed and tracking; the replay must change nothing
# (commands refused by the link or the mode rules are counted; the run's tracking is checked above).
if [ -n "$arm" ]; then
  mode_changes="$(grep -cE ' mode [a-z_]+ -> ' "$work/fw.err" || true)"
  ok 'a + 0 == 1' "$mode_changes" && pass "replayed arm $arm changed no mode (1 mode change: disarmed -> armed)" ||
    fail "replayed arm $arm: $mode_changes mode changes"
else
  fail "no arm command on the bus to replay"
fi
# The firmware's steps: exactly one per simulator step (its ControllerStatus count), none for the
# stray Sync.
steps="$(value steps "$work/fw.out")"
sim_steps="$(grep -c ' 400#' "$work/two/traffic.log" || true)"
ok 'a + 0 > 0 && a + 0 <= b + 0' "${steps:-0}" "$sim_steps" &&
  pass "no step from stray Syncs: auv-fw ran $steps steps, the simulator saw $sim_steps statuses" ||
  fail "auv-fw ran '$steps' steps, the simulator saw $sim_steps statuses"
# 4. The clean stop.
grep -q 'stop (no Sync within the idle timeout): disarmed zero-thrust setpoints sent' "$work/fw.err" &&
  pass "stop logged" || fail "no stop line in auv-fw's log"
last_sp="$(awk '$3 ~ /^100#/ { d = substr($3, 5) } END { print d }' "$work/bus.log")"
# ThrusterSetpoints0: byte 0 CRC, byte 1 counter (low nibble) and armed (bit 12), bytes 2..7 thrust.
if [ -n "$last_sp" ] && [ "$(( 0x${last_sp:2:2} & 0x10 ))" -eq 0 ] && [ "${last_sp:4}" = "000000000000" ]; then
  pass "last setpoints on the bus disarmed and zero ($last_sp)"; else
  fail "last setpoints on the bus: '$last_sp'"; fi

rm -rf "$work"
finish
