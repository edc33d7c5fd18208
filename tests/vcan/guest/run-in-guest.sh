#!/usr/bin/env bash
# Runs one command as root inside a QEMU (TCG) guest whose Debian kernel has CAN, CAN_RAW and vcan,
# for hosts whose own kernel has no CAN. The guest sees the host's root file system read-only,
# has vcan0 up, fresh tmpfs on /tmp, /run and /dev/shm, /proc /sys /dev mounted, a normal PATH,
# and starts the command in the caller's working directory, with AUV_IN_VCAN_GUEST=1 set.
#
# Usage: run-in-guest.sh [options] [--] COMMAND [ARGS...]
#        run-in-guest.sh --shell [options]         interactive bash in the guest (Ctrl-A X quits)
# Options:
#   --timeout S      kill the guest after S seconds (default $AUV_GUEST_TIMEOUT_S or 900)
#   --vcan "A B"     vcan interfaces to create and raise (default "vcan0")
#   --rw DIR         share host directory DIR read-write at the same path (repeatable); a
#                    working directory or path argument below /tmp is shared this way by itself
#   --env NAME=VAL   set NAME in the command's environment (repeatable); GTEST_* and AUV_*
#                    variables of the caller are passed through as well
#   --verbose        also stream the boot log (BIOS, kernel, init) instead of only the command's
#   --smp N          guest CPUs (default 1; the build machines have 2 cores shared by all jobs)
#   --arch A         x86_64 (default: the host's own binaries, its root file system as the guest's),
#                    aarch64 or armhf: a guest of that architecture (qemu-system-aarch64 / -arm,
#                    TCG) for the processor-in-the-loop runs of the cross-built binaries
#                    (docs/deploy.md, "Processor in the loop"). Its userland is the initramfs
#                    (the target's busybox sh and tools, candump, canplayer, cansend, cangen); the
#                    host's root is read-only at /host and its top-level directories (/work,
#                    /home, ...) at their own paths, so COMMAND is a busybox sh command line
#                    running the target's binaries by their host paths.
# Exit status: the command's own status; 124 when the guest timed out; 125 when the guest could
# not run it (missing kernel cache, module load or mount failure, kernel panic). Each failure of
# the harness prints one "run-in-guest: ..." line naming the cause.
# The guest kernel comes from toolchain/fetch-vcan-kernel.sh (run by toolchain/setup-host.sh),
# cached in $AUV_VCAN_GUEST_CACHE (default /var/cache/auv-vcan-guest); the aarch64 and armhf
# guests' kernels and userlands from toolchain/fetch-pil-guest.sh (setup-host.sh --cross), in
# its pil-arm64/ and pil-armhf/.
set -euo pipefail

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
repo="$(cd "$here/../../.." && pwd)"
cache_dir="${AUV_VCAN_GUEST_CACHE:-/var/cache/auv-vcan-guest}"
timeout_s="${AUV_GUEST_TIMEOUT_S:-900}"
vcan_ifs="vcan0"
mode=run
verbose=0
smp=1
arch=x86_64
rw_dirs=()
extra_env=()

die() { echo "run-in-guest: $*" >&2; exit 125; }

while [ $# -gt 0 ]; do
  case "$1" in
    --timeout) timeout_s="${2:?--timeout needs seconds}"; shift 2 ;;
    --vcan) vcan_ifs="${2?--vcan needs interface names}"; shift 2 ;;
    --rw) rw_dirs+=("$(cd "${2:?--rw needs a directory}" && pwd)") || die "--rw $2: no such directory"; shift 2 ;;
    --env) [[ "${2:-}" == [A-Za-z_]*=* ]] || die "--env needs NAME=VALUE, got '${2:-}'"
           extra_env+=("$2"); shift 2 ;;
    --verbose) verbose=1; shift ;;
    --smp) smp="${2:?--smp needs a CPU count}"; shift 2 ;;
    --arch) arch="${2:?--arch needs x86_64, aarch64 or armhf}"; shift 2 ;;
    --shell) mode=shell; shift ;;
    -h|--help) sed -n '2,32p' "$0"; exit 0 ;;
    --) shift; break ;;
    -*) die "unknown option '$1' (try --help)" ;;
    *) break ;;
  esac
done
[[ "$timeout_s" =~ ^[0-9]+$ && "$timeout_s" -gt 0 ]] || die "--timeout must be a positive integer, got '$timeout_s'"
[[ "$smp" =~ ^[1-9][0-9]*$ ]] || die "--smp must be a positive integer, got '$smp'"
if [ "$mode" = run ] && [ $# -eq 0 ]; then die "no command given (try --help)"; fi
for ifname in $vcan_ifs; do
  [[ "$ifname" =~ ^[A-Za-z0-9_.-]{1,15}$ ]] || die "bad interface name '$ifname'"
done

case "$arch" in
  x86_64)
    kernel_dir="$cache_dir/current"
    setup_hint="run 'sudo $repo/toolchain/setup-host.sh' (or '$repo/toolchain/fetch-vcan-kernel.sh')"
    qemu="qemu-system-x86_64"
    qemu_machine=(-machine q35 -accel tcg -cpu max)
    console=ttyS0 ;;
  aarch64|armhf)
    if [ "$arch" = aarch64 ]; then debarch=arm64; else debarch=armhf; fi
    kernel_dir="$cache_dir/pil-$debarch/current"
    setup_hint="run 'sudo $repo/toolchain/setup-host.sh --cross' (or '$repo/toolchain/fetch-pil-guest.sh $arch')"
    # The CPUs of the vehicle computers docs/deploy.md names (Raspberry Pi 4: Cortex-A72; an
    # ARMv7-A board: Cortex-A15). -cpu max would add pointer authentication, slow under TCG.
    if [ "$arch" = aarch64 ]; then
      qemu="qemu-system-aarch64"
      qemu_machine=(-machine virt -accel tcg -cpu cortex-a72)
    else
      qemu="qemu-system-arm"
      qemu_machine=(-machine "virt,highmem=off" -accel tcg -cpu cortex-a15)
    fi
    console=ttyAMA0
    [ -x "$kernel_dir/userland/bin/busybox" ] ||
      die "no $arch guest userland in $kernel_dir/userland; $setup_hint" ;;
  *) die "--arch must be x86_64, aarch64 or armhf, got '$arch'" ;;
esac
[ -s "$kernel_dir/vmlinuz" ] && [ -s "$kernel_dir/modules/load-order" ] ||
  die "no guest kernel in $kernel_dir; $setup_hint"
while read -r m; do
  [ -s "$kernel_dir/modules/$m.ko" ] || die "guest kernel cache incomplete ($m.ko missing in $kernel_dir/modules); $setup_hint"
done < "$kernel_dir/modules/load-order"
command -v "$qemu" >/dev/null || die "$qemu not found; $setup_hint"
busybox="$(command -v busybox)" || die "busybox not found; $setup_hint"
! ldd "$busybox" >/dev/null 2>&1 ||
  die "$busybox is not statically linked (install busybox-static); $setup_hint"

# The guest gives /tmp a fresh tmpfs, so a checkout or build below the host's /tmp (CI may clone
# there) would vanish: share the top-level folder below /tmp that holds the working directory or
# any path argument read-write at the same path. /run, /dev, /proc and /sys stay the guest's own.
share_tmp_path() {
  local top
  case "$1" in
    /tmp/?*) local rest="${1#/tmp/}"; top="/tmp/${rest%%/*}" ;;
    *) return 0 ;;
  esac
  [ -d "$top" ] || return 0
  local d
  for d in "${rw_dirs[@]}"; do [ "$d" = "$top" ] && return 0; done
  rw_dirs+=("$top")
}
case "$PWD/" in
  /run/*|/dev/shm/*|/proc/*|/sys/*|/dev/*)
    die "working directory $PWD is not visible in the guest (its /run, /dev, /proc, /sys are its own); run from a directory elsewhere" ;;
esac
share_tmp_path "$PWD"
for arg in "$@"; do
  case "$arg" in /tmp/?*) share_tmp_path "$arg" ;; esac
done

work="$(mktemp -d "${TMPDIR:-/tmp}/auv-guest.XXXXXX")"
qemu_pid=""
cleanup() {
  if [ -n "$qemu_pid" ]; then kill "$qemu_pid" 2>/dev/null || true; fi
  rm -rf "$work"
}
trap cleanup EXIT
trap 'echo "run-in-guest: interrupted, stopping the guest" >&2; exit 130' INT TERM

# initramfs: static busybox, the init script and the modules, nothing else; for a target
# architecture, its userland (busybox, can-utils, loader, libc) in place of the host's busybox.
mkdir -p "$work/initrd/bin" "$work/initrd/modules" "$work/job"
if [ "$arch" = x86_64 ]; then
  cp "$busybox" "$work/initrd/bin/busybox"
  cp "$here/init" "$work/initrd/init"
else
  cp -a "$kernel_dir/userland/." "$work/initrd/"
  cp "$here/init-target" "$work/initrd/init"
fi
chmod 755 "$work/initrd/init"
cp "$kernel_dir/modules/"*.ko "$kernel_dir/modules/load-order" "$work/initrd/modules/"
(cd "$work/initrd" && find . | "$busybox" cpio -o -H newc 2>/dev/null | gzip -1 > "$work/initrd.gz")

nonce="$(od -An -N8 -tx1 /dev/urandom | tr -d ' \n')"
{
  printf 'AUV_GUEST_MODE=%s\n' "$mode"
  printf 'AUV_GUEST_NONCE=%s\n' "$nonce"
  printf 'AUV_GUEST_VCAN=%q\n' "$vcan_ifs"
  printf 'AUV_GUEST_TERM=%q\n' "${TERM:-vt100}"
  printf 'AUV_GUEST_RW=%d\n' "${#rw_dirs[@]}"
  for i in "${!rw_dirs[@]}"; do printf 'AUV_GUEST_RW_%d=%q\n' "$((i + 1))" "${rw_dirs[$i]}"; done
} > "$work/job/config"
{
  echo "# Generated by run-in-guest.sh; runs in the guest under /bin/bash (x86_64, in the chroot) or busybox sh."
  echo "export AUV_IN_VCAN_GUEST=1"
  while IFS='=' read -r name _; do
    case "$name" in GTEST_*|AUV_*) printf 'export %s=%q\n' "$name" "${!name}" ;; esac
  done < <(env)
  for kv in "${extra_env[@]}"; do printf 'export %s=%q\n' "${kv%%=*}" "${kv#*=}"; done
  printf 'cd %q || { echo "run-in-guest: cannot enter %q in the guest" >&2; exit 125; }\n' "$PWD" "$PWD"
  if [ "$mode" = shell ]; then
    echo 'echo "vcan guest: $(uname -r), interfaces: $(ls /sys/class/net | tr "\n" " ")(Ctrl-A X powers off)"'
    if [ "$arch" = x86_64 ]; then echo 'exec /bin/bash -i'; else echo 'exec /bin/sh -i'; fi
  else
    printf 'exec'; printf ' %q' "$@"; printf '\n'
  fi
} > "$work/job/cmd.sh"

qemu_args=("${qemu_machine[@]}" -smp "$smp" -m 1024 -nographic -no-reboot
           -nic none -kernel "$kernel_dir/vmlinuz" -initrd "$work/initrd.gz"
           -append "console=$console quiet panic=-1"
           -virtfs "local,path=/,mount_tag=host,security_model=none,readonly=on,multidevs=remap"
           -virtfs "local,path=$work/job,mount_tag=job,security_model=none,multidevs=remap")
for i in "${!rw_dirs[@]}"; do
  qemu_args+=(-virtfs "local,path=${rw_dirs[$i]},mount_tag=rw$((i + 1)),security_model=none,multidevs=remap")
done

if [ "$mode" = shell ]; then
  [ -t 0 ] || die "--shell needs a terminal on stdin"
  "$qemu" "${qemu_args[@]}" || true
  [ -s "$work/job/rc" ] || die "guest ended without an exit status (see the console output above)"
  exit "$(cat "$work/job/rc")"
fi

# The command's lines (between the nonce markers) go to stdout as they arrive; the whole console
# log is kept and its tail shown only when the guest fails.
start_s=$(date +%s.%N)
mkfifo "$work/console"
awk -v verbose="$verbose" -v begin="AUV-GUEST-BEGIN-$nonce" -v end="AUV-GUEST-END-$nonce" \
    -v boot_log="$work/boot.log" '
  { sub(/\r$/, ""); print > boot_log; fflush(boot_log) }
  index($0, begin) { inside = 1; next }
  index($0, end)   { inside = 0; next }
  inside || verbose { print; fflush() }' < "$work/console" &
awk_pid=$!
timeout -k 5 "$timeout_s" "$qemu" "${qemu_args[@]}" </dev/null 2>"$work/qemu.stderr" \
  > "$work/console" &
qemu_pid=$!
set +e
wait "$qemu_pid"
qemu_rc=$?
set -e
qemu_pid=""
wait "$awk_pid" || true
elapsed_s=$(awk -v a="$start_s" -v b="$(date +%s.%N)" 'BEGIN { printf "%.1f", b - a }')

show_boot_log() {
  if [ -s "$work/boot.log" ]; then
    echo "run-in-guest: last lines of the guest console:" >&2
    tail -n 30 "$work/boot.log" | sed 's/\x1b\[[0-9;?]*[A-Za-z]//g; s/\x1bc//g; s/^/  | /' >&2
  fi
  if [ -s "$work/qemu.stderr" ]; then
    echo "run-in-guest: qemu stderr:" >&2
    sed 's/^/  | /' "$work/qemu.stderr" >&2
  fi
}

if [ "$qemu_rc" -eq 124 ] || [ "$qemu_rc" -eq 137 ]; then
  echo "run-in-guest: guest did not finish within ${timeout_s} s (command hung or guest stuck); killed it" >&2
  show_boot_log
  exit 124
fi
if [ -s "$work/job/rc" ]; then
  rc="$(cat "$work/job/rc")"
  [[ "$rc" =~ ^[0-9]+$ ]] || die "guest wrote a malformed exit status '$rc'"
  [ "$verbose" -eq 0 ] || echo "run-in-guest: command exited with $rc, guest ran ${elapsed_s} s" >&2
  exit "$rc"
fi
if grep -q 'Kernel panic' "$work/boot.log" 2>/dev/null; then
  echo "run-in-guest: guest kernel panicked before the command finished" >&2
elif grep -q '^AUV-GUEST-FAIL: ' "$work/boot.log" 2>/dev/null; then
  echo "run-in-guest: guest set-up failed: $(sed -n 's/^AUV-GUEST-FAIL: //p' "$work/boot.log" | head -n 1)" >&2
else
  echo "run-in-guest: guest ended (qemu status $qemu_rc) without reporting the command's exit status" >&2
fi
show_boot_log
exit 125
