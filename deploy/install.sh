#!/bin/sh
# Installs wmr-firmware and its systemd unit on the robot (run as root on the robot):
#   sudo ./install.sh [--networkd] [PATH/TO/wmr-firmware]
# --networkd also installs 80-can0.network (can0 at 500 kbit/s at boot via systemd-networkd).
# Keeps an existing /etc/wmr/wmr-firmware.env. DESTDIR=/some/dir installs into a staging tree
# (no systemctl then). Does not start anything: see README.md (enable, start, status).
set -eu
here=$(cd "$(dirname "$0")" && pwd)
root=${DESTDIR:-}
networkd=no
if [ "${1:-}" = "--networkd" ]; then
  networkd=yes
  shift
fi
bin=${1:-$here/wmr-firmware}
[ -x "$bin" ] || { echo "install.sh: no executable $bin (build: cmake --build --preset aarch64-static --target wmr-firmware)" >&2; exit 2; }

install -D -m 0755 "$bin" "$root/usr/local/bin/wmr-firmware"
install -D -m 0644 "$here/wmr-firmware.service" "$root/etc/systemd/system/wmr-firmware.service"
if [ -e "$root/etc/wmr/wmr-firmware.env" ]; then
  echo "install.sh: keeping $root/etc/wmr/wmr-firmware.env (template: $here/wmr-firmware.env)"
else
  install -D -m 0644 "$here/wmr-firmware.env" "$root/etc/wmr/wmr-firmware.env"
fi
install -D -m 0644 "$here/README.md" "$root/usr/local/share/doc/wmr/deploy-README.md"
if [ "$networkd" = yes ]; then
  install -D -m 0644 "$here/80-can0.network" "$root/etc/systemd/network/80-can0.network"
fi
if [ -z "$root" ]; then
  systemctl daemon-reload
  if [ "$networkd" = yes ]; then
    systemctl enable --now systemd-networkd
  fi
fi
echo "install.sh: installed; next: systemctl enable --now wmr-firmware && systemctl status wmr-firmware"
