#!/usr/bin/env bash
# Builds vdbhatch (installing missing Debian packages) and runs the whole test suite.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh
ctest --test-dir build --output-on-failure -j"$(nproc)"
