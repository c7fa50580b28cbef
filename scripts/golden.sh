#!/usr/bin/env bash
# Writes what the programs produce on bundled data into OUTDIR: stroke files, exports, drawings
# (SVG and PNG), headless renders in every mode, probe, seed, stats and info output. Timings are
# stripped, so two builds that behave the same give byte-identical folders:
#   scripts/golden.sh /tmp/before && (rebuild) && scripts/golden.sh /tmp/after
#   diff -r /tmp/before /tmp/after
# A refactor that must not change behaviour is checked this way (docs/ARCHITECTURE.md).
# usage: scripts/golden.sh OUTDIR [BUILD_DIR]
set -euo pipefail
out=${1:?usage: scripts/golden.sh OUTDIR [BUILD_DIR]}
build=${2:-build}
cd "$(dirname "$0")/.."
bin=$build/tools/vdb_hatch
view=$build/viewer/vdb_hatch_view
data=../shared/data
mkdir -p "$out"
# Timing keys vary run to run; everything else must match.
untimed() {
    python3 -c 'import json, sys
def drop(v):
    if isinstance(v, dict): return {k: drop(x) for k, x in v.items() if "seconds" not in k}
    if isinstance(v, list): return [drop(x) for x in v]
    return v
print(json.dumps(drop(json.load(sys.stdin)), indent=1, sort_keys=True))'
}

"$bin" --version >"$out/version.txt"
"$bin" make torus --half-width 5 -o "$out/torus.vdb" >/dev/null
cases=("$out/torus.vdb:0:1.2")
for c in engine:90:1.3 hydrogen_atom:20:1.5 neghip:40:1.2 foot:38:1.0 blunt_fin:40:1.2; do
    name=${c%%:*}
    [[ -f $data/volumes/$name.nrrd ]] && cases+=("$data/volumes/$name.nrrd:${c#*:}")
done
[[ -f $data/vdb/openvdb_icosahedron.vdb ]] && cases+=("$data/vdb/openvdb_icosahedron.vdb:0:1.2")
for c in "${cases[@]}"; do
    IFS=: read -r volume iso zoom <<<"$c"
    name=$(basename "${volume%.*}")
    "$bin" info "$volume" >"$out/$name.info.txt"
    "$bin" hatch "$volume" --iso "$iso" -o "$out/$name.strokes" --report "$out/$name.json.raw" --quiet
    untimed <"$out/$name.json.raw" >"$out/$name.json"
    rm "$out/$name.json.raw"
    "$bin" export "$out/$name.strokes" -o "$out/$name.obj" >/dev/null
    "$bin" export "$out/$name.strokes" -o "$out/$name.ply" >/dev/null
    "$bin" draw "$out/$name.strokes" --volume "$volume" --zoom "$zoom" --size 400x400 \
        -o "$out/$name.svg" --quiet
    "$bin" draw "$out/$name.strokes" --volume "$volume" --zoom "$zoom" --size 300x300 --grey \
        -o "$out/$name.draw.png" --quiet
    "$bin" seed "$volume" --iso "$iso" -o "$out/$name.seeds.csv" >/dev/null
    "$bin" stats "$volume" --json | untimed >"$out/$name.stats.json"
    head -c 4000 "$out/$name.obj" | awk '/^v /{print $2, $3, $4}' | head -50 >"$out/$name.points"
    "$bin" probe "$volume" --points "$out/$name.points" -o "$out/$name.probe.csv"
    if [[ -x $view ]]; then
        for mode in phong toon silhouette white dvr; do
            "$view" "$volume" --iso "$iso" --strokes "$out/$name.strokes" --mode "$mode" \
                --zoom "$zoom" --size 200x200 --render "$out/$name.$mode.png" --quiet
        done
    fi
done
rm -f "$out/torus.vdb"
# Where the outputs went is not behaviour.
sed -i "s|$out|OUT|g" "$out"/*.json "$out"/*.txt
echo "golden: $(ls "$out" | wc -l) files in $out"
