#!/usr/bin/env bash
# Harness self-test, run INSIDE the guest by the ctest test vcan.harness_selftest (through
# selftest-host.sh). Uses can-utils only, so it proves the guest works before any project test
# binary exists. Checks the guest contract (root, cwd, tmpfs /tmp, vcan0 up) and that a frame sent
# with cansend on vcan0 is seen by candump -L. On success prints "selftest: all checks passed" and
# exits 42, so the host side also checks that the exit status crosses the guest boundary.
set -uo pipefail

expected_cwd="${1:?usage: selftest.sh EXPECTED_CWD}"
failures=0
check() {  # check DESCRIPTION COMMAND...
  local what="$1"; shift
  if "$@"; then echo "selftest: ok   $what"; else echo "selftest: FAIL $what"; failures=$((failures + 1)); fi
}

check "runs as root" test "$(id -u)" -eq 0
check "working directory is $expected_cwd" test "$PWD" = "$expected_cwd"
check "/tmp is a tmpfs" test "$(stat -f -c %T /tmp)" = tmpfs
check "PATH is the normal one" test "$PATH" = /usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin
check "vcan0 is a vcan interface" bash -c 'ip -details link show dev vcan0 | grep -q " vcan "'
check "vcan0 is up" bash -c 'ip link show dev vcan0 up | grep -q vcan0'

log=/tmp/candump.log
candump -L vcan0 > "$log" 2>&1 &
candump_pid=$!
# candump gives no ready signal: send until the frame shows up (at most ~10 s), then check it is
# exactly the frame sent. A vcan that drops or alters frames fails here.
seen=0
for _ in $(seq 1 20); do
  cansend vcan0 123#DEADBEEF01 || break
  sleep 0.5
  if grep -Eq '^\([0-9]+\.[0-9]{6}\) vcan0 123#DEADBEEF01$' "$log"; then seen=1; break; fi
done
cansend vcan0 1ABCDEF0#00 || true
sleep 0.5
kill "$candump_pid" 2>/dev/null
wait "$candump_pid" 2>/dev/null
check "candump -L sees the standard frame 123#DEADBEEF01 sent by cansend" test "$seen" -eq 1
check "candump -L sees the extended frame 1ABCDEF0#00" grep -Eq ' vcan0 1ABCDEF0#00$' "$log"
check "candump saw nothing but the two frames sent" \
  test "$(grep -Evc ' vcan0 (123#DEADBEEF01|1ABCDEF0#00)$' "$log")" -eq 0
echo "selftest: candump log:"; sed 's/^/  /' "$log"

if [ "$failures" -ne 0 ]; then echo "selftest: $failures check(s) failed"; exit 1; fi
echo "selftest: all checks passed"
exit 42
