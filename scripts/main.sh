#!/usr/bin/env bash
# The main job on bundled data: builds vdbhatch, imports a real CT volume into OpenVDB and
# measures the principal curvatures of its iso-surface at sample points (CSV).
# Falls back to an analytic torus when ../shared/data is absent. Outputs go to out/.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh
bin=build/tools/vdb_hatch
mkdir -p out
data=../shared/data/volumes/engine.nrrd
if [[ -f "$data" ]]; then
    "$bin" import "$data" -o out/engine.vdb
    volume=out/engine.vdb
    iso=90
else
    echo "main: $data not found; using an analytic torus" >&2
    "$bin" make torus -o out/torus.vdb
    volume=out/torus.vdb
    iso=0
fi
"$bin" info "$volume"
# Points on a lattice through the volume (world units; engine is 256 x 256 x 128 voxels).
awk 'BEGIN { for (i = 0; i < 16; i++) for (j = 0; j < 16; j++) for (k = 0; k < 8; k++)
             print 8 + 16 * i, 8 + 16 * j, 8 + 16 * k }' > out/points.txt
"$bin" probe "$volume" --points out/points.txt -o out/curvature.csv
"$bin" seed "$volume" --iso "$iso" -o out/seeds.csv
echo "main: outputs in $(pwd)/out: $(basename "$volume") (OpenVDB grid), seeds.csv (hatching seeds on iso $iso), curvature.csv (k1, k2, e1, e2, flags at out/points.txt)"
