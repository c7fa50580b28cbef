#!/usr/bin/env bash
# Hatches the volumes of ../shared/data at their starting iso-values (../shared/data/README.md)
# into out/examples/NAME.strokes, with a JSON report beside each, and prints one summary line
# per volume.
set -uo pipefail
cd "$(dirname "$0")/.."
bin=build/tools/vdb_hatch
[[ -x $bin ]] || scripts/setup.sh
mkdir -p out/examples
data=../shared/data/volumes
for case in engine:90 hydrogen_atom:20 neghip:40 aneurism:109 foot:38 bonsai:78 fuel:62 tooth:128; do
    name=${case%%:*}
    iso=${case##*:}
    [[ -f $data/$name.nrrd ]] || { echo "examples: $data/$name.nrrd missing, skipped"; continue; }
    echo "== $name, iso $iso"
    "$bin" hatch "$data/$name.nrrd" --iso "$iso" -o "out/examples/$name.strokes" \
        --report "out/examples/$name.json" 2>&1 | head -1
done
echo "examples: stroke files in $(pwd)/out/examples"
