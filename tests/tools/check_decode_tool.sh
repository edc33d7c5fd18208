#!/bin/sh
# auv-can-traffic and auv-can-decode agree: clean traffic decodes with no rejection, and traffic
# with one injected fault of each kind is flagged once per reason.
# Usage: check_decode_tool.sh AUV_CAN_TRAFFIC AUV_CAN_DECODE WORK_DIR
set -eu
traffic=$1 decode=$2 dir=$3
mkdir -p "$dir"
"$traffic" -o "$dir/clean.log" --duration-s 3
"$decode" --fail-on-reject -s "$dir/clean.log" > "$dir/clean.txt"
grep -q 'rejected: 0$' "$dir/clean.txt"
"$traffic" -o "$dir/faults.log" --duration-s 5 --inject-faults
if "$decode" --fail-on-reject "$dir/faults.log" > "$dir/faults.txt"; then
  echo "FAIL: --fail-on-reject exited 0 on a log with injected faults"; exit 1
fi
for reason in unknown_id wrong_length bad_crc repeated_counter skipped_counter out_of_range; do
  n=$(grep -c "REJECTED $reason" "$dir/faults.txt" || true)
  if [ "$n" != 1 ]; then echo "FAIL: $reason flagged $n times, expected 1"; exit 1; fi
  grep -q " $reason=1" "$dir/faults.txt" || { echo "FAIL: summary lacks $reason=1"; exit 1; }
done
# A missing file is an error (status 2), not an empty decode.
if "$decode" "$dir/does-not-exist.log" 2> "$dir/missing.txt"; then
  echo "FAIL: missing log accepted"; exit 1
fi
grep -q 'does-not-exist.log' "$dir/missing.txt"
tail -3 "$dir/faults.txt"
echo "decode tool: OK"
