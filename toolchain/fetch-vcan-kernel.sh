#!/usr/bin/env bash
# Fetches the Debian kernel the vcan QEMU guest boots (tests/vcan/guest/run-in-guest.sh) and
# unpacks the kernel image plus the 14 modules the guest loads into a cache directory:
#   <cache>/<kernel-version>/vmlinuz
#   <cache>/<kernel-version>/modules/<name>.ko     (uncompressed, in the guest's load order)
#   <cache>/current -> <kernel-version>
# Idempotent: a complete cache entry is kept as is. Needs apt (apt-get download, no install) and
# network access to the Debian mirror; root only if the cache directory needs it.
# Usage: fetch-vcan-kernel.sh [--cache-dir DIR] [--package linux-image-X-amd64] [--force]
#   DIR defaults to $AUV_VCAN_GUEST_CACHE or /var/cache/auv-vcan-guest.
#   The package defaults to what linux-image-amd64 depends on (apt-cache depends).
set -euo pipefail

cache_dir="${AUV_VCAN_GUEST_CACHE:-/var/cache/auv-vcan-guest}"
package=""
force=0
while [ $# -gt 0 ]; do
  case "$1" in
    --cache-dir) cache_dir="${2:?--cache-dir needs a directory}"; shift 2 ;;
    --package) package="${2:?--package needs a package name}"; shift 2 ;;
    --force) force=1; shift ;;
    -h|--help) sed -n '2,12p' "$0"; exit 0 ;;
    *) echo "fetch-vcan-kernel.sh: unknown option '$1' (try --help)" >&2; exit 2 ;;
  esac
done

# The guest's module load order; each name is searched under lib/modules/<version>/kernel/.
modules=(virtio_ring virtio virtio_pci_modern_dev virtio_pci_legacy_dev virtio_pci
         9pnet 9pnet_virtio netfs fscache 9p can can-raw can-dev vcan)

die() { echo "fetch-vcan-kernel.sh: $*" >&2; exit 1; }

resolve_package() {
  apt-cache depends linux-image-amd64 2>/dev/null |
    sed -n 's/^ *Depends: \(linux-image-[0-9][^ ]*-amd64\)$/\1/p' | head -n 1
}
package_given=1
if [ -z "$package" ]; then
  package_given=0
  package="$(resolve_package)"
  if [ -z "$package" ] && [ "$(id -u)" -eq 0 ]; then apt-get update -qq; package="$(resolve_package)"; fi
  [ -n "$package" ] || die "cannot resolve linux-image-amd64 to a versioned kernel package" \
                           "(apt-cache depends linux-image-amd64 printed no linux-image-*-amd64;" \
                           "run apt-get update, or pass --package linux-image-X-amd64)"
fi
version="${package#linux-image-}"
entry="$cache_dir/$version"

complete() {
  [ -s "$entry/vmlinuz" ] || return 1
  local m
  for m in "${modules[@]}"; do [ -s "$entry/modules/$m.ko" ] || return 1; done
  return 0
}

if [ "$force" -eq 0 ] && complete; then
  ln -sfn "$version" "$cache_dir/current"
  echo "fetch-vcan-kernel.sh: $entry already complete"
  exit 0
fi

mkdir -p "$cache_dir" || die "cannot create $cache_dir (run as root, or pass --cache-dir)"
work="$(mktemp -d "$cache_dir/.fetch.XXXXXX")"
chmod 755 "$work"  # apt-get download drops to the _apt user when it can
trap 'rm -rf "$work"' EXIT

echo "fetch-vcan-kernel.sh: downloading $package"
if ! (cd "$work" && apt-get download -q "$package"); then
  # Stale package lists name a kernel the mirror no longer has: refresh once and re-resolve.
  [ "$(id -u)" -eq 0 ] || die "apt-get download $package failed (as root, apt-get update first)"
  apt-get update -qq
  if [ "$package_given" -eq 0 ]; then
    package="$(resolve_package)"
    version="${package#linux-image-}"
    entry="$cache_dir/$version"
  fi
  (cd "$work" && apt-get download -q "$package") || die "apt-get download $package failed"
fi
deb="$(ls "$work"/*.deb)"

# Only the image and the needed module directories are unpacked (the full package is ~400 MB).
dpkg-deb --fsys-tarfile "$deb" |
  tar -x -C "$work" --wildcards --no-anchored \
      "boot/vmlinuz-$version" \
      "lib/modules/$version/kernel/drivers/virtio/*" \
      "lib/modules/$version/kernel/net/9p/*" \
      "lib/modules/$version/kernel/fs/9p/*" \
      "lib/modules/$version/kernel/fs/netfs/*" \
      "lib/modules/$version/kernel/fs/fscache/*" \
      "lib/modules/$version/kernel/net/can/*" \
      "lib/modules/$version/kernel/drivers/net/can/*" ||
  die "unpacking $deb failed"

mkdir -p "$work/out/modules"
cp "$work/boot/vmlinuz-$version" "$work/out/vmlinuz"
for m in "${modules[@]}"; do
  src="$(find "$work/lib/modules/$version/kernel" -name "$m.ko*" | head -n 1)"
  [ -n "$src" ] || die "module $m not found in $package (is CONFIG for it =m in this kernel?)"
  case "$src" in
    *.ko) cp "$src" "$work/out/modules/$m.ko" ;;
    *.ko.xz) xz -dc "$src" > "$work/out/modules/$m.ko" ;;
    *.ko.zst) zstd -qdc "$src" > "$work/out/modules/$m.ko" ;;
    *.ko.gz) gzip -dc "$src" > "$work/out/modules/$m.ko" ;;
    *) die "unknown module format $src" ;;
  esac
done
printf '%s\n' "${modules[@]}" > "$work/out/modules/load-order"
echo "$package" > "$work/out/package"

rm -rf "$entry"
mv "$work/out" "$entry"
ln -sfn "$version" "$cache_dir/current"
echo "fetch-vcan-kernel.sh: kernel $version ready in $entry"
