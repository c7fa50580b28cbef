#!/usr/bin/env bash
# The main job on bundled data: builds vdbhatch, imports a real CT volume into OpenVDB,
# hatches its iso-surface into a stroke file (with cross-hatches where it faces away from the
# light, and its ridge and valley lines: engine's machined creases), exports the strokes as
# OBJ for other tools, draws them as vector line art (SVG and PDF, hidden lines removed) and
# renders them headless to PNG.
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
    name=engine
    iso=90
else
    echo "main: $data not found; using an analytic torus" >&2
    "$bin" make torus --half-width 5 -o out/torus.vdb
    volume=out/torus.vdb
    name=torus
    iso=0
fi
"$bin" info "$volume"
"$bin" hatch "$volume" --iso "$iso" -o "out/$name.strokes" --report "out/$name.json" \
    --lines ridges,valleys
"$bin" export "out/$name.strokes" -o "out/$name.obj"
# Line art for print: visible strokes, ridges, valleys and silhouettes, the viewer's camera.
"$bin" draw "out/$name.strokes" --volume "$volume" -o "out/$name.svg"
"$bin" draw "out/$name.strokes" --volume "$volume" -o "out/$name.pdf" --quiet
# A look at them: hatches over the lit iso-surface, headless (EGL; no display needed).
build/viewer/vdb_hatch_view "$volume" --iso "$iso" --strokes "out/$name.strokes" --mode phong \
    --render "out/$name.png"
echo "main: outputs in $(pwd)/out: $name.vdb (OpenVDB grid), $name.strokes (hatching strokes, ridges and valleys on iso $iso, docs/FORMAT.md), $name.json (what the run did and how long each stage took), $name.obj (the strokes as OBJ lines), $name.svg and $name.pdf (line drawings), $name.png (a headless render)"
