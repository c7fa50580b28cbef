#!/usr/bin/env bash
# Loads every volume in ../shared/data with vdb_hatch info (the unusable velocity grid is
# refused with a clear message), and writes the analytic scenes into out/examples/.
set -uo pipefail
cd "$(dirname "$0")/.."
bin=build/tools/vdb_hatch
[[ -x $bin ]] || scripts/setup.sh
mkdir -p out/examples
for f in ../shared/data/volumes/*.nrrd ../shared/data/vdb/*.vdb; do
    [[ -e $f ]] || continue
    echo "== $f"
    "$bin" info "$f" || echo "(refused, exit $?)"
done
for shape in sphere torus ellipsoid saddle plane cylinder; do
    "$bin" make "$shape" -o "out/examples/${shape}_levelset.vdb"
    "$bin" make "$shape" --form density8 -o "out/examples/${shape}_density8.nrrd"
done
echo "examples: analytic scenes in $(pwd)/out/examples"
