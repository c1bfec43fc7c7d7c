#!/usr/bin/env bash
# Install what is missing (Debian 12 packages), configure a Release build in build/, and build.
# Idempotent: packages already installed are left alone; a configured build is reused.
# --tests also installs what only the tests use (Blender, for the add-on's import test).
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
build=${SPINDRIFT_BUILD_DIR:-$root/build}

packages=(cmake make g++ ccache pkg-config
          libopenvdb-dev libboost-iostreams-dev libtbb-dev libeigen3-dev libblosc-dev
          nlohmann-json3-dev libcli11-dev libpng-dev libassimp-dev libgtest-dev libopenvdb-tools
          gnuplot-nox pybind11-dev python3-dev python3-numpy)
[ "${1:-}" = "--tests" ] && packages+=(blender)
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]})); then
  echo "setup: installing ${missing[*]}" >&2
  sudo=""; [ "$(id -u)" -eq 0 ] || sudo="sudo"
  $sudo apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends "${missing[@]}" >&2
fi

jobs=$(nproc 2>/dev/null || echo 2)
cmake -S "$root" -B "$build" -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build "$build" -j"$jobs" >&2
