#!/usr/bin/env bash
# Runs vcan test commands against a real vcan0: directly where this host's kernel can (AF_CAN
# sockets work and vcan0 exists or can be created), otherwise inside the QEMU guest of
# tests/vcan/guest/run-in-guest.sh. Never skips: when neither is possible it fails and says why.
#
# Usage: run-vcan-tests.sh [--mode auto|host|guest] COMMAND [ARGS...] [::: COMMAND [ARGS...]]...
#   Commands separated by ':::' run one after another in the same place (one guest boot for all);
#   each runs even if an earlier one failed, and the exit status is that of the first failure.
#   --mode (or $AUV_VCAN_MODE): auto (default) picks as above; host or guest forces one.
# Exit status: 0 when every command passed; otherwise the first failing command's status, or 125
# when no vcan could be provided.
set -euo pipefail

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
mode="${AUV_VCAN_MODE:-auto}"
ifname=vcan0

die() { echo "run-vcan-tests: $*" >&2; exit 125; }

if [ "${1:-}" = --mode ]; then mode="${2:?--mode needs auto, host or guest}"; shift 2; fi
case "$mode" in auto|host|guest) ;; *) die "unknown mode '$mode' (auto, host or guest)" ;; esac
[ $# -gt 0 ] || die "no test command given (try: sed -n 2,12p $0)"
[ "$1" != ":::" ] && [ "${*: -1}" != ":::" ] || die "':::' must separate two commands"

# Prints why this host cannot run vcan tests itself, or nothing when it can (creating vcan0 if
# it is missing and this process may).
host_vcan_problem() {
  if ! python3 -c 'import socket; socket.socket(socket.AF_CAN, socket.SOCK_RAW, socket.CAN_RAW).close()' 2>/dev/null; then
    echo "this kernel refuses socket(AF_CAN, SOCK_RAW, CAN_RAW)"; return
  fi
  if ! ip link show dev "$ifname" >/dev/null 2>&1; then
    ip link add dev "$ifname" type vcan 2>/dev/null ||
      { echo "$ifname does not exist and 'ip link add dev $ifname type vcan' failed"; return; }
  fi
  if ! ip -details link show dev "$ifname" 2>/dev/null | grep -q ' vcan '; then
    echo "$ifname exists but is not a vcan interface"; return
  fi
  if ! ip link show dev "$ifname" up 2>/dev/null | grep -q .; then
    ip link set dev "$ifname" up 2>/dev/null || { echo "$ifname is down and 'ip link set dev $ifname up' failed"; return; }
  fi
  python3 -c "import socket; s = socket.socket(socket.AF_CAN, socket.SOCK_RAW, socket.CAN_RAW); s.bind(('$ifname',)); s.close()" 2>/dev/null ||
    echo "cannot bind a CAN_RAW socket to $ifname"
}

run_all_here() {
  local first_failure=0 cmd=() rc
  run_one() {
    echo "run-vcan-tests: running ${cmd[*]}"
    set +e; "${cmd[@]}"; rc=$?; set -e
    if [ "$rc" -ne 0 ]; then
      echo "run-vcan-tests: FAILED (exit $rc): ${cmd[*]}" >&2
      [ "$first_failure" -ne 0 ] || first_failure=$rc
    fi
  }
  for arg in "$@"; do
    if [ "$arg" = ":::" ]; then run_one; cmd=(); else cmd+=("$arg"); fi
  done
  run_one
  return "$first_failure"
}

if [ "$mode" != guest ]; then
  problem="$(host_vcan_problem)"
  if [ -z "$problem" ]; then
    if [ "${AUV_IN_VCAN_GUEST:-0}" = 1 ]; then
      echo "run-vcan-tests: using $ifname in the QEMU guest (kernel $(uname -r))"
    else
      echo "run-vcan-tests: using $ifname on this host (kernel $(uname -r))"
    fi
    run_all_here "$@"
    exit $?
  fi
  [ "$mode" = auto ] || die "--mode host: $problem"
  echo "run-vcan-tests: host cannot run vcan tests ($problem); using the QEMU guest"
fi
exec "$here/guest/run-in-guest.sh" -- "$here/run-vcan-tests.sh" --mode host "$@"
