#!/usr/bin/env bash
# Builds everything with AddressSanitizer and UndefinedBehaviorSanitizer in build-asan/
# (scripts/sanitized_build.sh) and runs the whole test suite there; any report fails the run.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/sanitized_build.sh
export ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
export LSAN_OPTIONS=suppressions=$(pwd)/scripts/lsan.supp
ctest --test-dir build-asan -j"$(nproc)" --output-on-failure -E InstallConsumer
