#!/bin/sh
# The target side of the processor-in-the-loop check (tests/pil/pil_check.sh), run by busybox sh
# inside the aarch64 / armhf guest (tests/vcan/guest/run-in-guest.sh --arch). It only runs the
# cross-built binaries on vcan0 and records what they print; every check is made on the host.
#   loop     auv-fw --lockstep and auv-sim can --can vcan0, two processes (the target's binaries)
#   replay   canplayer replays the x86 run's plant side into a fresh auv-fw --lockstep
#   stale    the same with the depth frames removed from FAULT_S on (a stale sensor)
#   hb       the same with the simulator's heartbeat removed from FAULT_S on
# For each case NAME: WORK/NAME.fw.out (stdout and stderr), WORK/NAME.fw.log (auv-fw --log),
# WORK/NAME.rc ("fw_rc other_rc"), and one "pil-guest: NAME took S s" line (guest uptime).
# Usage: pil_guest.sh AUV_FW AUV_SIM SCENARIO FW_CONFIG WORK DURATION_S [CASE...]
fw="$1"; sim="$2"; scenario="$3"; fwcfg="$4"; work="$5"; dur="$6"
shift 6
cases="${*:-loop replay stale hb}"
iface=vcan0

uptime_s() { cut -d' ' -f1 /proc/uptime; }
echo "pil-guest: $(uname -m), kernel $(uname -r), commands start at uptime $(uptime_s) s"

for c in $cases; do
  t0="$(uptime_s)"
  "$fw" --config "$fwcfg" --can "$iface" --lockstep --idle-timeout-s 4 --log "$work/$c.fw.log" \
    >"$work/$c.fw.out" 2>&1 &
  fw_pid=$!
  # Started when it says so: loading a static binary over 9p under TCG takes a while, and a
  # replay begun before auv-fw listens would lose the first sensor samples.
  n=0
  until grep -q 'lock-step on' "$work/$c.fw.out" 2>/dev/null || [ "$n" -ge 600 ]; do
    sleep 0.1; n=$((n + 1))
  done
  case "$c" in
    loop)
      "$sim" can "$scenario" --set "sim.duration_s=$dur" --fw-config "$fwcfg" --can "$iface" \
        --out "$work/loop" >"$work/loop.sim.out" 2>&1
      other_rc=$? ;;
    replay|stale|hb)
      canplayer -I "$work/$c.in.log" "$iface=vcan0"
      other_rc=$? ;;
    *) echo "pil-guest: unknown case '$c'"; other_rc=2 ;;
  esac
  wait "$fw_pid"
  echo "$? $other_rc" >"$work/$c.rc"
  echo "pil-guest: $c took $(awk -v a="$t0" -v b="$(uptime_s)" 'BEGIN { printf "%.1f", b - a }') s"
done
