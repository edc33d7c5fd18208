#!/usr/bin/env bash
# Safe commands first on a real vcan0 (docs/protocol.md, "Threat model and limits"; docs/firmware.md, "Safe commands first"), run
# inside the QEMU guest: auv-fw --lockstep and auv-sim can as two processes; once the vehicle is
# armed and tracking, a burst of 40 valid hold Commands (right CRC, fresh counters) with the
# operator's disarm as the 21st hits the bus. In plain mode and in authenticated mode (the holds
# and the disarm unsealed: the safe direction is honoured regardless) the checks are:
#   - auv-fw processed the disarm: its summary counts one disarm honoured and no command dropped,
#     and its log shows the mode change to disarmed;
#   - at most one armed setpoint frame (the step already in flight) follows the disarm frame on
#     the bus, and every setpoint frame after that is disarmed.
# Each check prints "command_flood: PASS/FAIL <what>"; exit 1 on any FAIL.
# Usage: vcan_command_flood.sh AUV_FW AUV_SIM SCENARIO FW_CONFIG NODE_CONFIG
set -uo pipefail
fw="$1"; sim="$2"; scenario="$3"; fwcfg="$4"; nodecfg="$5"
here="$(cd "$(dirname "$0")" && pwd)"
iface="${AUV_E2E_IFACE:-vcan0}"
dur="${FLOOD_DURATION_S:-6}"
work="$(mktemp -d /tmp/auv-cmd-flood.XXXXXX)"
CHECK_TAG=command_flood
. "$here/../../firmware/vcan_checks.sh"  # pass, fail, value, field, ok, finish
. "$here/lockstep_attack.sh"      # attack_key, key_configs, wait_ready, attack_run

run_case() {  # NAME FW_CONFIG NODE_CONFIG
  local name="$1" cfg="$2" node="$3" d="$work/$1"
  # Once tracking (20 armed setpoint frames, 1 s), the burst.
  attack_run "$d" "$cfg" "$node" wait 20 burst-hold-disarm 40 21
  echo "---- $name: auv-fw summary (command lines)"; grep -E '^command_|queue_overflows' "$d/fw.out"
  [ "$fw_rc" -eq 0 ] && pass "$name: auv-fw ran and stopped cleanly" || fail "$name: auv-fw exit $fw_rc (sim exit $sim_rc)"
  local disarm; disarm="$(sed -n 21p "$d/inject.txt")"
  [ "$(field command_handshake 10 "$d/fw.out")" = 1 ] && pass "$name: the disarm was honoured (disarms 1)" ||
    fail "$name: disarms honoured '$(field command_handshake 10 "$d/fw.out")', expected 1"
  [ "$(field command_queue 8 "$d/fw.out")" = 0 ] && pass "$name: no command dropped" ||
    fail "$name: commands dropped '$(field command_queue 8 "$d/fw.out")'"
  grep -q 'mode armed -> disarmed' "$d/fw.err" && pass "$name: mode change to disarmed logged" ||
    fail "$name: no 'armed -> disarmed' line in auv-fw's log"
  # Armed ThrusterSetpoints0 frames after the burst's disarm frame on the bus.
  local after
  after="$(awk -v dis="$disarm" '$3 == dis { seen = 1; next }
    seen && $3 ~ /^100#/ && index("13579BDF", substr($3, 7, 1)) { armed++ }
    END { if (!seen) print "none"; else print armed + 0 }' "$d/bus.log")"
  ok 'a != "none" && a + 0 <= 1' "$after" && pass "$name: $after armed setpoint frame(s) after the disarm frame" ||
    fail "$name: '$after' armed setpoint frames after the disarm frame $disarm"
}

echo "command_flood: work dir $work, interface $iface, ${dur} s lock-step runs"
run_case plain "$fwcfg" "$nodecfg"
key_configs "$fwcfg" "$nodecfg" "$work/fw_keyed.toml" "$work/node_keyed.toml"
run_case keyed "$work/fw_keyed.toml" "$work/node_keyed.toml"
rm -rf "$work"
finish
