#!/usr/bin/env bash
# Fetches what the processor-in-the-loop guests boot (tests/vcan/guest/run-in-guest.sh --arch
# aarch64|armhf, docs/deploy.md "Processor in the loop"): a Debian kernel of the target's
# architecture with CAN, CAN_RAW, vcan and 9p as modules, and a minimal userland of that
# architecture (busybox-static, can-utils and the glibc loader and libc that can-utils needs).
# Nothing is installed: the .deb files are unpacked into a cache directory:
#   <cache>/pil-<debarch>/<kernel-version>/vmlinuz
#   <cache>/pil-<debarch>/<kernel-version>/modules/<name>.ko, modules/load-order (dependencies first)
#   <cache>/pil-<debarch>/<kernel-version>/userland/{bin,lib}/...  (copied into the initramfs)
#   <cache>/pil-<debarch>/current -> <kernel-version>
# The host's apt configuration is not changed: the target architecture's package lists are read
# into a private, temporary apt state directory (Debian's own mirror, the host's sources).
# Idempotent: a complete cache entry is kept as is (without reading any package list). Root only if the cache directory needs it.
# Usage: fetch-pil-guest.sh [--cache-dir DIR] [--force] ARCH...     ARCH: aarch64 | armhf
#   DIR defaults to $AUV_VCAN_GUEST_CACHE or /var/cache/auv-vcan-guest.
set -euo pipefail

cache_dir="${AUV_VCAN_GUEST_CACHE:-/var/cache/auv-vcan-guest}"
force=0
arches=()
while [ $# -gt 0 ]; do
  case "$1" in
    --cache-dir) cache_dir="${2:?--cache-dir needs a directory}"; shift 2 ;;
    --force) force=1; shift ;;
    -h|--help) sed -n '2,16p' "$0"; exit 0 ;;
    aarch64|armhf) arches+=("$1"); shift ;;
    *) echo "fetch-pil-guest.sh: unknown argument '$1' (try --help)" >&2; exit 2 ;;
  esac
done
[ "${#arches[@]}" -gt 0 ] || arches=(aarch64)

die() { echo "fetch-pil-guest.sh: $*" >&2; exit 1; }

# The modules the guest needs; their dependencies (the .ko's own "depends=" field) are loaded
# first. A module built into the kernel (modules.builtin) is skipped.
wanted_modules=(virtio_mmio virtio_pci 9pnet_virtio 9p can-raw vcan)
# The can-utils the guest scripts use.
can_tools=(candump canplayer cansend cangen)

fetch_one() {
  local arch="$1" debarch kflavour loader
  case "$arch" in
    aarch64) debarch=arm64; kflavour=arm64; loader=ld-linux-aarch64.so.1 ;;
    armhf) debarch=armhf; kflavour=armmp; loader=ld-linux-armhf.so.3 ;;
  esac
  local base="$cache_dir/pil-$debarch"
  complete() {  # ENTRY
    [ -s "$1/vmlinuz" ] && [ -s "$1/modules/load-order" ] && [ -x "$1/userland/bin/busybox" ] &&
      [ -x "$1/userland/bin/canplayer" ]
  }
  # A complete entry is kept without reading the package lists (--force fetches the newest).
  if [ "$force" -eq 0 ] && complete "$base/current"; then
    echo "fetch-pil-guest.sh: $arch guest $(readlink "$base/current") already complete in $base"
    return 0
  fi
  mkdir -p "$base" || die "cannot create $base (run as root, or pass --cache-dir)"
  local work
  work="$(mktemp -d "$base/.fetch.XXXXXX")"
  chmod 755 "$work"  # apt-get download drops to the _apt user when it can
  # shellcheck disable=SC2064
  trap "rm -rf '$work'" RETURN EXIT

  # A private apt state for the target architecture: its package lists only, in $work.
  mkdir -p "$work/apt/lists/partial" "$work/apt/cache/archives/partial" "$work/deb"
  : >"$work/apt/status"
  chmod -R 777 "$work/apt" "$work/deb"
  local apt_opts=(-o "Dir::State::Lists=$work/apt/lists" -o "Dir::Cache=$work/apt/cache"
                  -o "Dir::State::status=$work/apt/status" -o "APT::Architecture=$debarch"
                  -o "APT::Architectures::=$debarch" -o "Debug::NoLocking=1")
  echo "fetch-pil-guest.sh: reading the $debarch package lists (private apt state)"
  apt-get "${apt_opts[@]}" update -qq || die "apt-get update for $debarch failed"
  local package
  package="$(apt-cache "${apt_opts[@]}" depends "linux-image-$kflavour" 2>/dev/null |
             sed -n "s/^ *Depends: \(linux-image-[0-9][^ ]*-$kflavour\)\$/\1/p" | head -n 1)"
  [ -n "$package" ] || die "cannot resolve linux-image-$kflavour ($debarch) to a versioned kernel package"
  local version="${package#linux-image-}"
  local entry="$base/$version"
  if [ "$force" -eq 0 ] && complete "$entry"; then
    ln -sfn "$version" "$base/current"
    echo "fetch-pil-guest.sh: $entry already complete"
    return 0
  fi
  echo "fetch-pil-guest.sh: downloading $package busybox-static can-utils libc6 ($debarch)"
  (cd "$work/deb" && apt-get "${apt_opts[@]}" download -q "$package:$debarch" "busybox-static:$debarch" \
                      "can-utils:$debarch" "libc6:$debarch") || die "apt-get download for $debarch failed"

  # Kernel: the image, modules.builtin and the module directories the guest can need.
  mkdir -p "$work/k"
  dpkg-deb --fsys-tarfile "$work"/deb/linux-image-*.deb |
    tar -x -C "$work/k" --wildcards --no-anchored \
        "boot/vmlinuz-$version" "lib/modules/$version/modules.builtin" \
        "lib/modules/$version/kernel/drivers/virtio/*" \
        "lib/modules/$version/kernel/net/9p/*" "lib/modules/$version/kernel/fs/9p/*" \
        "lib/modules/$version/kernel/fs/netfs/*" "lib/modules/$version/kernel/fs/fscache/*" \
        "lib/modules/$version/kernel/net/can/*" "lib/modules/$version/kernel/drivers/net/can/*" ||
    die "unpacking the $package .deb failed"
  local kdir="$work/k/lib/modules/$version/kernel"
  mkdir -p "$work/out/modules" "$work/out/userland/bin" "$work/out/userland/lib"
  cp "$work/k/boot/vmlinuz-$version" "$work/out/vmlinuz"
  : >"$work/out/modules/load-order"
  add_module() {  # NAME: its dependencies first, then itself, each once
    local m="$1" src dep
    grep -qx "$m" "$work/out/modules/load-order" && return 0
    src="$(find "$kdir" -name "$m.ko*" | head -n 1)"
    if [ -z "$src" ]; then
      grep -q "/$m.ko" "$work/k/lib/modules/$version/modules.builtin" && return 0
      die "module $m neither in $package nor built in"
    fi
    case "$src" in
      *.ko) cp "$src" "$work/out/modules/$m.ko" ;;
      *.ko.xz) xz -dc "$src" >"$work/out/modules/$m.ko" ;;
      *.ko.zst) zstd -qdc "$src" >"$work/out/modules/$m.ko" ;;
      *) die "unknown module format $src" ;;
    esac
    for dep in $(strings "$work/out/modules/$m.ko" | sed -n 's/^depends=//p' | tr ',' ' '); do
      add_module "$dep"
    done
    echo "$m" >>"$work/out/modules/load-order"
  }
  local m
  for m in "${wanted_modules[@]}"; do add_module "$m"; done

  # Userland: busybox (static), can-utils and the loader and libc they link.
  mkdir -p "$work/u"
  local deb
  for deb in "$work"/deb/busybox-static_*.deb "$work"/deb/can-utils_*.deb "$work"/deb/libc6_*.deb; do
    dpkg-deb -x "$deb" "$work/u"
  done
  cp "$work/u/bin/busybox" "$work/out/userland/bin/busybox"
  local t
  for t in "${can_tools[@]}"; do cp "$work/u/usr/bin/$t" "$work/out/userland/bin/$t"; done
  local triple_dir
  triple_dir="$(cd "$work/u/lib" && ls -d ./*-linux-gnu* | head -n 1)"
  mkdir -p "$work/out/userland/lib/$triple_dir"
  cp "$work/u/lib/$triple_dir/$loader" "$work/u/lib/$triple_dir/libc.so.6" "$work/out/userland/lib/$triple_dir/"
  ln -s "${triple_dir#./}/$loader" "$work/out/userland/lib/$loader"
  echo "$package" >"$work/out/package"

  rm -rf "$entry"
  mv "$work/out" "$entry"
  ln -sfn "$version" "$base/current"
  echo "fetch-pil-guest.sh: $arch guest ($package, $(wc -l <"$entry/modules/load-order") modules, busybox, ${can_tools[*]}) ready in $entry"
}

for a in "${arches[@]}"; do fetch_one "$a"; done
