#!/usr/bin/env bash
# Configures build-asan/ with clang-14, AddressSanitizer + UndefinedBehaviorSanitizer and
# libFuzzer's coverage on every target, and builds the given targets (all without any).
# One build serves both the sanitized test suite (scripts/sanitize.sh) and the fuzz targets
# (scripts/fuzz.sh): CI compiles the library once for the two, not twice (docs/ROBUSTNESS.md).
# Line tables only: enough for the sanitizers' stack traces, and links in a fraction of the
# time full debug information takes. The viewer is left out: its tests would run Mesa's
# software rasterizer under the sanitizers, which reports Mesa's leaks. So is the Python
# module: an instrumented extension cannot load into an interpreter that is not.
# usage: scripts/sanitized_build.sh [TARGET...]
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh --fuzz --no-build
cmake -S . -B build-asan -DCMAKE_CXX_COMPILER=clang++-14 -DCMAKE_BUILD_TYPE=RelWithDebInfo \
    -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O2 -gline-tables-only -DNDEBUG" \
    -DVDBHATCH_BUILD_FUZZERS=ON -DVDBHATCH_BUILD_TESTS=ON -DVDBHATCH_BUILD_BENCH=OFF \
    -DVDBHATCH_BUILD_VIEWER=OFF -DVDBHATCH_BUILD_PYTHON=OFF -DVDBHATCH_MPI=OFF > /dev/null
if (($#)); then
    cmake --build build-asan -j"$(nproc)" --target "$@"
else
    cmake --build build-asan -j"$(nproc)"
fi
