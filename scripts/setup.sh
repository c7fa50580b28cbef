#!/usr/bin/env bash
# Installs what vdbhatch needs on Debian 12 (only the missing packages), then configures and
# builds it in build/. Usage: scripts/setup.sh [--bench]   (--bench adds Teem for benchmarks)
set -euo pipefail
cd "$(dirname "$0")/.."

packages=(cmake g++ make pkg-config libopenvdb-dev libboost-dev libboost-iostreams-dev
          libtbb-dev zlib1g-dev libgtest-dev libgmock-dev libcli11-dev)
if [[ "${1:-}" == "--bench" ]]; then
    packages+=(teem-apps python3)
fi

missing=()
for p in "${packages[@]}"; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]})); then
    echo "setup: installing ${missing[*]}" >&2
    sudo=""
    [[ $(id -u) -eq 0 ]] || sudo="sudo"
    $sudo apt-get update -qq
    DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq "${missing[@]}" >/dev/null
fi

cmake -S . -B build -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build build -j"$(nproc)"
