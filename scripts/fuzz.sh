#!/usr/bin/env bash
# Builds the libFuzzer targets with clang-14 (AddressSanitizer + UndefinedBehaviorSanitizer)
# in build-fuzz/ and runs each for SECONDS (default 30) from its seed corpus in fuzz/corpus/.
# Fails on any finding; the crashing input is left in build-fuzz/findings/.
# usage: scripts/fuzz.sh [SECONDS] [TARGET...]   targets: nrrd raw strokes cli vdb
# The vdb target also starts from the small real files in ../shared/data/vdb, when present.
set -euo pipefail
cd "$(dirname "$0")/.."
seconds=${1:-30}
shift || true
targets=("$@")
[[ ${#targets[@]} -gt 0 ]] || targets=(nrrd raw strokes cli vdb)
scripts/setup.sh --fuzz --no-build
cmake -S . -B build-fuzz -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_CXX_COMPILER=clang++-14 \
    -DVDBHATCH_BUILD_FUZZERS=ON -DVDBHATCH_BUILD_TESTS=OFF -DVDBHATCH_BUILD_BENCH=OFF \
    -DVDBHATCH_BUILD_VIEWER=OFF > /dev/null
cmake --build build-fuzz -j"$(nproc)" --target $(printf 'fuzz_%s ' "${targets[@]}")
mkdir -p build-fuzz/findings
for t in "${targets[@]}"; do
    work=build-fuzz/corpus-$t
    mkdir -p "$work"
    if [[ $t == vdb && -d ../shared/data/vdb ]]; then
        find ../shared/data/vdb -name '*.vdb' -size -160k -exec cp -n {} "$work/" \;
    fi
    echo "fuzz: $t for ${seconds}s"
    # The seed corpus is read-only input; new inputs go to the work corpus.
    ASAN_OPTIONS=detect_leaks=1:allocator_may_return_null=0 \
        build-fuzz/fuzz/fuzz_$t -max_total_time="$seconds" -rss_limit_mb=2048 -timeout=10 \
        -artifact_prefix=build-fuzz/findings/$t- -print_final_stats=1 "$work" "fuzz/corpus/$t" \
        2>&1 | tail -n 12
done
echo "fuzz: no findings"
