#!/bin/sh
# auv-fw's exit codes before it touches a bus (docs/firmware.md, "Exit codes"): 0 for --help,
# 2 for every bad command line (CLI11 parse errors used to exit 105/109) and every bad config
# (a directory, a binary file, a missing file, a value that passed validation and then broke
# the firmware), 1 for an interface that cannot be opened.
# Usage: check_fw_exit_codes.sh AUV_FW AUV_FW_TOML WORK_DIR
fw=$1 cfg=$2 dir=$3
mkdir -p "$dir"
fails=0
expect() { # expect RC MESSAGE-SUBSTRING ARGS...
  want=$1; msg=$2; shift 2
  "$fw" "$@" >"$dir/out.txt" 2>"$dir/err.txt"; rc=$?
  if [ "$rc" -ne "$want" ]; then
    echo "FAIL: auv-fw $* exited $rc, expected $want: $(tail -n1 "$dir/err.txt")"; fails=$((fails + 1))
  elif [ -n "$msg" ] && ! grep -qF -- "$msg" "$dir/err.txt"; then
    echo "FAIL: auv-fw $*: stderr lacks '$msg': $(tail -n1 "$dir/err.txt")"; fails=$((fails + 1))
  else
    echo "ok: auv-fw $* -> $rc: $(tail -n1 "$dir/err.txt")"
  fi
}
with() { # with FROM TO OUT: the shipped config with FROM replaced by TO
  sed "s/$1/$2/" "$cfg" > "$3"
}
printf '[loop]\n\377\376\000binary' > "$dir/binary.toml"
with 'period_ms = 50.0 ' 'period_ms = 1e-300 ' "$dir/period_tiny.toml"
with 'period_ms = 50.0 ' 'period_ms = 1e300 ' "$dir/period_huge.toml"
with 'simulator_timeout_ms = 2500.0' 'simulator_timeout_ms = 1e300' "$dir/sim_timeout.toml"
with 'sync_period_ms = 500.0' 'sync_period_ms = 1e-300' "$dir/sync.toml"

expect 0 "" --help
expect 2 "" --no-such-option
expect 2 "" --duration-s abc
expect 2 "" --duration-s -1
expect 2 "" --duration-s 1e300
expect 2 "" --idle-timeout-s 0
expect 2 "" --config "$cfg" extra-positional
expect 2 "is a directory" --config "$dir" --can auvnosuch0
expect 2 "no such file" --config "$dir/missing.toml" --can auvnosuch0
expect 2 "invalid UTF-8 at byte offset 7" --config "$dir/binary.toml" --can auvnosuch0
expect 2 "loop.period_ms must be in [1, 1000], got 1e-300" --config "$dir/period_tiny.toml" --can auvnosuch0
expect 2 "loop.period_ms must be in [1, 1000], got 1e+300" --config "$dir/period_huge.toml" --can auvnosuch0
expect 2 "heartbeat.simulator_timeout_ms must be in [1, 600000]" --config "$dir/sim_timeout.toml" --can auvnosuch0
expect 2 "time.sync_period_ms must be in [10, 1000]" --config "$dir/sync.toml" --can auvnosuch0
expect 2 "in-process bus" --config "$cfg"
expect 1 "auvnosuch0" --config "$cfg" --can auvnosuch0
rm -f "$dir/out.txt" "$dir/err.txt"
[ "$fails" -eq 0 ] && echo "auv-fw exit codes: OK"
[ "$fails" -eq 0 ]
