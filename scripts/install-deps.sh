#!/usr/bin/env bash
# Installs the Debian packages the build and the tests need, only those that are missing.
# Safe to run again; needs root (or sudo) only when something is missing.
set -euo pipefail

packages=(
  cmake ninja-build g++ ccache pkg-config
  libeigen3-dev libgtest-dev libgmock-dev googletest libbenchmark-dev
  python3 python3-matplotlib python3-numpy python3-can python3-canmatrix python3-msgpack
  can-utils tshark iproute2 util-linux
  busybox-static user-mode-linux
  g++-aarch64-linux-gnu qemu-user
  clang libclang-rt-14-dev
  libinih-dev
  nettle-dev  # hal/protocol/secoc: CMAC-AES128 of the authenticated command mode (libnettle.a)
  libnlopt-cxx-dev  # tools/tune (wmr-tune): NLopt BOBYQA (its C API, libnlopt)
  slurm-wlm munge  # tests/campaign/slurm_cluster.sh: a private one-node cluster (CTest campaign_slurm)
  qemu-system-arm systemd  # tools/board: qemu-system-aarch64 (the emulated board); systemd-analyze verify
  clang-tidy cppcheck clang-format  # scripts/lint.sh: the robot code's static checks, scripts/format.sh
)
# The robot configuration's parser for the aarch64 cross build (firmware/config: libinih.a of the target
# architecture) comes from Debian multiarch: libinih-dev:arm64 (/usr/lib/aarch64-linux-gnu/libinih.a).
# libnettle.a of arm64 the same way (nettle-dev:arm64, /usr/lib/aarch64-linux-gnu/libnettle.a).
cross_packages=(libinih-dev:arm64 nettle-dev:arm64)

# The emulated board's Debian arm64 packages (kernel, busybox-static, iproute2, can-utils: tools/board),
# fetched once with apt-get download into ~/.cache/wmr-board, and its guest image. WMR_BOARD_FETCH=0 skips it.
board_fetch() {
  [[ ${WMR_BOARD_FETCH:-1} == 1 ]] || return 0
  local top
  top=$(cd "$(dirname "$0")/.." && pwd)
  "$top/tools/board/run-in-board.sh" --prepare --build-dir "$top/build/aarch64-static"
}

missing=()
for p in "${packages[@]}" "${cross_packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]} == 0)); then
  echo "install-deps: all $((${#packages[@]} + ${#cross_packages[@]})) packages present"
  board_fetch
  exit 0
fi
echo "install-deps: installing ${missing[*]}"
sudo_cmd=()
[[ $(id -u) -eq 0 ]] || sudo_cmd=(sudo)
export DEBIAN_FRONTEND=noninteractive
# Multiarch for the :arm64 packages, only when it is missing (apt-get update below then fetches its lists).
if [[ " ${missing[*]} " == *":arm64 "* ]] && ! dpkg --print-foreign-architectures | grep -qx arm64; then
  echo "install-deps: dpkg --add-architecture arm64 (Debian multiarch, for ${cross_packages[*]})"
  "${sudo_cmd[@]}" dpkg --add-architecture arm64
fi
# tshark asks whether non-root users may capture; answer no without a prompt.
echo "wireshark-common wireshark-common/install-setuid boolean false" | "${sudo_cmd[@]}" debconf-set-selections || true
"${sudo_cmd[@]}" apt-get update -qq
"${sudo_cmd[@]}" apt-get install -y -qq --no-install-recommends "${missing[@]}"
board_fetch
