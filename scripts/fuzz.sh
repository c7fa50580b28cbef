#!/usr/bin/env bash
# Builds the libFuzzer targets with clang-14 (AddressSanitizer + UndefinedBehaviorSanitizer)
# in build-asan/ (scripts/sanitized_build.sh, shared with scripts/sanitize.sh) and runs each
# for SECONDS (default 30) from its seed corpus in fuzz/corpus/.
# Fails on any finding; the crashing input is left in build-asan/findings/.
# usage: scripts/fuzz.sh [SECONDS] [TARGET...]   targets: nrrd raw strokes cli vdb points
# The vdb target also starts from the small real files in ../shared/data/vdb, when present.
set -euo pipefail
cd "$(dirname "$0")/.."
seconds=${1:-30}
shift || true
targets=("$@")
[[ ${#targets[@]} -gt 0 ]] || targets=(nrrd raw strokes cli vdb points)
scripts/sanitized_build.sh $(printf 'fuzz_%s ' "${targets[@]}")
mkdir -p build-asan/findings
for t in "${targets[@]}"; do
    work=build-asan/corpus-$t
    mkdir -p "$work"
    if [[ $t == vdb && -d ../shared/data/vdb ]]; then
        find ../shared/data/vdb -name '*.vdb' -size -160k -exec cp -n {} "$work/" \;
    fi
    echo "fuzz: $t for ${seconds}s"
    # The seed corpus is read-only input; new inputs go to the work corpus.
    ASAN_OPTIONS=detect_leaks=1:allocator_may_return_null=0 \
        build-asan/fuzz/fuzz_$t -max_total_time="$seconds" -rss_limit_mb=2048 -timeout=10 \
        -artifact_prefix=build-asan/findings/$t- -print_final_stats=1 "$work" "fuzz/corpus/$t" \
        2>&1 | tail -n 12
done
echo "fuzz: no findings"
