#!/bin/bash
# Record AUV protocol traffic from a real vcan0 into a candump log: candump -L records while
# auv-can-traffic sends 4.5 s of traffic (with one injected fault per rejection reason).
# Run inside the guest, sharing the output directory read-write, e.g. from the repository root:
#   tests/vcan/guest/run-in-guest.sh --rw docs/logs -- \
#     tests/vcan/cases/record-capture.sh docs/logs/vcan0-capture.log build/default/tools/auv-can-traffic
set -euo pipefail
out=${1:?usage: record-capture.sh OUTPUT_LOG AUV_CAN_TRAFFIC}
traffic=${2:?usage: record-capture.sh OUTPUT_LOG AUV_CAN_TRAFFIC}
candump -L vcan0 > /tmp/capture.log &
pid=$!
sleep 1  # candump has no ready signal; the traffic starts with SYNC 0, which must be recorded
"$traffic" --live vcan0 --duration-s 4.5 --inject-faults
sleep 0.5
kill -INT "$pid"
wait "$pid" || true
cp /tmp/capture.log "$out"
wc -l "$out"
