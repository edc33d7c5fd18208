#!/usr/bin/env bash
# Installs auv-fw on the vehicle computer (run there, as root), from a directory holding the
# cross-built binary and these deployment files:
#   auv-fw                -> /usr/local/bin/auv-fw
#   auv-fw.toml           -> /etc/auv/auv-fw.toml   (only if absent: a tuned config is never
#                                                    overwritten; the new one goes to .new)
#   auv-fw.service, auv-can0.service -> /etc/systemd/system/
#   deploy.md             -> /usr/local/share/doc/auv/deploy.md (the units' Documentation=)
# Creates the system user "auv" (no login, no home) the service runs as, reloads systemd and
# enables both units. It does not start them: start auv-fw by hand the first time
# (systemctl start auv-fw) after the bench checks in docs/deploy.md.
# Usage: sudo ./install.sh [DIR]      (DIR defaults to this script's directory)
set -euo pipefail

src="${1:-$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)}"
die() { echo "install.sh: $*" >&2; exit 1; }
[ "$(id -u)" -eq 0 ] || die "run as root (sudo $0)"
for f in auv-fw auv-fw.toml auv-fw.service auv-can0.service; do
  [ -f "$src/$f" ] || die "$src/$f missing (see docs/deploy.md, 'Install on the vehicle computer')"
done

machine="$(uname -m)"
elf_machine="$(od -An -j18 -N2 -tu2 "$src/auv-fw" | tr -d ' ')"
case "$machine:$elf_machine" in
  aarch64:183|armv7l:40|armv8l:40|x86_64:62) ;;
  *) die "auv-fw was built for ELF machine $elf_machine, this computer is $machine (wrong preset?)" ;;
esac

install -D -m 0755 "$src/auv-fw" /usr/local/bin/auv-fw
install -d -m 0755 /etc/auv
if [ -e /etc/auv/auv-fw.toml ]; then
  install -m 0644 "$src/auv-fw.toml" /etc/auv/auv-fw.toml.new
  echo "install.sh: kept /etc/auv/auv-fw.toml; the shipped one is /etc/auv/auv-fw.toml.new (diff them)"
else
  install -m 0644 "$src/auv-fw.toml" /etc/auv/auv-fw.toml
fi
install -m 0644 "$src/auv-fw.service" "$src/auv-can0.service" /etc/systemd/system/
if [ -f "$src/deploy.md" ]; then install -D -m 0644 "$src/deploy.md" /usr/local/share/doc/auv/deploy.md; fi
id auv >/dev/null 2>&1 || useradd --system --no-create-home --shell /usr/sbin/nologin auv
systemctl daemon-reload
systemctl enable auv-can0.service auv-fw.service
echo "install.sh: installed $(/usr/local/bin/auv-fw --version 2>/dev/null || echo auv-fw); not started."
echo "install.sh: next: systemctl start auv-can0 && ip -details link show can0; then the bench checks."
