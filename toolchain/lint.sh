#!/usr/bin/env bash
# Static analysis over the project's own sources, as CI runs it (docs/testing.md, "Static analysis").
#   toolchain/lint.sh [BUILD_DIR]     (default build/default; needs its compile_commands.json)
# Runs cppcheck (warning, performance, portability) and clang-tidy 22 with the checked-in
# .clang-tidy over every translation unit of the build. Exit 0 when both are clean, 1 on any finding,
# 2 when a tool or the compile database is missing. A finding is fixed, or suppressed where it is a
# false positive with an inline `// cppcheck-suppress <id>` or `// NOLINT(<check>)` and a reason.
set -euo pipefail
cd "$(dirname "$0")/.."
build_dir=${1:-build/default}
db=$build_dir/compile_commands.json
if [ ! -f "$db" ]; then
  echo "lint.sh: no $db (configure the build first: cmake --preset default)" >&2; exit 2
fi
for tool in cppcheck clang-tidy-22 run-clang-tidy-22; do
  command -v "$tool" >/dev/null || { echo "lint.sh: $tool not installed (toolchain/setup-host.sh)" >&2; exit 2; }
done
jobs=$(nproc)
status=0

echo "== cppcheck $(cppcheck --version | cut -d' ' -f2)"
if ! cppcheck --project="$db" --enable=warning,performance,portability --std=c++20 --library=googletest \
    --inline-suppr --error-exitcode=1 --quiet -j "$jobs" --suppress='*:/usr/*' \
    -i "$build_dir" -i build; then
  echo "lint.sh: cppcheck reported findings (above)" >&2; status=1
fi

echo "== clang-tidy $(clang-tidy-22 --version | sed -n 's/.*version \([0-9.]*\).*/\1/p' | head -1)"
# Only the project's own headers are analysed (not Eigen's or GoogleTest's). -Wno-unknown-warning-option:
# the database holds g++'s flags, a few of which clang does not know.
root=$(pwd)
if ! run-clang-tidy-22 -p "$build_dir" -j "$jobs" -quiet \
    -extra-arg=-Wno-unknown-warning-option \
    -header-filter="^$root/(control|hal|firmware|sim_host|vehicle|sitl|tests)/" \
    "^$root/(control|hal|firmware|sim_host|vehicle|sitl|tests)/" > "$build_dir/clang-tidy.log" 2>&1; then
  grep -E "(warning|error):" "$build_dir/clang-tidy.log" | sort -u >&2 || true
  echo "lint.sh: clang-tidy reported findings (full log: $build_dir/clang-tidy.log)" >&2; status=1
fi
[ "$status" -eq 0 ] && echo "lint.sh: clean"
exit "$status"
