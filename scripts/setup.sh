#!/usr/bin/env bash
# Installs what vdbhatch needs on Debian 12 (only the missing packages), then configures and
# builds it in build/.
# usage: scripts/setup.sh [--bench] [--fuzz] [--lint] [--no-build]
#   --bench adds Teem (the curvature peer) for the benchmarks; --fuzz adds clang-14 and its
#   libFuzzer runtime; --lint adds clang-format and clang-tidy (scripts/format.sh, tidy.sh);
#   --no-build only installs.
# VDBHATCH_STRICT=ON in the environment builds with warnings as errors (CI does).
set -euo pipefail
cd "$(dirname "$0")/.."

packages=(cmake g++ make pkg-config libopenvdb-dev libboost-dev libboost-iostreams-dev
          libtbb-dev zlib1g-dev libgtest-dev libgmock-dev libcli11-dev libglm-dev nlohmann-json3-dev
          # gzip NRRD payloads: libdeflate decodes whole buffers, zlib streams
          libdeflate-dev
          # vector drawings (`vdb_hatch draw`): PDF and PNG through Cairo; xmllint checks the SVG
          libcairo2-dev libxml2-utils
          # the viewer: OpenGL through GLVND and EGL (Mesa's llvmpipe renders headless), GLFW,
          # Dear ImGui with its backends, stb
          libegl-dev libgl-dev libegl1-mesa-dev libegl-mesa0 libgl1-mesa-dri libglfw3-dev libimgui-dev
          libstb-dev xvfb xauth
          # the Python module (pybind11; pyopenvdb's grids through boost.python) and its tests:
          # pytest, numpy, pyopenvdb, and VTK's readers for the .vtp export
          python3 python3-dev pybind11-dev libboost-python1.74-dev python3-openvdb python3-pytest
          python3-numpy python3-vtk9
          # MPI (`mpirun -np N vdb_hatch hatch`, -DVDBHATCH_MPI): Open MPI
          openmpi-bin libopenmpi-dev)
build=1
for arg in "$@"; do
    case "$arg" in
        --bench) packages+=(teem-apps python3 python3-numpy) ;;
        --fuzz) packages+=(clang-14 libclang-rt-14-dev) ;;
        --lint) packages+=(clang-format clang-tidy) ;;
        --no-build) build=0 ;;
        *) echo "setup: unknown option $arg" >&2; exit 2 ;;
    esac
done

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

((build)) || exit 0
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release -DVDBHATCH_STRICT="${VDBHATCH_STRICT:-OFF}" >/dev/null
cmake --build build -j"$(nproc)"
