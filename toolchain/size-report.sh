#!/usr/bin/env bash
# Prints a Markdown table of the executables in one or more build trees: target architecture,
# linkage (static, or the shared libraries it needs), file size and size after stripping (with
# the matching <triple>-strip; the build tree is not modified).
# Usage: toolchain/size-report.sh [--limit-mb NAME=MB]... BUILD_DIR [BUILD_DIR...]
#   --limit-mb auv-fw=4   exit 1 if the stripped size of executable NAME exceeds MB MiB in any of
#                         the build trees (a limit for a missing NAME is reported, not an error)
set -euo pipefail

limits=()
dirs=()
while [ $# -gt 0 ]; do
  case "$1" in
    --limit-mb) [[ "${2:-}" =~ ^[^=]+=[0-9]+(\.[0-9]+)?$ ]] || { echo "size-report: --limit-mb needs NAME=MB" >&2; exit 2; }
                limits+=("$2"); shift 2 ;;
    -h|--help) sed -n '2,8p' "$0"; exit 0 ;;
    *) dirs+=("$1"); shift ;;
  esac
done
[ "${#dirs[@]}" -gt 0 ] || { echo "size-report: no build directory given (try --help)" >&2; exit 2; }

strip_for() {  # strip_for MACHINE -> the strip program for that ELF machine
  case "$1" in
    AArch64) echo aarch64-linux-gnu-strip ;;
    ARM) echo arm-linux-gnueabihf-strip ;;
    *X86-64*) echo strip ;;
    *) echo "" ;;
  esac
}
human() { awk -v b="$1" 'BEGIN { if (b >= 1048576) printf "%.2f MiB", b / 1048576; else printf "%.0f KiB", b / 1024 }'; }

tmp="$(mktemp)"
trap 'rm -f "$tmp"' EXIT
status=0
declare -A stripped_of=()

echo "| build | executable | arch | linkage | size | stripped |"
echo "|---|---|---|---|---|---|"
for dir in "${dirs[@]}"; do
  [ -d "$dir" ] || { echo "size-report: $dir is not a directory" >&2; exit 2; }
  while IFS= read -r f; do
    header="$(readelf -h "$f" 2>/dev/null)" || continue
    grep -Eq 'Type: +(EXEC|DYN)' <<<"$header" || continue
    machine="$(sed -n 's/^ *Machine: *//p' <<<"$header")"
    if readelf -l "$f" 2>/dev/null | grep -q 'Requesting program interpreter'; then
      needed="$(readelf -d "$f" | sed -n 's/.*(NEEDED).*\[\(.*\)\]/\1/p' | tr '\n' ' ')"
      linkage="dynamic: ${needed% }"
    else
      readelf -l "$f" 2>/dev/null | grep -q 'INTERP' && linkage="dynamic" || linkage="static"
    fi
    size=$(stat -c %s "$f")
    strip_prog="$(strip_for "$machine")"
    if [ -n "$strip_prog" ] && command -v "$strip_prog" >/dev/null; then
      "$strip_prog" -o "$tmp" "$f"
      stripped=$(stat -c %s "$tmp")
      stripped_h="$(human "$stripped")"
    else
      stripped=""; stripped_h="(no strip for $machine)"
    fi
    name="$(basename "$f")"
    [ -z "$stripped" ] || stripped_of["$dir|$name"]=$stripped
    echo "| $(basename "$dir") | $name | $machine | $linkage | $(human "$size") | $stripped_h |"
  done < <(find "$dir" -type f -perm -u+x ! -name '*.so*' ! -path '*/CMakeFiles/*' | sort)
done

for lim in "${limits[@]}"; do
  name="${lim%%=*}"; mb="${lim#*=}"
  found=0
  for dir in "${dirs[@]}"; do
    s="${stripped_of["$dir|$name"]:-}"
    [ -n "$s" ] || continue
    found=1
    if awk -v s="$s" -v mb="$mb" 'BEGIN { exit !(s > mb * 1048576) }'; then
      echo "size-report: $name in $dir is $(human "$s") stripped, over the $mb MiB limit" >&2
      status=1
    else
      echo "size-report: $name in $dir is $(human "$s") stripped, within the $mb MiB limit"
    fi
  done
  [ "$found" -eq 1 ] || echo "size-report: no executable $name in ${dirs[*]} (limit $mb MiB not checked)"
done
exit "$status"
