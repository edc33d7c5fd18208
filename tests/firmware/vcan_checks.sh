# Shared by the vcan_*.sh scripts (source it after setting CHECK_TAG): the PASS/FAIL report, a
# failure count, and readers of auv-fw / auv-sim summary lines ("key: value").
#   pass WHAT / fail WHAT   print "TAG: PASS|FAIL WHAT"; fail counts in $failures
#   value KEY FILE          the value of the first "KEY: value" line
#   field KEY N FILE        field N (1-based, space separated) of that value
#   ok 'EXPR' A [B]         awk comparison with variables a and b (exit 0 when true)
#   finish                  the summary line and the script's exit status
failures=0
pass() { echo "$CHECK_TAG: PASS $*"; }
fail() { echo "$CHECK_TAG: FAIL $*"; failures=$((failures + 1)); }
value() { sed -n "s/^$1: //p" "$2" | head -n1; }
field() { value "$1" "$3" | awk -v n="$2" '{print $n}'; }
ok() { awk -v a="$2" -v b="${3:-0}" "BEGIN { exit !($1) }"; }
finish() {
  if [ "$failures" -eq 0 ]; then echo "$CHECK_TAG: all checks passed"; else
    echo "$CHECK_TAG: $failures check(s) failed"; fi
  [ "$failures" -eq 0 ]
}
