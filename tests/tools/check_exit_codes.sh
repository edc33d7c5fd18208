#!/bin/sh
# Exit codes of auv-can-decode, auv-can-traffic and auv-protocol-dump (docs/hal.md, "Exit
# codes"): 0 ok (and --help), 1 run-time failure, 2 bad input, CLI11 parse errors included
# (CLI11_PARSE used to return CLI11's own 105/109). auv-can-decode exits 2 on a log that is not
# entirely candump text (garbage, binary, a truncated line), a directory or an unreadable file,
# with and without --fail-on-reject; a clean log with --fail-on-reject and no rejection is 0.
# Usage: check_exit_codes.sh AUV_CAN_DECODE AUV_CAN_TRAFFIC AUV_PROTOCOL_DUMP WORK_DIR
decode=$1 traffic=$2 dump=$3 dir=$4
mkdir -p "$dir"
fails=0
expect() { # expect RC MESSAGE-SUBSTRING TOOL ARGS...
  want=$1; msg=$2; shift 2
  "$@" >"$dir/out.txt" 2>"$dir/err.txt"; rc=$?
  if [ "$rc" -ne "$want" ]; then
    echo "FAIL: $* exited $rc, expected $want: $(tail -n1 "$dir/err.txt")"; fails=$((fails + 1))
  elif [ -n "$msg" ] && ! grep -qF -- "$msg" "$dir/err.txt"; then
    echo "FAIL: $*: stderr lacks '$msg': $(tail -n1 "$dir/err.txt")"; fails=$((fails + 1))
  else
    echo "ok: $(basename "$1") ${2:-} ... -> $rc: $(tail -n1 "$dir/err.txt")"
  fi
}
"$traffic" -o "$dir/clean.log" --duration-s 1 >/dev/null || { echo "FAIL: traffic"; exit 1; }
head -c 4096 /dev/urandom > "$dir/binary.log"
printf 'hello\nthis is not a candump log\n' > "$dir/garbage.log"
: > "$dir/empty.log"
# A capture cut off mid-line (candump killed while writing).
cat "$dir/clean.log" > "$dir/truncated.log"; printf '(1765500001.000000) vcan0 10' >> "$dir/truncated.log"
# A large timestamp that overflowed int64 in the parser (UB) and a negative one.
printf '(9999999999.000000) vcan0 010#A000000000000000\n(-1.000000) vcan0 010#A000000000000000\n' > "$dir/times.log"

for tool in "$decode" "$traffic" "$dump"; do
  expect 0 "" "$tool" --help
  expect 2 "" "$tool" --no-such-option        # CLI11: 109
done
expect 2 "" "$decode" "$dir/clean.log" --count abc  # CLI11: 105
expect 2 "" "$decode" "$dir/clean.log" extra-positional
expect 2 "either a log file or --interface" "$decode"
expect 2 "" "$decode" --signals --period-s 1e-300 "$dir/clean.log"   # 0 ns rows: endless loop
expect 2 "" "$decode" --interface vcan0 --duration-s 1e300           # ns overflow
expect 0 "" "$decode" "$dir/clean.log"
expect 0 "" "$decode" --fail-on-reject "$dir/clean.log"
expect 0 "" "$decode" "$dir/empty.log"
for opt in "" --fail-on-reject --csv --signals; do
  expect 2 "not candump log lines" "$decode" $opt "$dir/garbage.log"
  expect 2 "not candump log lines" "$decode" $opt "$dir/binary.log"
  expect 2 "not candump log lines" "$decode" $opt "$dir/truncated.log"
  expect 2 "2 of 2 lines are not candump log lines" "$decode" $opt "$dir/times.log"
  expect 2 "is a directory" "$decode" $opt "$dir"
  expect 2 "No such file" "$decode" $opt "$dir/does-not-exist.log"
  expect 2 "Input/output error" "$decode" $opt /proc/self/mem
done
# The well-formed lines of a damaged log are still decoded and counted.
"$decode" -s "$dir/truncated.log" > "$dir/trunc.txt" 2>/dev/null
grep -q 'frames: [1-9]' "$dir/trunc.txt" || { echo "FAIL: truncated log decoded nothing"; fails=$((fails + 1)); }
expect 1 "auvnosuch0" "$decode" --interface auvnosuch0 --count 1
expect 1 "auvnosuch0" "$traffic" --live auvnosuch0 --duration-s 0.1
expect 1 "" "$traffic" -o "$dir/no/such/dir/x.log"
expect 2 "" "$traffic" -o "$dir/x.log" --epoch-s 1e300     # llround overflow
expect 2 "exactly one of" "$traffic"
rm -f "$dir/out.txt" "$dir/err.txt"
[ "$fails" -eq 0 ] && echo "exit codes: OK"
[ "$fails" -eq 0 ]
