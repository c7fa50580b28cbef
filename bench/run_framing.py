#!/usr/bin/env python3
"""Framing (issue 16): how much of the frame the object fills on every shared volume, at the
default camera and iso-value, framed on the active voxels' box (as before) and on the
iso-surface's box (the default now). Renders headless over magenta and measures the object's
pixels: the share of the frame's width and height its box spans, and of the frame's area it
covers. Writes the `framing` section of docs/RESULTS.md.

Usage: python3 bench/run_framing.py [--build build] [--size 300]
"""

import argparse
import datetime
import glob
import os
import subprocess
import sys
import tempfile

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path.insert(0, HERE)
from run_curvature import replace_section  # noqa: E402
from run_tone import object_mask, read_png_grey  # noqa: E402

DATA = os.path.join(ROOT, "..", "shared", "data")


def share(png):
    """(width share, height share, area share) of the object's pixels in @a png."""
    mask = object_mask(read_png_grey(png)[0])
    if not mask.any():
        return 0.0, 0.0, 0.0
    ys, xs = np.nonzero(mask)
    h, w = mask.shape
    return ((xs.max() - xs.min() + 1) / w, (ys.max() - ys.min() + 1) / h, mask.mean())


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--build", default=os.path.join(ROOT, "build"))
    ap.add_argument("--size", type=int, default=300)
    ap.add_argument("--results", default=os.path.join(ROOT, "docs", "RESULTS.md"))
    args = ap.parse_args()
    view = os.path.join(args.build, "viewer", "vdb_hatch_view")
    volumes = sorted(glob.glob(os.path.join(DATA, "volumes", "*.nrrd")) +
                     glob.glob(os.path.join(DATA, "vdb", "*.vdb")))
    rows = []
    with tempfile.TemporaryDirectory() as work:
        for path in volumes:
            name = os.path.basename(path)
            got = []
            for frame in ("active", "surface"):
                png = os.path.join(work, "%s_%s.png" % (name, frame))
                res = subprocess.run([view, path, "--no-strokes", "--frame", frame, "--size",
                                      "%dx%d" % (args.size, args.size), "--background", "1",
                                      "0", "1", "--render", png, "--quiet"],
                                     stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
                if res.returncode != 0:
                    got = None
                    print("framing: %s: %s" % (name, res.stderr.strip().splitlines()[-1]),
                          file=sys.stderr)
                    break
                got.append(share(png))
            if got:
                rows.append((name, got[0], got[1]))
                print("framing: %s width %.2f -> %.2f" % (name, got[0][0], got[1][0]),
                      file=sys.stderr)
    lines = ["## Framing (issue 16)", "",
             "Written by `python3 bench/run_framing.py` on %s: `vdb_hatch_view VOLUME "
             "--no-strokes --size %dx%d` at the default camera and iso-value, with `--frame "
             "active` (the active voxels' box, as before) and `--frame surface` (the "
             "iso-surface's box, the default). The object's share of the frame: the width and "
             "height its box spans, and the area it covers. Zoom 1 fits the framed box's "
             "bounding sphere at any angle, so a compact object spans about half the width "
             "either way; the change is for objects in a larger box of background." % (
                 datetime.date.today(), args.size, args.size), "",
             "| volume | width before | width after | height before | height after | "
             "area before | area after |", "|---|---|---|---|---|---|---|"]
    for name, a, s in rows:
        lines.append("| %s | %.0f%% | %.0f%% | %.0f%% | %.0f%% | %.1f%% | %.1f%% |" % (
            name, 100 * a[0], 100 * s[0], 100 * a[1], 100 * s[1], 100 * a[2], 100 * s[2]))
    if rows:
        med = lambda i, j: 100 * float(np.median([r[i][j] for r in rows]))  # noqa: E731
        lines += ["", "Median over the %d volumes: width %.0f%% before, %.0f%% after; area "
                  "%.1f%% before, %.1f%% after." % (len(rows), med(1, 0), med(2, 0), med(1, 2),
                                                    med(2, 2))]
    replace_section(args.results, "framing", "\n".join(lines))
    print("framing: wrote the framing section of %s" % args.results, file=sys.stderr)


if __name__ == "__main__":
    main()
