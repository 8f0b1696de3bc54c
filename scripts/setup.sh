#!/usr/bin/env bash
# Installs every Debian 12 package ATC needs (only the missing ones), then
# configures and builds one CMake preset. Idempotent: a second run only rebuilds.
#   usage: scripts/setup.sh [release|asan|fuzz] [TARGET...]   (default: release, all targets)
#   e.g.   scripts/setup.sh release atc   builds only the command line (the main job)
set -euo pipefail
preset=${1:-release}
shift || true
targets=("$@")
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)

mapfile -t packages < <(cat "$root"/scripts/packages/*.txt | sed -e 's/#.*//' -e 's/[[:space:]]//g' | grep -v '^$' | sort -u)

missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]})); then
  echo "setup: installing ${missing[*]}"
  sudo_cmd=()
  [[ $(id -u) -eq 0 ]] || sudo_cmd=(sudo)
  "${sudo_cmd[@]}" apt-get update -qq
  DEBIAN_FRONTEND=noninteractive "${sudo_cmd[@]}" apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
fi

cd "$root"
dir=build/$preset
[[ $preset == fuzz ]] && dir=build/asan  # The fuzz preset is the asan build's fuzz targets.
cmake --preset "$preset" >/dev/null
if ((${#targets[@]})); then
  cmake --build --preset "$preset" --target "${targets[@]}" -- -j"$(nproc)"
  echo "setup: $dir has ${targets[*]}"
else
  cmake --build --preset "$preset" -- -j"$(nproc)"
  echo "setup: $dir is ready ($preset)"
fi
