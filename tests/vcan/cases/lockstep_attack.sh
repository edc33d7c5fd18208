# shellcheck shell=bash disable=SC2154,SC2034  # fw, sim, scenario, dur, iface, here set by the sourcing case; fw_rc, sim_rc read by it
# Shared by the guest cases that attack a two-process lock-step run on a real vcan0
# (vcan_command_flood.sh, vcan_random_flood.sh). Source it after tests/firmware/vcan_checks.sh
# (it uses pass/fail) with these set: fw, sim, scenario, dur, iface, here (tests/vcan/cases).
#   attack_key                   the bench's test key (auv-fw [authority] and the node's [topside])
#   key_configs FW NODE OUT_FW OUT_NODE
#                                copies of the two configs with mac_key set to attack_key
#   wait_ready FILE              until the injector wrote "ready" to FILE (at most 120 s)
#   attack_run DIR CFG NODE STOP INJECT_ARGS...
#                                in DIR: candump -L of the bus (bus.log), the injector
#                                can_inject.py IFACE INJECT_ARGS... (out inject.txt, err inject.err;
#                                started first, it waits for armed setpoints on the bus), then
#                                auv-fw --lockstep (fw.out, fw.err) and auv-sim can --out DIR/sim
#                                (sim.out); after both exit, STOP=wait waits for the injector
#                                (a failure is a FAIL), STOP=kill stops it. Sets fw_rc and sim_rc.
attack_key=00112233445566778899aabbccddeeff

key_configs() {
  sed -e "s/^mac_key = \"\"/mac_key = \"$attack_key\"/" "$1" >"$3"
  sed -e "s/^mac_key = \"\"/mac_key = \"$attack_key\"/" "$2" >"$4"
  grep -q "^mac_key = \"$attack_key\"" "$3" && grep -q "^mac_key = \"$attack_key\"" "$4" ||
    fail "could not key the configs"
}

wait_ready() {
  local i=0
  until grep -q ready "$1" 2>/dev/null; do
    i=$((i + 1)); [ "$i" -le 1200 ] || { fail "the injector never got ready: $(cat "$1")"; return; }
    sleep 0.1
  done
}

attack_run() {
  local d="$1" cfg="$2" node="$3" stop="$4"
  shift 4
  mkdir -p "$d"
  stdbuf -oL candump -L "$iface" >"$d/bus.log" 2>/dev/null &
  local dump_pid=$!
  # The injector first: it reads the bus itself (Python takes seconds to start in the guest).
  /usr/bin/python3 "$here/can_inject.py" "$iface" "$@" >"$d/inject.txt" 2>"$d/inject.err" &
  local inject_pid=$!
  wait_ready "$d/inject.err"
  "$fw" --config "$cfg" --can "$iface" --lockstep --idle-timeout-s 4 >"$d/fw.out" 2>"$d/fw.err" &
  local fw_pid=$!
  sleep 1
  "$sim" can "$scenario" --set "sim.duration_s=$dur" --fw-config "$cfg" --node-config "$node" \
    --can "$iface" --out "$d/sim" >"$d/sim.out" 2>&1 &
  local sim_pid=$!
  wait "$sim_pid"; sim_rc=$?
  if [ "$stop" = wait ]; then
    wait "$inject_pid" || fail "the injector failed (exit $?)"
  fi
  wait "$fw_pid"; fw_rc=$?
  if [ "$stop" = kill ]; then
    kill "$inject_pid" 2>/dev/null; wait "$inject_pid" 2>/dev/null
  fi
  sleep 0.3
  kill "$dump_pid" 2>/dev/null; wait "$dump_pid" 2>/dev/null
  return 0
}
