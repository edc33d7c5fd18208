#!/usr/bin/env bash
# A random flood on the firmware's receive IDs during armed tracking on a real vcan0
# (docs/testing.md, "vcan.random_flood"; docs/protocol.md, "Residual rate of the link check"),
# run inside the QEMU guest, with the bench's link check: the MAC on (auv-fw [authority]
# mac_key, the simulator's [topside] mac_key).
#   1. the clean reference: the same scenario and configs in one process (its setpoints equal the
#      two-process run's, vcan.firmware_e2e);
#   2. auv-fw --lockstep and auv-sim can as two processes; once the vehicle tracks, FLOOD_FRAMES
#      frames of 8 random bytes on FLOOD_IDS in random order, FLOOD_RATE a second (until the run
#      ends or all are sent). The default IDs are those hardened against stray frames (Sync,
#      SyncAuth, the topside's heartbeat); FLOOD_IDS=all floods the firmware's 18 receive IDs
#      (an open finding there: forged sensor values, docs/testing.md);
#   3. the simulator's lock-step run completes with missed_steps 0 (no step lost to the flood);
#      step by step (the simulator's own can_steps.csv, so frames candump dropped under load do
#      not count), every armed setpoint of the attacked run equals the clean run's within
#      FLOOD_TOLERANCE_N and none is armed where the clean one was not, up to the first step whose
#      mode differs; that departure must have a reason auv-fw names: a failsafe with its causes
#      in its log, or a disarm or hold Command counted in its summary. The steps whose status
#      candump did not record are reported apart (candump's drops, not lost steps).
# Each check prints "random_flood: PASS/FAIL <what>"; exit 1 on any FAIL.
# Usage: vcan_random_flood.sh AUV_FW AUV_SIM SCENARIO FW_CONFIG NODE_CONFIG
set -uo pipefail
fw="$1"; sim="$2"; scenario="$3"; fwcfg0="$4"; nodecfg0="$5"
here="$(cd "$(dirname "$0")" && pwd)"
iface="${AUV_E2E_IFACE:-vcan0}"
dur="${FLOOD_DURATION_S:-8}"
frames="${FLOOD_FRAMES:-100000}"
rate="${FLOOD_RATE:-2000}"
tol="${FLOOD_TOLERANCE_N:-25}"
ids="${FLOOD_IDS:-010,012,702}"
[ "$ids" != all ] || ids=010,012,020,200,201,210,220,230,300,301,302,303,304,305,306,307,701,702
work="$(mktemp -d /tmp/auv-random-flood.XXXXXX)"
CHECK_TAG=random_flood
. "$here/../../firmware/vcan_checks.sh"  # pass, fail, value, field, ok, finish
. "$here/lockstep_attack.sh"      # attack_key, key_configs, wait_ready, attack_run
fwcfg="$work/fw_keyed.toml"; nodecfg="$work/node_keyed.toml"
key_configs "$fwcfg0" "$nodecfg0" "$fwcfg" "$nodecfg"

echo "random_flood: work dir $work, interface $iface, ${dur} s, $frames frames on $ids"
"$sim" can "$scenario" --set "sim.duration_s=$dur" --fw-config "$fwcfg" --node-config "$nodecfg" --out "$work/one" \
  >"$work/one.out" 2>&1 || fail "clean one-process run exited $?"

attack_run "$work/two" "$fwcfg" "$nodecfg" kill 20 random "$ids" "$frames" "$rate" 18
mv "$work/two/bus.log" "$work/bus.log"
for f in fw.out fw.err sim.out; do mv "$work/two/$f" "$work/$f"; done
sent="$(grep -c . "$work/bus.log")"
flood_sent="$(awk -v ids=",$ids," 'index(ids, "," substr($3, 1, 3) ",") { n++ } END { print n + 0 }' "$work/bus.log")"
echo "---- auv-fw's summary (refusals and commands)"
grep -E '^(rx_rejected|queue_overflows|command_|sync_rejected|sync_reanchors|sensor_|frames_)' "$work/fw.out"
grep -E ' mode |refused since' "$work/fw.err" | head -20

grep -E '^sync_auth' "$work/fw.out"
[ "$fw_rc" -eq 0 ] && pass "auv-fw ran under the flood and stopped cleanly" || fail "auv-fw exit $fw_rc"
# The lock-step run must survive the flood (a lost Sync or SyncAuth costs a step, not the run).
if [ "$sim_rc" -eq 0 ]; then pass "the simulator's run completed under the flood"; else
  fail "the simulator's run ended with exit $sim_rc under the flood; its last lines:"
  tail -n 8 "$work/sim.out"; fi
missed="$(value missed_steps "$work/sim.out")"
[ "${missed:-x}" = 0 ] && pass "no lock-step step lost to the flood (missed_steps 0)" ||
  fail "lock-step steps lost to the flood: missed_steps '$missed'"
crc="$(value rx_rejected_bad_crc "$work/fw.out")"
ok 'a + 0 >= 1000' "${crc:-0}" && pass "the flood reached auv-fw: bad_crc $crc" ||
  fail "the flood did not reach auv-fw (bad_crc '$crc')"
/usr/bin/python3 "$here/compare_setpoints.py" "$work/one/can_steps.csv" "$work/two/sim/can_steps.csv" \
  "$tol" >"$work/compare.txt"; cmp_rc=$?
cat "$work/compare.txt"
[ "$cmp_rc" -eq 0 ] && pass "no armed setpoint beyond $tol N of the clean run's: $(tail -1 "$work/compare.txt")" ||
  fail "setpoints the clean run would not have made: $(tail -1 "$work/compare.txt")"
missing="$(sed -n 's/.* \([0-9]*\) missing under attack.*/\1/p' "$work/compare.txt")"
[ "${missing:-x}" = 0 ] && pass "every step of the clean run is in the attacked run's can_steps.csv" ||
  fail "steps missing from the attacked run's can_steps.csv: '$missing'"
# What candump recorded (informational: under the flood candump itself may drop frames).
/usr/bin/python3 "$here/compare_setpoints.py" "$work/one/traffic.log" "$work/bus.log" "$tol" \
  >"$work/compare_bus.txt" || true
echo "random_flood: on the candump log: $(tail -1 "$work/compare_bus.txt") (steps candump did not record; the simulator lost ${missed:-?})"
read -r _ div_step clean_mode attacked_mode <<<"$(grep '^mode_divergence' "$work/compare.txt")"
disarms="$(field command_handshake 10 "$work/fw.out")"
holds="$(field command_handshake 12 "$work/fw.out")"
case "${div_step:-none}:${attacked_mode:-}" in
  none:*) pass "the attacked run kept the clean run's mode at every step" ;;
  *:failsafe)
    grep -q 'failsafe (causes' "$work/fw.err" &&
      pass "left $clean_mode at step $div_step by a failsafe auv-fw names: $(grep -m1 'failsafe (causes' "$work/fw.err")" ||
      fail "failsafe at step $div_step without its causes in auv-fw's log" ;;
  *:disarmed)
    ok 'a + 0 >= 1' "$disarms" &&
      pass "left $clean_mode at step $div_step by a disarm Command its summary counts (disarms $disarms)" ||
      fail "disarmed at step $div_step, but the summary counts no disarm" ;;
  *:armed_hold)
    ok 'a + 0 >= 1' "$holds" &&
      pass "left $clean_mode at step $div_step by a hold Command its summary counts (holds $holds)" ||
      fail "holding at step $div_step, but the summary counts no hold" ;;
  *) fail "mode $attacked_mode instead of $clean_mode at step $div_step, reason not named" ;;
esac
echo "random_flood: $sent frames on the bus in the attacked run, $flood_sent of them on the flooded IDs (the genuine ones included)"
rm -rf "$work"
finish
