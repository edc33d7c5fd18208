#!/usr/bin/env bash
# Installs every Debian 12 package the host build, the main job and the test suite need.
# Idempotent; run as root (or through sudo). Options:
#   --cross           also install the aarch64 and armhf cross compilers, qemu-user (cross builds,
#                     toolchain/cross-check.sh) and qemu-system-arm, and fetch the aarch64 and armhf
#                     guests' kernels and userlands (toolchain/fetch-pil-guest.sh, ~110 MB download,
#                     20 MB kept) that the processor-in-the-loop tests boot (docs/deploy.md)
#   --no-vcan-kernel  skip fetching the vcan guest kernel (toolchain/fetch-vcan-kernel.sh, ~70 MB
#                     download, 9 MB kept in /var/cache/auv-vcan-guest) that the vcan tests boot
set -euo pipefail

want_cross=0
want_vcan_kernel=1
for arg in "$@"; do
  case "$arg" in
    --cross) want_cross=1 ;;
    --no-vcan-kernel) want_vcan_kernel=0 ;;
    -h|--help) sed -n '2,10p' "$0"; exit 0 ;;
    *) echo "setup-host.sh: unknown option '$arg' (try --help)" >&2; exit 2 ;;
  esac
done

if [ "$(id -u)" -ne 0 ]; then
  if command -v sudo >/dev/null 2>&1; then exec sudo "$0" "$@"; fi
  echo "setup-host.sh: must run as root (apt-get install)" >&2; exit 1
fi

packages=(
  build-essential cmake g++ git pkg-config
  libeigen3-dev libgtest-dev libgmock-dev libbenchmark-dev
  libtomlplusplus-dev libcli11-dev
  python3 python3-matplotlib python3-numpy python3-can python3-canmatrix python3-cvxopt
  can-utils iproute2
  qemu-system-x86 busybox-static cpio gzip xz-utils
  valgrind clang-format parallel
  # a single-node Slurm cluster for the sweep-array test (ctest -L cluster, tests/sim/slurm_sweep.sh)
  slurm-wlm munge
  # clang 22 (Debian 12 ships it in bookworm-security, part of a default install's sources):
  # libFuzzer, ASan/UBSan and RealtimeSanitizer runtimes for the fuzz and rtsan presets;
  # llvm-22 for llvm-symbolizer (sanitizer reports with file:line)
  clang-22 libclang-rt-22-dev llvm-22
  # static analysis in CI (toolchain/lint.sh): clang-tidy 22 with the checked-in .clang-tidy,
  # cppcheck, pyflakes for the Python
  clang-tidy-22 cppcheck pyflakes3
  # CI's compile cache (.ci/run; docs/testing.md, "How long CI takes")
  ccache
)
if [ "$want_cross" -eq 1 ]; then
  packages+=(g++-aarch64-linux-gnu g++-arm-linux-gnueabihf qemu-user qemu-system-arm)
fi

missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ "${#missing[@]}" -gt 0 ]; then
  echo "setup-host.sh: installing ${missing[*]}"
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq
  apt-get install -y -qq --no-install-recommends "${missing[@]}"
else
  echo "setup-host.sh: all ${#packages[@]} packages present"
fi

if [ "$want_vcan_kernel" -eq 1 ]; then
  "$(dirname "$0")/fetch-vcan-kernel.sh"
  if [ "$want_cross" -eq 1 ]; then
    "$(dirname "$0")/fetch-pil-guest.sh" aarch64 armhf
  fi
fi

# matplotlib builds its font list on first use, which took 150-209 s for the first live auv-plot
# in the emulated vcan guest. Build it now in a shared cache (auv-plot copies it into a user's
# empty matplotlib cache: tools/can/auv_plot.py, seed_font_cache) and for the invoking user.
mpl_shared=/var/cache/auv/matplotlib
install -d -m 0755 "$mpl_shared"
MPLCONFIGDIR="$mpl_shared" MPLBACKEND=Agg /usr/bin/python3 -c 'import matplotlib.font_manager' &&
  chmod -R a+rX "$mpl_shared" && echo "setup-host.sh: matplotlib font cache in $mpl_shared"
if [ -n "${SUDO_USER:-}" ] && [ "$SUDO_USER" != root ]; then
  sudo -u "$SUDO_USER" -H env MPLBACKEND=Agg /usr/bin/python3 -c 'import matplotlib.font_manager' ||
    echo "setup-host.sh: could not build $SUDO_USER's matplotlib font cache (auv-plot will)" >&2
fi
