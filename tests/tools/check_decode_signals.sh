#!/bin/sh
# auv-can-decode --signals stays bounded (docs/hal.md, "Log export"): two log lines 54 years
# apart give a handful of rows, not one per period (a silence over --max-gap-s starts a new
# segment, reported); a --period-s 3600 table at the end of the time scale ends (no overflow of
# the next row's time); SIGTERM stops a long fill at once.
# Usage: check_decode_signals.sh AUV_CAN_DECODE WORK_DIR
set -eu
decode=$1 dir=$2
mkdir -p "$dir"
printf '(1.000000) vcan0 010#A000000000000000\n(1700000000.000000) vcan0 100#E100000000000000\n' \
  > "$dir/far.log"
timeout -s KILL 20 "$decode" --signals "$dir/far.log" 2> "$dir/far.err" | head -n 100 > "$dir/far.csv"
rows=$(($(wc -l < "$dir/far.csv") - 1))
[ "$rows" -le 3 ] || { echo "FAIL: far-apart lines gave $rows rows"; exit 1; }
grep -q 'segments 2' "$dir/far.err" || { echo "FAIL: the gap is not reported"; cat "$dir/far.err"; exit 1; }
tail -1 "$dir/far.csv" | grep -q '^1700000000.000000,' || { echo "FAIL: no row at the last frame"; exit 1; }

printf '(9223372030.000000) vcan0 010#A000000000000000\n(9223372035.000000) vcan0 100#E100000000000000\n' \
  > "$dir/end.log"
timeout -s KILL 20 "$decode" --signals --period-s 3600 "$dir/end.log" > "$dir/end.csv" 2> "$dir/end.err" ||
  { echo "FAIL: --period-s 3600 at the end of the time scale did not end (status $?)"; exit 1; }
rows=$(($(wc -l < "$dir/end.csv") - 1))
[ "$rows" -le 2 ] || { echo "FAIL: end of time scale gave $rows rows"; exit 1; }
tail -1 "$dir/end.csv" | grep -q '^9223372035.000000,' || { echo "FAIL: no row at the last frame"; exit 1; }

# A gap just under an allowed 1-day limit at 1 ms: 8e7 rows to fill; SIGTERM ends it in time.
printf '(1.000000) vcan0 010#A000000000000000\n(80001.000000) vcan0 100#E100000000000000\n' \
  > "$dir/long.log"
"$decode" --signals --period-s 0.001 --max-gap-s 86400 "$dir/long.log" > /dev/null 2> "$dir/long.err" &
pid=$!
sleep 1
kill -TERM "$pid"
i=0
while kill -0 "$pid" 2>/dev/null; do
  i=$((i + 1))
  [ "$i" -le 50 ] || { kill -KILL "$pid"; echo "FAIL: SIGTERM ignored"; exit 1; }
  sleep 0.1
done
wait "$pid" || true
grep -q 'stopped by a signal' "$dir/long.err" || { echo "FAIL: no stop message"; exit 1; }
echo "decode --signals: OK"
