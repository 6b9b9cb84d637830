#!/bin/sh
# Installs wmr-firmware, its configuration and its systemd unit on the robot (run as root on the robot):
#   sudo ./install.sh [--networkd] [--root DIR] [--config FILE] [PATH/TO/wmr-firmware]
# Installs the binary (/usr/local/bin/wmr-firmware), the robot's configuration (/etc/wmr/robot.ini, from
# FILE, default robot.ini beside this script) with its waypoint file if it names one ([trajectory]
# waypoint_file, copied from FILE's folder), the settings /etc/wmr/wmr-firmware.env (an existing one is
# kept), the unit, and the CAN bring-up (/usr/local/lib/wmr: can-up.sh with 80-can0.network and 80-can0.link).
# Then it runs `wmr-firmware --config /etc/wmr/robot.ini --check-config` with the installed files and
# stops if the configuration is bad; only then does it enable the unit (systemctl, if present and the
# root is /). It starts nothing. --networkd also installs 80-can0.network and 80-can0.link into
# /etc/systemd/network (can0 up at boot via systemd-networkd) and enables systemd-networkd.
# --root DIR (or DESTDIR=DIR) installs into DIR as the root (a staging tree, a test); no systemctl then.
# WMR_INSTALL_EXEC=qemu-aarch64 runs the check through a user-mode emulator (a cross staging tree).
set -eu
here=$(cd "$(dirname "$0")" && pwd)
root=${DESTDIR:-}
networkd=no
config=$here/robot.ini
config_given=no
while [ $# -gt 0 ]; do
  case $1 in
    --networkd) networkd=yes; shift ;;
    --root) [ $# -ge 2 ] || { echo "install.sh: --root needs a directory" >&2; exit 2; }; root=$2; shift 2 ;;
    --config) [ $# -ge 2 ] || { echo "install.sh: --config needs a file" >&2; exit 2; }; config=$2; config_given=yes; shift 2 ;;
    -h|--help) sed -n '2,/^set -eu/p' "$0" | sed '$d; s/^# \{0,1\}//'; exit 0 ;;
    -*) echo "install.sh: unknown option $1 (see --help)" >&2; exit 2 ;;
    *) break ;;
  esac
done
[ "$root" = / ] && root=
bin=${1:-$here/wmr-firmware}
[ -x "$bin" ] || { echo "install.sh: no executable $bin (build: cmake --build --preset aarch64-static --target wmr-firmware)" >&2; exit 2; }
[ -r "$config" ] || { echo "install.sh: no configuration $config" >&2; exit 2; }
config_dir=$(cd "$(dirname "$config")" && pwd)
# The waypoint file the configuration names (relative to its folder), comments and spaces stripped.
waypoints=$(sed -n 's/#.*//; s/^[[:space:]]*waypoint_file[[:space:]]*=[[:space:]]*\(.*[^[:space:]]\)[[:space:]]*$/\1/p' "$config" | tail -n 1)
case $waypoints in
  */*) echo "install.sh: waypoint_file '$waypoints' must be a name in the configuration's folder" >&2; exit 2 ;;
esac
if [ -n "$waypoints" ] && [ ! -r "$config_dir/$waypoints" ]; then
  echo "install.sh: $config names waypoint_file $waypoints, not found in $config_dir" >&2
  exit 2
fi

# put MODE SRC DEST: install -D -m MODE with mkdir, cp and chmod only (a minimal root such as busybox has no
# install(1)); the file is replaced, never written through (a running binary stays intact).
put() {
  mkdir -p "$(dirname "$3")"
  cp "$2" "$3.new.$$"
  chmod "$1" "$3.new.$$"
  mv -f "$3.new.$$" "$3"
}

put 0755 "$bin" "$root/usr/local/bin/wmr-firmware"
put 0644 "$here/wmr-firmware.service" "$root/etc/systemd/system/wmr-firmware.service"
if [ -e "$root/etc/wmr/wmr-firmware.env" ]; then
  echo "install.sh: keeping $root/etc/wmr/wmr-firmware.env (template: $here/wmr-firmware.env)"
else
  put 0644 "$here/wmr-firmware.env" "$root/etc/wmr/wmr-firmware.env"
fi
# The configuration: an explicit --config replaces the installed one; the default template never does.
if [ -e "$root/etc/wmr/robot.ini" ] && [ "$config_given" = no ]; then
  echo "install.sh: keeping $root/etc/wmr/robot.ini (template: $config)"
else
  put 0644 "$config" "$root/etc/wmr/robot.ini"
  if [ -n "$waypoints" ]; then
    put 0644 "$config_dir/$waypoints" "$root/etc/wmr/$waypoints"
  fi
fi
put 0755 "$here/can-up.sh" "$root/usr/local/lib/wmr/can-up.sh"
put 0644 "$here/80-can0.network" "$root/usr/local/lib/wmr/80-can0.network"
put 0644 "$here/80-can0.link" "$root/usr/local/lib/wmr/80-can0.link"
put 0644 "$here/README.md" "$root/usr/local/share/doc/wmr/deploy-README.md"
if [ "$networkd" = yes ]; then
  put 0644 "$here/80-can0.network" "$root/etc/systemd/network/80-can0.network"
  put 0644 "$here/80-can0.link" "$root/etc/systemd/network/80-can0.link"
fi

# The installed binary checks the installed configuration before anything is enabled.
# shellcheck disable=SC2086 # WMR_INSTALL_EXEC: a command with its options, or nothing
if ! ${WMR_INSTALL_EXEC:-} "$root/usr/local/bin/wmr-firmware" --config "$root/etc/wmr/robot.ini" --check-config; then
  echo "install.sh: $root/etc/wmr/robot.ini is not a valid configuration: the unit is not enabled" >&2
  exit 1
fi

if [ -z "$root" ] && command -v systemctl >/dev/null 2>&1; then
  systemctl daemon-reload
  if [ "$networkd" = yes ]; then
    systemctl enable --now systemd-networkd
  fi
  systemctl enable wmr-firmware
  echo "install.sh: installed and enabled; next: systemctl start wmr-firmware && systemctl status wmr-firmware"
else
  echo "install.sh: installed into ${root:-/} (no systemctl: not enabled)"
fi
