#!/usr/bin/env bash
# Issue 15: `mpirun -np N vdb_hatch hatch` writes the same stroke file, byte for byte, as one
# process, for 1, 2 and 3 ranks (more ranks than cores: --oversubscribe), in tone and
# curvature hatching, on a level set and on an 8-bit density volume, and `draw` the same
# drawing; the reports say "ranks": N; an error ends every rank with its exit code.
#   tests/mpi/same_bytes.sh VDB_HATCH
set -euo pipefail
cli="${1:?usage: same_bytes.sh VDB_HATCH}"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
# Open MPI refuses root unless told; CI runs as root. No shared-memory single copy: containers
# often forbid the ptrace it needs.
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMPI_MCA_rmaps_base_oversubscribe=1
export OMPI_MCA_btl_vader_single_copy_mechanism=none
run() { mpirun -np "$1" --oversubscribe "${@:2}"; }
# expect_same WHAT N ONE OUT REPORT: N ranks wrote OUT, the same bytes as one process's ONE,
# and their REPORT says so.
expect_same() {
    if ! cmp -s "$3" "$4"; then
        echo "FAIL: $1: $2 ranks wrote other bytes than one process" >&2
        fail=1
    fi
    if ! grep -q "\"ranks\": $2" "$5"; then
        echo "FAIL: $1: the report of $2 ranks does not say \"ranks\": $2" >&2
        fail=1
    fi
}

"$cli" make torus -o "$work/torus.vdb" > /dev/null 2>&1
"$cli" make ellipsoid --form density8 -o "$work/ellipsoid.nrrd" > /dev/null 2>&1
fail=0
for scene in "torus.vdb 0" "ellipsoid.nrrd 127.5"; do
    set -- $scene
    for mode in tone curvature; do
        "$cli" hatch "$work/$1" --iso "$2" --hatching "$mode" --quiet -o "$work/one.strokes"
        for n in 1 2 3; do
            out="$work/$n.strokes"
            run "$n" "$cli" hatch "$work/$1" --iso "$2" --hatching "$mode" --quiet -o "$out" \
                --report "$work/$n.json"
            expect_same "$1 $mode" "$n" "$work/one.strokes" "$out" "$work/$n.json"
        done
    done
done
# draw: the same drawing for 1, 2 and 3 ranks as one process, suggestive contours included.
for scene in torus.vdb ellipsoid.nrrd; do
    iso=0
    [ "$scene" = ellipsoid.nrrd ] && iso=127.5
    "$cli" hatch "$work/$scene" --iso "$iso" --quiet -o "$work/d.strokes"
    "$cli" draw "$work/d.strokes" --volume "$work/$scene" --suggestive --quiet -o "$work/one.svg"
    for n in 1 2 3; do
        run "$n" "$cli" draw "$work/d.strokes" --volume "$work/$scene" --suggestive --quiet \
            -o "$work/$n.svg" --report "$work/d$n.json"
        expect_same "draw $scene" "$n" "$work/one.svg" "$work/$n.svg" "$work/d$n.json"
    done
done
# One bad input: every rank ends, with the input error's exit code, and nothing is written.
set +e
run 2 "$cli" hatch "$work/missing.vdb" --iso 0 --quiet -o "$work/bad.strokes" 2> "$work/err.txt"
rc=$?
set -e
if [ "$rc" -ne 3 ] || [ -e "$work/bad.strokes" ] || ! grep -q "cannot open" "$work/err.txt"; then
    echo "FAIL: a missing input under 2 ranks gave exit $rc (want 3) or left output" >&2
    cat "$work/err.txt" >&2
    fail=1
fi
[ "$fail" -eq 0 ] && echo "mpi: same bytes for 1, 2 and 3 ranks, hatch and draw"
exit "$fail"
