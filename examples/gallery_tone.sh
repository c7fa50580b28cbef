#!/usr/bin/env bash
# Renders the README's "tone" gallery into docs/gallery/: for engine, hydrogen_atom, foot and
# an analytic 8-bit sphere, the paper's curvature hatching (before) and the default tone
# hatching (after, issue 13), each as a `vdb_hatch draw` line drawing and as the viewer's
# white mode, one camera for all four.
set -euo pipefail
cd "$(dirname "$0")/.."
hatch=build/tools/vdb_hatch
view=build/viewer/vdb_hatch_view
[[ -x $hatch && -x $view ]] || scripts/setup.sh
data=../shared/data/volumes
out=docs/gallery
mkdir -p "$out"
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
"$hatch" make sphere --form density8 -o "$work/sphere8.nrrd" >/dev/null
for spec in "engine $data/engine.nrrd 90 1.3" "hydrogen_atom $data/hydrogen_atom.nrrd 20 1.5" \
    "foot $data/foot.nrrd 38 1" "sphere8 $work/sphere8.nrrd 127.5 1"; do
    read -r name volume iso zoom <<<"$spec"
    for hatching in curvature tone; do
        strokes="$work/$name.$hatching.strokes"
        "$hatch" hatch "$volume" --iso "$iso" --hatching "$hatching" -o "$strokes" --quiet
        # --frame active: the zooms were chosen for the active box (issue 16 made the
        # surface the default); the pictures stay as they were.
        "$hatch" draw "$strokes" --volume "$volume" --zoom "$zoom" --frame active --size 480x480 \
            -o "$out/tone_${name}_${hatching}_drawing.png" --quiet
        "$view" "$volume" --iso "$iso" --strokes "$strokes" --mode white --zoom "$zoom" \
            --frame active --size 480x480 --render "$out/tone_${name}_${hatching}_white.png" --quiet
    done
done
echo "gallery: tone images in $(pwd)/$out"
