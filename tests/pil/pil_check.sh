#!/usr/bin/env bash
# Processor in the loop (docs/deploy.md, "Processor in the loop"): the cross-built auv-fw and
# auv-sim of a target architecture run their CAN path on vcan0 in an emulated guest of that
# architecture (tests/vcan/guest/run-in-guest.sh --arch, QEMU TCG), and what the target's auv-fw
# sends is compared frame for frame with the host (x86-64) build's one-process run of the same
# scenario. Checks, each printed as "pil: PASS|FAIL <what>" (exit 1 on any FAIL):
#   1. closed loop: the target's auv-fw --lockstep and auv-sim can on vcan0, two processes: the
#      run completes, every frame auv-fw computes (setpoints, status, sigma, error, faults, lag;
#      computed() below) is the x86 run's,
#      byte for byte (on a difference: how many, the first, and the largest thrust difference),
#      and the plant's truth (can_steps.csv) is the x86 run's within PIL_TRUTH_TOL;
#   2. replay: canplayer replays the x86 run's plant side into the target's auv-fw, which sends
#      the x86 run's setpoints again, byte for byte (its firmware on the x86 firmware's inputs);
#   3. stale sensor: the same replay without the depth frames from FAULT_S on puts the target's
#      auv-fw in the failsafe with cause "sensor depth" (log line and ControllerStatus mode);
#   4. lost heartbeat: without the simulator's heartbeat from FAULT_S on: failsafe with cause
#      "simulator_heartbeat".
# The wall times of the x86 run, the guest (boot and each case) are printed. TCG timing is
# emulated: these are functions, never real-time figures.
# Usage: pil_check.sh ARCH HOST_AUV_SIM TARGET_AUV_FW TARGET_AUV_SIM SCENARIO FW_CONFIG
#   ARCH aarch64 or armhf. PIL_DURATION_S (default 40, the quick start's whole scenario),
#   PIL_FAULT_S (default 10), PIL_CASES (default "loop replay stale hb") set the run;
#   PIL_TRUTH_TOL (default 1e-7) bounds the plant's truth difference in check 1.
set -uo pipefail
arch="$1"; host_sim="$2"; fw="$3"; sim="$4"; scenario="$5"; fwcfg_in="$6"
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
repo="$(cd "$here/../.." && pwd)"
dur="${PIL_DURATION_S:-40}"
fault_s="${PIL_FAULT_S:-10}"
truth_tol="${PIL_TRUTH_TOL:-1e-7}"
cases="${PIL_CASES:-loop replay stale hb}"
CHECK_TAG=pil
. "$repo/tests/firmware/vcan_checks.sh"  # pass, fail, value, field, ok, finish
now() { date +%s.%N; }
since() { awk -v a="$1" -v b="$(now)" 'BEGIN { printf "%.1f", b - a }'; }
# The frames auv-fw computes, in its send order: ThrusterSetpoints0..2 (0x100-0x102),
# ControllerSigma, ControllerError, ControllerFaults, ThrusterLag, FailsafeStatus (0x401-0x403,
# 0x405, 0x406) whole, and ControllerStatus (0x400) without its CRC byte and its measured
# loop_time (bytes 6..7). The other
# firmware frames carry measured times (LoopTiming, the heartbeat's), not computed values.
computed() {
  awk '$3 ~ /^(10[0-2]|40[1-356])#/ { print $3 }
       $3 ~ /^400#/ { print "400#.." substr($3, 7, 10) }' "$1"
}

for f in "$host_sim" "$fw" "$sim"; do
  [ -x "$f" ] || { echo "pil: FAIL $f is not an executable (the host build: cmake --workflow --preset default;" \
                        "the target's: cmake --build --preset $arch)"; exit 1; }
done
work="$(mktemp -d /tmp/auv-pil.XXXXXX)"
echo "pil: $arch, work dir $work, ${dur} s of $(basename "$scenario") in lock-step, faults from t = ${fault_s} s"

# A fixed nonce seed ([authority] nonce_seed): the replays re-run the recorded arm handshake
# against a fresh auv-fw, which must draw the same challenge (as tests/firmware/vcan_e2e.sh).
sed -e 's/^nonce_seed = .*/nonce_seed = 20261215/' "$fwcfg_in" >"$work/fw.toml"
grep -q '^nonce_seed = 20261215' "$work/fw.toml" || fail "could not fix the nonce seed"

# The x86 reference: the host build's one-process run (the identity tests show it equals the
# two-process run on vcan0 and a replay).
t0="$(now)"
"$host_sim" can "$scenario" --set "sim.duration_s=$dur" --fw-config "$work/fw.toml" --out "$work/x86" \
  >"$work/x86.out" 2>&1 || fail "x86 one-process run exited $?"
echo "pil: x86 one-process run took $(since "$t0") s (wall)"
computed "$work/x86/traffic.log" >"$work/fw_x86.txt"
n_x86=$(wc -l <"$work/fw_x86.txt")
# The plant's side of the x86 log (without the firmware's own frames: 0x011, 0x021, 0x100-0x102,
# 0x400-0x406, 0x700), and the two faulty copies.
grep -Ev ' (011|021|10[0-2]|40[0-6]|700)#' "$work/x86/traffic.log" >"$work/replay.in.log"
drop_after() {  # ID_REGEX: the plant side without that ID's frames from fault_s on, to fault_s + 5 s
  awk -v t="$fault_s" -v re="$1" '{ ts = substr($1, 2, length($1) - 2) + 0 }
    ts < t + 5 && !(ts >= t + 0 && $3 ~ ("^(" re ")#")) { print }' "$work/replay.in.log"
}
drop_after 210 >"$work/stale.in.log"
drop_after 701 >"$work/hb.in.log"

t0="$(now)"
AUV_VCAN_GUEST_CACHE="${AUV_VCAN_GUEST_CACHE:-/var/cache/auv-vcan-guest}" \
  "$repo/tests/vcan/guest/run-in-guest.sh" --arch "$arch" -- \
  /bin/sh "$here/pil_guest.sh" "$fw" "$sim" "$scenario" "$work/fw.toml" "$work" "$dur" $cases |
  tee "$work/guest.out"
guest_rc=${PIPESTATUS[0]}
echo "pil: guest ran $(since "$t0") s (wall, boot included); guest exit $guest_rc"
[ "$guest_rc" -eq 0 ] || fail "the $arch guest exited $guest_rc"
boot="$(sed -n 's/.*commands start at uptime \([0-9.]*\) s/\1/p' "$work/guest.out")"
[ -n "$boot" ] && echo "pil: guest kernel up and vcan0 ready at uptime $boot s"

rc_ok() { [ "$(cat "$work/$1.rc" 2>/dev/null)" = "0 0" ]; }
# The target's computed frames against the x86 run's: identical, or where and how they differ.
compare() {  # WHAT TARGET_LOG PREFIX_OK(1: the target may send more after them: its clean stop)
  local what="$1" n
  computed "$2" >"$work/fw_$what.txt"
  n=$(wc -l <"$work/fw_$what.txt")
  if [ "$3" -eq 1 ]; then
    head -n "$n_x86" "$work/fw_$what.txt" >"$work/fw_$what.head"
    mv "$work/fw_$what.head" "$work/fw_$what.txt"
  fi
  if [ "$n_x86" -gt 0 ] && cmp -s "$work/fw_x86.txt" "$work/fw_$what.txt"; then
    pass "$what: the $arch auv-fw's frames are the x86 run's, byte for byte ($n_x86 frames:" \
         "$(grep -c '^10' "$work/fw_x86.txt") setpoints, $(grep -c '^40' "$work/fw_x86.txt") status, sigma, error, faults and lag frames)"
  else
    fail "$what: $arch frames differ from x86 ($n vs $n_x86 frames, $(diff "$work/fw_x86.txt" "$work/fw_$what.txt" | grep -c '^>') lines differ)"
    /usr/bin/python3 "$repo/tests/vcan/cases/compare_setpoints.py" "$work/x86/traffic.log" "$2" 0 | tail -n 3
    diff "$work/fw_x86.txt" "$work/fw_$what.txt" | head -n 6
  fi
}

for c in $cases; do
  case "$c" in
    loop)
      rc_ok loop && pass "closed loop on vcan0 ($arch auv-fw and auv-sim) completed" ||
        { fail "closed loop (exit codes fw sim: $(cat "$work/loop.rc" 2>/dev/null))"; tail -n 20 "$work/loop.sim.out" "$work/loop.fw.out"; }
      echo "pil: position_rms_m x86 $(value position_rms_m "$work/x86.out"), $arch $(value position_rms_m "$work/loop.sim.out")"
      compare loop "$work/loop/traffic.log" 0
      # The plant's truth (can_steps.csv: time, pose, the setpoints it applied, the firmware's
      # mode, body velocities; not the reference columns, which a two-process run anchors
      # differently), against the x86 run's, to a tolerance (docs/deploy.md, "Processor in the
      # loop": without contraction the two differ in the CSV's last digit, 1e-9, late in the run;
      # with GCC's default FMA contraction on the target by 1e-6 m).
      if truth="$(/usr/bin/python3 - "$work/x86/can_steps.csv" "$work/loop/can_steps.csv" "$truth_tol" <<'PY'
import sys
a = [l.rstrip("\n").split(",") for l in open(sys.argv[1])][1:]
b = [l.rstrip("\n").split(",") for l in open(sys.argv[2])][1:]
tol = float(sys.argv[3])
cols = list(range(0, 5)) + list(range(13, 26))
first, worst, n = None, (0.0, "-", 0), 0
for ra, rb in zip(a, b):
    for c in cols:
        if ra[c] != rb[c]:
            n += 1
            first = first or ra[0]
            try:
                d = abs(float(ra[c]) - float(rb[c]))
            except ValueError:
                d = float("inf")
            if d > worst[0]:
                worst = (d, ra[0], c + 1)
print(f"{len(b)} of {len(a)} steps, {n} values differ (first at t = {first or '-'} s),"
      f" largest difference {worst[0]:.3g} at t = {worst[1]} s (column {worst[2]}), tolerance {tol:g}")
sys.exit(0 if len(a) == len(b) and len(a) > 0 and worst[0] <= tol else 1)
PY
)"; then
        pass "closed loop: the $arch plant's truth is the x86 run's within the tolerance: $truth"
      else
        fail "closed loop: the $arch plant's truth against the x86 run's: $truth"
      fi ;;
    replay)
      rc_ok replay && pass "replay into the $arch auv-fw completed" ||
        { fail "replay (exit codes fw canplayer: $(cat "$work/replay.rc" 2>/dev/null))"; tail -n 20 "$work/replay.fw.out"; }
      # Its own sends (the recorded firmware's were stripped from the replay), then its stop's.
      compare replay "$work/replay.fw.log" 1 ;;
    stale|hb)
      if [ "$c" = stale ]; then what="stale depth sensor"; cause="sensor depth"; else
        what="lost simulator heartbeat"; cause="simulator_heartbeat"; fi
      rc_ok "$c" || { fail "$what: exit codes fw canplayer: $(cat "$work/$c.rc" 2>/dev/null)"; tail -n 20 "$work/$c.fw.out"; }
      line="$(grep -m1 -E ' mode [a-z_]+ -> failsafe \(causes:' "$work/$c.fw.out")"
      t_fs="$(echo "$line" | sed -n 's/^auv-fw: t=\([0-9.]*\) s .*/\1/p')"
      # ControllerStatus (0x400): mode in bits 12..15, 4 = failsafe.
      n_fs="$(awk '$3 ~ /^400#/ { d = substr($3, 5); if (substr(d, 3, 1) == "4") n++ } END { print n + 0 }' "$work/$c.fw.log")"
      if [[ "$line" == *"$cause"* ]] && [ "$n_fs" -gt 0 ] && ok 'a + 0 >= b + 0' "$t_fs" "$fault_s"; then
        pass "$what: the $arch auv-fw enters the failsafe at t = $t_fs s ($line; $n_fs ControllerStatus frames in failsafe)"
      else
        fail "$what: no failsafe with cause '$cause' after t = $fault_s s (line '$line', $n_fs failsafe statuses)"
      fi ;;
  esac
done
finish
rc=$?
[ "$rc" -ne 0 ] || rm -rf "$work"
exit "$rc"
