#!/usr/bin/env python3
"""Viewer at scale (issue 15, item 5): frames per second, texture memory, start-up time and
peak memory of `vdb_hatch_view` headless for volumes past one dense brick, with the dense
brick and with the brick atlas, at 600x600 in phong and in dvr, without strokes. Scenes: foot upsampled
to 512^3 (and 1024^3 with --large) and the 18M-voxel level-set torus (100M with --large), made
as bench/run_scale.py makes them, in the same folder (kept between runs). Writes the
`viewer_scale` section of docs/RESULTS.md.

Usage: python3 bench/run_viewer_scale.py [--build build] [--frames 5] [--large]
"""

import argparse
import datetime
import json
import os
import platform
import re
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path.insert(0, HERE)
from run_curvature import replace_section  # noqa: E402

TORI = {"torus_18m": (480, 160), "torus_100m": (1120, 380)}


def ensure_scenes(cli, workdir, large):
    """(name, path, iso) for each scene, making the ones missing."""
    os.makedirs(workdir, exist_ok=True)
    sizes = ["512", "1024"] if large else ["512"]
    if not all(os.path.exists(os.path.join(workdir, "foot_%s.nrrd" % n)) for n in sizes):
        subprocess.run([os.path.join(ROOT, "scripts", "upsample.sh"), workdir] + sizes, check=True)
    scenes = [("foot_%s" % n, os.path.join(workdir, "foot_%s.nrrd" % n), 60) for n in sizes]
    for name in ["torus_18m"] + (["torus_100m"] if large else []):
        path = os.path.join(workdir, name + ".vdb")
        if not os.path.exists(path):
            major, minor = TORI[name]
            subprocess.run([cli, "make", "torus", "--major", str(major), "--minor", str(minor),
                            "-o", path], check=True, stdout=subprocess.PIPE)
        scenes.append((name, path, 0))
    return scenes


def run_view(view, path, iso, texture, frames, mode):
    """The bench JSON of one run, with its wall time and peak resident memory."""
    cmd = [view, path, "--iso", str(iso), "--no-strokes", "--mode", mode, "--size", "600x600",
           "--bench", str(frames), "--volume-texture", texture, "--quiet"]
    t0 = time.monotonic()
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, text=True)
    out = proc.stdout.read()
    _, status, usage = os.wait4(proc.pid, 0)
    seconds = time.monotonic() - t0
    if status != 0:
        raise SystemExit("bench: %s failed" % " ".join(cmd))
    r = json.loads(out.strip().splitlines()[-1])
    r["wall_seconds"] = seconds
    r["peak_mib"] = usage.ru_maxrss / 1024.0
    return r


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--build", default=os.path.join(ROOT, "build"))
    ap.add_argument("--frames", type=int, default=5)
    ap.add_argument("--large", action="store_true", help="also foot at 1024^3 and the 100M torus")
    ap.add_argument("--workdir", default=os.path.join(ROOT, "out", "bench", "scale"))
    ap.add_argument("--results", default=os.path.join(ROOT, "docs", "RESULTS.md"))
    args = ap.parse_args()
    view = os.path.join(args.build, "viewer", "vdb_hatch_view")
    cli = os.path.join(args.build, "tools", "vdb_hatch")
    rows = []
    for name, path, iso in ensure_scenes(cli, args.workdir, args.large):
        for texture in ("dense", "atlas"):
            print("bench: %s, %s ..." % (name, texture), file=sys.stderr)
            r = run_view(view, path, iso, texture, args.frames, "phong")
            r["dvr"] = run_view(view, path, iso, texture, args.frames, "dvr")
            rows.append((name, texture, r))
    renderer = rows[0][2]["renderer"]
    lines = ["## Viewer at scale (issue 15)\n",
             "Written by `python3 bench/run_viewer_scale.py%s` on %s (%s, %d cores): "
             "`vdb_hatch_view VOLUME --iso ISO --no-strokes --mode phong|dvr --size 600x600 "
             "--bench %d --volume-texture dense|atlas`, headless through %s, the default "
             "`--gpu-memory 2G` (the dense brick at most half of it and 2^28 texels). Frames are "
             "timed to `glFinish` while the camera orbits; the median is shown. `texture MiB` "
             "is every texture the volume takes (on llvmpipe, in system memory), and in dvr "
             "the gradient texture besides; the whole run and its peak are phong's (load, the "
             "kernel's reconstruction, the textures, the frames)."
             "\n" % (" --large" if args.large else "", datetime.date.today().isoformat(),
                     platform.machine(), os.cpu_count(), args.frames, renderer),
             "| volume | asked | built | texture MiB | phong ms | phong fps | dvr gradients MiB "
             "| dvr ms | dvr fps | whole run s | peak MiB |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for name, texture, r in rows:
        built = r["brick"]
        mib = float(re.search(r"([0-9.]+) MiB", built).group(1))
        shape = built.rsplit(", ", 1)[0]
        grad = re.search(r"dvr gradients ([0-9.]+) MiB", r["dvr"]["brick"])
        lines.append("| %s | %s | %s | %.1f | %.0f | %.2f | %s | %.0f | %.2f | %.1f | %.0f |" % (
            name, texture, shape, mib, 1000 * r["median_seconds"], r["fps"],
            grad.group(1) if grad else "none", 1000 * r["dvr"]["median_seconds"],
            r["dvr"]["fps"], r["wall_seconds"], r["peak_mib"]))
    by = {(n, t): r for n, t, r in rows}
    ratios = []
    for name in sorted({n for n, _, _ in rows}):
        d, a = by[(name, "dense")], by[(name, "atlas")]
        if "factor 1" in d["brick"] and "atlas" in a["brick"]:
            ratios.append("%s %.2fx in phong, %.2fx in dvr" % (
                name, d["median_seconds"] / a["median_seconds"],
                d["dvr"]["median_seconds"] / a["dvr"]["median_seconds"]))
    lines.append("\nWhere both are at factor 1, the atlas's frame rate against the dense "
                 "brick's (the same run): %s. The atlas reads two textures per sample (the "
                 "table, then the slot) where the brick reads one, so `auto` takes it only "
                 "where the brick would be downsampled." % (", ".join(ratios) or "none"))
    replace_section(args.results, "viewer_scale", "\n".join(lines))
    print("bench: wrote the viewer_scale section of %s" % args.results, file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
