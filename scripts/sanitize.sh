#!/usr/bin/env bash
# Builds everything with AddressSanitizer and UndefinedBehaviorSanitizer (gcc) in build-asan/
# and runs the whole test suite there; any report fails the run. The viewer is left out: its
# tests would run Mesa's software rasterizer under the sanitizers, which reports Mesa's leaks.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh --no-build
cmake -S . -B build-asan -DCMAKE_BUILD_TYPE=RelWithDebInfo -DVDBHATCH_SANITIZE=address,undefined \
    -DVDBHATCH_BUILD_BENCH=OFF -DVDBHATCH_BUILD_VIEWER=OFF > /dev/null
cmake --build build-asan -j"$(nproc)"
export ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
export LSAN_OPTIONS=suppressions=$(pwd)/scripts/lsan.supp
ctest --test-dir build-asan -j"$(nproc)" --output-on-failure -E InstallConsumer
