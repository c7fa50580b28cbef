#!/usr/bin/env bash
# Renders the README's gallery from ../shared/data with vdb_hatch_view, headless, into
# docs/gallery/: the paper's looks (Figures 2 to 6) on the volumes it used or their kin, and
# vector line drawings from `vdb_hatch draw` next to the viewer's renders from the same camera.
set -euo pipefail
cd "$(dirname "$0")/.."
view=build/viewer/vdb_hatch_view
[[ -x $view ]] || scripts/setup.sh
data=../shared/data/volumes
out=docs/gallery
mkdir -p "$out"
# --frame active: the zooms below were chosen for the active box, before framing on the
# surface became the default (issue 16); the pictures stay as they were.
common=(--size 480x480 --quiet --frame active)
# Figure 4: hatching over a Phong-lit iso-surface.
"$view" "$data/engine.nrrd" --iso 90 --mode phong --zoom 1.3 --render "$out/engine_phong.png" "${common[@]}"
"$view" "$data/hydrogen_atom.nrrd" --iso 20 --mode phong --zoom 1.5 --render "$out/hydrogen_phong.png" "${common[@]}"
# Figure 5: strokes alone, blue in front and yellow behind.
"$view" "$data/engine.nrrd" --iso 90 --mode none --zoom 1.3 --render "$out/engine_strokes.png" "${common[@]}"
# Figure 6: pen and ink, cross-hatches over a white iso-surface.
"$view" "$data/engine.nrrd" --iso 90 --mode white --zoom 1.3 --width 1.3 --render "$out/engine_ink.png" "${common[@]}"
"$view" "$data/hydrogen_atom.nrrd" --iso 20 --mode white --zoom 1.5 --render "$out/hydrogen_ink.png" "${common[@]}"
# Figures 2 and 3: toon shading with silhouettes.
"$view" "$data/aneurism.nrrd" --iso 109 --mode silhouette --no-strokes --zoom 1.2 --render "$out/aneurism_toon.png" "${common[@]}"
"$view" "$data/foot.nrrd" --iso 38 --mode silhouette --no-strokes --azimuth 60 --render "$out/foot_toon.png" "${common[@]}"
# Line art: the same strokes drawn as SVG and rendered in white mode, one camera for both.
hatch=build/tools/vdb_hatch
strokes=$(mktemp -d)
trap 'rm -rf "$strokes"' EXIT
for spec in "engine 90 1.3" "hydrogen_atom 20 1.5" "neghip 40 1.2"; do
    read -r name iso zoom <<<"$spec"
    "$hatch" hatch "$data/$name.nrrd" --iso "$iso" -o "$strokes/$name.strokes" --quiet
    "$hatch" draw "$strokes/$name.strokes" --volume "$data/$name.nrrd" --zoom "$zoom" \
        --frame active --size 480x480 -o "$out/${name}_drawing.svg" --quiet
    "$view" "$data/$name.nrrd" --iso "$iso" --strokes "$strokes/$name.strokes" --mode white \
        --zoom "$zoom" --render "$out/${name}_white.png" "${common[@]}"
done
# Feature lines (docs/FEATURES.md): engine's creases as ridges and valleys, alone with the
# silhouettes and over the strokes, as a drawing and in the viewer; foot's skin with a higher
# strength, which keeps its noise out.
for spec in "engine 90 1.3 1.5" "foot 38 1.0 4"; do
    read -r name iso zoom strength <<<"$spec"
    "$hatch" hatch "$data/$name.nrrd" --iso "$iso" -o "$strokes/$name-lines.strokes" --quiet \
        --lines ridges,valleys --line-strength "$strength"
    "$hatch" draw "$strokes/$name-lines.strokes" --volume "$data/$name.nrrd" --zoom "$zoom" \
        --frame active --size 480x480 -o "$out/${name}_lines.svg" --quiet \
        --kinds ridge,valley,silhouette
    "$hatch" draw "$strokes/$name-lines.strokes" --volume "$data/$name.nrrd" --zoom "$zoom" \
        --frame active --size 480x480 -o "$out/${name}_lines_hatched.svg" --quiet
    "$view" "$data/$name.nrrd" --iso "$iso" --strokes "$strokes/$name-lines.strokes" \
        --mode white --zoom "$zoom" --render "$out/${name}_lines_white.png" "${common[@]}"
done
echo "gallery: images in $(pwd)/$out"
