#!/usr/bin/env bash
# The CI cross-build check (docs/testing.md, "Cross builds"). For each requested target:
#   aarch64  configure + build everything (preset aarch64), run the whole ctest suite under
#            qemu-aarch64, report executable sizes (auv-fw must stay under 4 MiB stripped)
#   armhf    configure + build everything (preset armhf), run the unit tests under qemu-arm
#            (all of them, which includes the control and codec tests the issue asks for at
#            least; AUV_ARMHF_TESTS, a ctest -R regex, restricts them), report sizes
#            Both suites include the processor-in-the-loop test (pil.aarch64, pil.armhf; label
#            pil): the target's auv-fw and auv-sim on vcan0 in a QEMU guest of the target's
#            architecture, compared frame for frame with the host build's run, which must exist
#            (build/default: cmake --workflow --preset default; docs/deploy.md).
# Usage: toolchain/cross-check.sh [aarch64] [armhf]      (no argument: both)
# Needs: sudo toolchain/setup-host.sh --cross. Build trees: build/aarch64, build/armhf.
set -euo pipefail

repo="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$repo"
targets=("$@")
[ "${#targets[@]}" -gt 0 ] || targets=(aarch64 armhf)
armhf_tests="${AUV_ARMHF_TESTS:-}"

failed=()
die() { echo "cross-check: $*" >&2; exit 1; }
step() { echo; echo "=== cross-check: $* ($(date -u +%H:%M:%S) UTC)"; }

for t in "${targets[@]}"; do
  case "$t" in
    aarch64) triple=aarch64-linux-gnu; qemu="qemu-aarch64" ;;
    armhf) triple=arm-linux-gnueabihf; qemu="qemu-arm" ;;
    *) die "unknown target '$t' (aarch64 or armhf)" ;;
  esac
  command -v "$triple-g++" >/dev/null || die "$triple-g++ missing: run 'sudo toolchain/setup-host.sh --cross'"
  command -v "$qemu" >/dev/null || die "$qemu missing: run 'sudo toolchain/setup-host.sh --cross'"
done

for t in "${targets[@]}"; do
  case "$t" in
    aarch64) triple=aarch64-linux-gnu; qemu="qemu-aarch64" ;;
    armhf) triple=arm-linux-gnueabihf; qemu="qemu-arm" ;;
  esac
  step "$t: toolchain"
  "$triple-g++" --version | head -n 1
  "$qemu" --version | head -n 1
  step "$t: configure"
  cmake --preset "$t"
  step "$t: build"
  start=$(date +%s)
  cmake --build --preset "$t"
  echo "cross-check: $t build took $(( $(date +%s) - start )) s"
  step "$t: tests under $qemu"
  start=$(date +%s)
  filter=()
  if [ "$t" = armhf ] && [ -n "$armhf_tests" ]; then filter=(-R "$armhf_tests"); fi
  # A test failure does not stop the other target's build and tests; it fails the run at the end.
  ctest --preset "$t" "${filter[@]}" || failed+=("$t tests")
  echo "cross-check: $t tests took $(( $(date +%s) - start )) s"
  step "$t: executable sizes"
  "$repo/toolchain/size-report.sh" --limit-mb auv-fw=4 "build/$t" || failed+=("$t auv-fw size")
done
if [ "${#failed[@]}" -gt 0 ]; then
  step "FAILED: ${failed[*]}"
  exit 1
fi
step "all requested cross checks passed (${targets[*]})"
