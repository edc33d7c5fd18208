#!/usr/bin/env bash
# Static analysis over the project's own sources, as CI runs it (docs/testing.md, "Static analysis").
#   toolchain/lint.sh [BUILD_DIR]     (default build/default; needs its compile_commands.json)
# Runs pyflakes over every Python file of the project, cppcheck (warning, performance,
# portability) and clang-tidy 22 with the checked-in .clang-tidy over every translation unit of
# the build. clang-tidy skips the units recorded clean under the same inputs in
# AUV_LINT_CACHE (default BUILD_DIR/clang-tidy-cache; toolchain/clang_tidy_cached.py; an empty
# value analyses every unit). Exit 0 when all are clean, 1 on any finding, 2 when a tool or the
# compile database is missing. A finding is fixed, or suppressed where it is a false positive
# with an inline `// cppcheck-suppress <id>` or `// NOLINT(<check>)` and a reason.
set -euo pipefail
cd "$(dirname "$0")/.."
build_dir=${1:-build/default}
db=$build_dir/compile_commands.json
if [ ! -f "$db" ]; then
  echo "lint.sh: no $db (configure the build first: cmake --preset default)" >&2; exit 2
fi
for tool in pyflakes3 cppcheck clang-tidy-22; do
  command -v "$tool" >/dev/null || { echo "lint.sh: $tool not installed (toolchain/setup-host.sh)" >&2; exit 2; }
done
jobs=$(nproc)
status=0

echo "== pyflakes $(pyflakes3 --version | cut -d' ' -f1)"
# Every Python file git tracks: *.py and the extension-less scripts whose first line names python.
mapfile -t py_files < <(git ls-files '*.py'; git ls-files -z | xargs -0 grep -lI '^#!.*python' -- |
  grep -v '\.py$' || true)
if ! pyflakes3 "${py_files[@]}"; then
  echo "lint.sh: pyflakes reported findings (above)" >&2; status=1
fi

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
cache=${AUV_LINT_CACHE-$build_dir/clang-tidy-cache}
mapfile -t tidy_configs < <(git ls-files '.clang-tidy' '*/.clang-tidy')
cfg_args=()
for c in "${tidy_configs[@]}"; do cfg_args+=(--config-file "$c"); done
if ! /usr/bin/python3 toolchain/clang_tidy_cached.py -p "$build_dir" --root "$root" -j "$jobs" \
    ${cache:+--cache "$cache"} "${cfg_args[@]}" \
    --extra-arg=-Wno-unknown-warning-option \
    --header-filter="^$root/(control|protocol|hal|config|firmware|sim_host|vehicle|sitl|tools|tests)/" \
    --files="^$root/(control|protocol|hal|config|firmware|sim_host|vehicle|sitl|tools|tests)/" \
    --log "$build_dir/clang-tidy.log" --notes "$build_dir/clang-tidy-notes.txt"; then
  echo "lint.sh: clang-tidy reported findings (full log: $build_dir/clang-tidy.log)" >&2; status=1
fi
[ "$status" -eq 0 ] && echo "lint.sh: clean"
exit "$status"
