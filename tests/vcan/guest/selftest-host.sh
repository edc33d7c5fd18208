#!/usr/bin/env bash
# Host side of the harness self-test (ctest: vcan.harness_selftest). Boots the guest, runs
# selftest.sh there and passes only if the guest reports exit status 42 and the streamed output
# carries the success line: proves boot, modules, 9p root, vcan0, can-utils, output streaming and
# exit-status propagation in one guest run.
set -uo pipefail

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
out="$(mktemp)"
trap 'rm -f "$out"' EXIT

"$here/run-in-guest.sh" -- "$here/selftest.sh" "$PWD" | tee "$out"
rc=${PIPESTATUS[0]}
if [ "$rc" -ne 42 ]; then
  echo "selftest-host: guest exit status $rc, expected 42 (selftest.sh's success status)" >&2
  exit 1
fi
if ! grep -qx 'selftest: all checks passed' "$out"; then
  echo "selftest-host: exit status 42 but the success line did not reach the host console" >&2
  exit 1
fi
echo "selftest-host: harness OK"
