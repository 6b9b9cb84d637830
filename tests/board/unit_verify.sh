#!/bin/sh
# board.unit_verify: deploy/install.sh --root into a staging tree with the waypoint robot
# (configs/examples/small_indoor.ini), its --check-config run by the aarch64 binary under qemu-aarch64;
# every file is where the unit and the configuration expect it; `systemd-analyze verify` of the installed
# unit prints nothing (it warns on stdout/stderr but exits 0 for a bad value, so any output fails), and
# finds a unit whose ExecStart binary is missing bad (the check can fail).
#   unit_verify.sh WMR_FIRMWARE WORK
set -u
fw=$1
work=$2
src=$(cd "$(dirname "$0")/../.." && pwd)
fail() { echo "FAIL: $*"; exit 1; }
command -v systemd-analyze >/dev/null || fail "no systemd-analyze (Debian package systemd)"
command -v qemu-aarch64 >/dev/null || fail "no qemu-aarch64 (Debian package qemu-user)"
rm -rf "$work"
mkdir -p "$work"
root=$work/root
WMR_INSTALL_EXEC=qemu-aarch64 sh "$src/deploy/install.sh" --root "$root" --config "$src/configs/examples/small_indoor.ini" \
  "$fw" > "$work/install.out" 2>&1 || { cat "$work/install.out"; fail "install.sh failed"; }
cat "$work/install.out"
grep -q "configuration ok ($root/etc/wmr/robot.ini)" "$work/install.out" || fail "install.sh did not run --check-config"
for f in usr/local/bin/wmr-firmware etc/systemd/system/wmr-firmware.service etc/wmr/wmr-firmware.env \
         etc/wmr/robot.ini etc/wmr/small_indoor_path.csv usr/local/lib/wmr/can-up.sh \
         usr/local/lib/wmr/80-can0.network usr/local/lib/wmr/80-can0.link; do
  [ -s "$root/$f" ] || fail "install.sh did not install /$f"
done
cmp -s "$src/configs/examples/small_indoor_path.csv" "$root/etc/wmr/small_indoor_path.csv" || fail "waypoint file differs"
# A bad configuration stops install.sh before anything is enabled.
printf '[loop]\nrate_hz = 5000\n' > "$work/bad.ini"
if WMR_INSTALL_EXEC=qemu-aarch64 sh "$src/deploy/install.sh" --root "$work/bad-root" --config "$work/bad.ini" "$fw" \
     > "$work/bad.out" 2>&1; then
  fail "install.sh accepted rate_hz = 5000"
fi
grep -q "not a valid configuration" "$work/bad.out" || { cat "$work/bad.out"; fail "no refusal message"; }
# systemd-analyze --root needs the host's units (sysinit.target, ...) inside the root.
mkdir -p "$root/usr/lib/systemd"
cp -a /usr/lib/systemd/system "$root/usr/lib/systemd/"
unit=$root/etc/systemd/system/wmr-firmware.service
out=$(systemd-analyze --root="$root" verify "$unit" 2>&1)
rc=$?
[ "$rc" -eq 0 ] && [ -z "$out" ] || fail "systemd-analyze verify (exit $rc): $out"
mv "$root/usr/local/bin/wmr-firmware" "$root/usr/local/bin/wmr-firmware.moved"
if systemd-analyze --root="$root" verify "$unit" > "$work/missing.out" 2>&1; then
  fail "systemd-analyze verify accepted a unit without its binary"
fi
echo "OK: installed into $root; systemd-analyze verify: clean; without the binary: $(head -n 1 "$work/missing.out")"
