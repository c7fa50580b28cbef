#!/usr/bin/env bash
# Upsamples 8-bit volumes of ../shared/data/volumes (foot unless --volumes names others)
# to N^3 (default 512 and 1024) with teem-unu's tent kernel, keeping their world size (the
# spacing shrinks), for the "Scale" benchmarks (issue 15): bench/run_scale.py calls it; so
# can a user. Past 1024^3, scripts/upsample_stream.py does the same one slice at a time.
#   scripts/upsample.sh OUTDIR [N ...] [--volumes "foot bonsai"]
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
data="$here/../../shared/data/volumes"
out="${1:?usage: scripts/upsample.sh OUTDIR [N ...] [--volumes NAMES]}"
shift
sizes=()
volumes="foot"
while [ $# -gt 0 ]; do
    case "$1" in
        --volumes) volumes="$2"; shift 2 ;;
        *[!0-9]*|'') echo "upsample: size '$1' is not a number" >&2; exit 2 ;;
        *) sizes+=("$1"); shift ;;
    esac
done
[ ${#sizes[@]} -gt 0 ] || sizes=(512 1024)
command -v teem-unu > /dev/null || { echo "upsample: needs teem-unu (apt-get install teem-apps)" >&2; exit 3; }
mkdir -p "$out"
for v in $volumes; do
    in="$data/$v.nrrd"
    [ -f "$in" ] || { echo "upsample: $in is missing" >&2; exit 3; }
    for n in "${sizes[@]}"; do
        dest="$out/${v}_$n.nrrd"
        if [ -f "$dest" ] && [ "$dest" -nt "$in" ]; then continue; fi
        echo "upsample: $v to $n^3 -> $dest" >&2
        if [ "$n" -le 1024 ]; then
            teem-unu resample -i "$in" -s "$n" "$n" "$n" -k tent -o "$dest.part"
            mv "$dest.part" "$dest"
        else
            # unu holds a float copy of the whole output (32 GiB at 2048^3); this streams the
            # same samples one slice at a time (the same bytes as unu at 512^3).
            /usr/bin/python3 "$here/upsample_stream.py" "$in" "$n" "$dest"
        fi
    done
done
