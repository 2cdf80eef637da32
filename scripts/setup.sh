#!/usr/bin/env bash
# Set up towelsim on a fresh Debian/Ubuntu machine: system libraries, a virtual
# environment in .venv, and the package (editable). With --test, the test extra too.
#
#   ./scripts/setup.sh          # to run towelsim
#   ./scripts/setup.sh --test   # to run the tests
#
# System packages: libusb-1.0-0 (Open3D links against it), libegl1 + libegl-mesa0 +
# libgl1-mesa-dri (headless EGL rendering, MUJOCO_GL=egl), libosmesa6 (MUJOCO_GL=osmesa);
# with --test also xvfb (a virtual display for the viewer's test).
set -euo pipefail
cd "$(dirname "$0")/.."

extra=""
[ "${1:-}" = "--test" ] && extra="[test]"

packages="libusb-1.0-0 libegl1 libegl-mesa0 libgl1 libgl1-mesa-dri libosmesa6"
# the tests run MuJoCo's viewer (towelsim view) on a virtual display
[ -n "$extra" ] && packages="$packages xvfb"
missing=""
for p in $packages; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing="$missing $p"
done
if [ -n "$missing" ]; then
  if command -v apt-get >/dev/null 2>&1; then
    sudo=""
    [ "$(id -u)" -ne 0 ] && sudo="sudo"
    # A missing Mesa package is pinned to the version of the Mesa already installed, so
    # that installing it does not upgrade the Mesa packages that are there (their
    # versions must match); without an installed Mesa, or if that version is gone from the
    # archive, it is installed unpinned.
    mesa=$(dpkg-query -W -f='${Version}\n' libgl1-mesa-dri libegl-mesa0 libglx-mesa0 2>/dev/null \
           | grep -m 1 . || true)
    wanted=""
    for p in $missing; do
      case "$p" in
        libegl-mesa0|libgl1-mesa-dri|libosmesa6) if [ -n "$mesa" ]; then p="$p=$mesa"; fi ;;
      esac
      wanted="$wanted $p"
    done
    echo "installing system packages:$wanted"
    $sudo apt-get update -q
    DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -q --no-upgrade $wanted \
      || DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -q --no-upgrade $missing
  else
    echo "warning: please install the equivalents of:$missing" >&2
  fi
fi

python3 -m venv .venv
.venv/bin/python -m pip install -q --upgrade pip
.venv/bin/python -m pip install -q -e ".${extra}"
echo "towelsim is installed in .venv ($(.venv/bin/python -c 'import towelsim; print(towelsim.__version__)'))"
