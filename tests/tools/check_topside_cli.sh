#!/bin/sh
# auv-topside's exit codes without a bus: 2 for every usage error (CLI11 parse errors included),
# 0 for --help, 1 with a message naming the interface when it cannot be opened.
# Usage: check_topside_cli.sh AUV_TOPSIDE
top=$1
fails=0
expect() { # expect RC ARGS...
  want=$1; shift
  "$top" "$@" >/dev/null 2>/tmp/auv-topside-cli.$$; rc=$?
  if [ "$rc" -ne "$want" ]; then
    echo "FAIL: auv-topside $* exited $rc, expected $want: $(cat /tmp/auv-topside-cli.$$)"; fails=$((fails + 1))
  else
    echo "ok: auv-topside $* -> $rc: $(head -n1 /tmp/auv-topside-cli.$$)"
  fi
}
expect 0 --help
expect 2
expect 2 arm extra-argument
expect 2 --bogus status
expect 2 select
expect 2 select warp_drive
expect 2 select 6
expect 1 --interface auvnosuch0 select tdc
expect 1 --interface auvnosuch0 select 4
expect 2 --timeout-s 0 arm
expect 2 --timeout-s abc arm
expect 2 start --trajectory 300
expect 2 watch --period-s 0
expect 2 watch --count -1
expect 2 --key-file /nonexistent/auv.key arm
printf 'not-a-key\n' >/tmp/auv-topside-key.$$
expect 2 --key-file /tmp/auv-topside-key.$$ arm
printf '00112233445566778899aabbccddeeff\n' >/tmp/auv-topside-key.$$
expect 1 --key-file /tmp/auv-topside-key.$$ --interface auvnosuch0 arm
rm -f /tmp/auv-topside-key.$$
expect 1 --interface auvnosuch0 status
expect 1 --interface auvnosuch0 arm
grep -q auvnosuch0 /tmp/auv-topside-cli.$$ || { echo "FAIL: no interface in the message"; fails=$((fails + 1)); }
rm -f /tmp/auv-topside-cli.$$
[ "$fails" -eq 0 ] && echo "auv-topside exit codes: OK"
[ "$fails" -eq 0 ]
