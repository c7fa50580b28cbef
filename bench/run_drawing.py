#!/usr/bin/env python3
"""Drawing benchmark (issue 8): `vdb_hatch draw` on engine, hydrogen_atom and neghip (time by
stage, paths, points, SVG and PDF sizes, and how long a real XML parser takes to read the SVG),
the simplification tolerance against file size, the occlusion march step against agreement
with a fine reference, and hidden-line removal on the analytic torus. Writes the `drawing`
section of docs/RESULTS.md.

Usage: python3 bench/run_drawing.py [--build build] [--repeat 5]
"""

import argparse
import datetime
import json
import os
import platform
import statistics
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path.insert(0, HERE)
from run_curvature import median_report, replace_section  # noqa: E402

DATA = os.path.join(ROOT, "..", "shared", "data", "volumes")
# name, iso, zoom: the gallery's cameras (examples/gallery.sh)
VOLUMES = (("engine", 90, 1.3), ("hydrogen_atom", 20, 1.5), ("neghip", 40, 1.2))
TOLERANCES = (0.05, 0.1, 0.2, 0.5, 1.0)


def run(cmd):
    return subprocess.run(cmd, check=True, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                          text=True).stdout


def draw(cli, strokes, volume, zoom, out, report, repeat, *extra):
    """Median report over `repeat` runs (seconds per stage take the median run's)."""
    return median_report([cli, "draw", strokes, "--volume", volume, "--zoom", str(zoom), "-o",
                          out] + list(extra), report, repeat)


def parse_seconds(svg, repeat=3):
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        subprocess.run(["xmllint", "--noout", svg], check=True)
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--build", default=os.path.join(ROOT, "build"))
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--workdir", default=os.path.join(ROOT, "out", "bench"))
    ap.add_argument("--results", default=os.path.join(ROOT, "docs", "RESULTS.md"))
    args = ap.parse_args()
    os.makedirs(args.workdir, exist_ok=True)
    cli = os.path.join(args.build, "tools", "vdb_hatch")
    engine = os.path.join(DATA, "engine.nrrd")
    if not os.path.exists(engine):
        print("bench: %s missing" % engine, file=sys.stderr)
        return 1
    print("bench: march step and torus ...", file=sys.stderr)
    inner = json.loads(run([os.path.join(args.build, "bench", "bench_drawing"), "--engine", engine,
                            "--repeat", str(args.repeat)]))

    rows = []
    for name, iso, zoom in VOLUMES:
        print("bench: %s ..." % name, file=sys.stderr)
        volume = os.path.join(DATA, name + ".nrrd")
        strokes = os.path.join(args.workdir, name + ".strokes")
        run([cli, "hatch", volume, "--iso", str(iso), "-o", strokes, "--quiet"])
        svg = os.path.join(args.workdir, name + ".svg")
        pdf = os.path.join(args.workdir, name + ".pdf")
        rep = os.path.join(args.workdir, name + "_draw.json")
        r = draw(cli, strokes, volume, zoom, svg, rep, args.repeat)
        p = draw(cli, strokes, volume, zoom, pdf, rep, 1)
        rows.append((name, iso, zoom, r, p["bytes"], parse_seconds(svg)))

    name, iso, zoom = VOLUMES[0]
    strokes = os.path.join(args.workdir, name + ".strokes")
    sweep = []
    for tol in TOLERANCES:
        print("bench: tolerance %g ..." % tol, file=sys.stderr)
        svg = os.path.join(args.workdir, "engine_tol.svg")
        r = draw(cli, strokes, engine, zoom, svg, os.path.join(args.workdir, "tol.json"),
                 args.repeat, "--tolerance", str(tol))
        sweep.append((tol, r))

    lines = ["## Drawing (issue 8)\n",
             "Written by `python3 bench/run_drawing.py` on %s (%s, %d cores). `vdb_hatch draw "
             "NAME.strokes --volume NAME.nrrd --zoom Z -o NAME.svg` at 600x600 px with the "
             "defaults (azimuth 30, elevation 20, tolerance 0.2 px), strokes from `vdb_hatch hatch` "
             "with its defaults. Times are medians of %d runs of the whole command; `parse` is "
             "`xmllint --noout` reading the SVG, a stand-in for an editor opening it.\n" % (
                 datetime.date.today().isoformat(), platform.machine(), os.cpu_count(), args.repeat),
             "| volume | iso | strokes in | hatch / cross / silhouette paths | points | SVG | PDF "
             "| parse | total s | load | surface | strokes | contours | silhouettes | write |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for name, iso, zoom, r, pdf_bytes, parse in rows:
        s = r["seconds"]
        lines.append("| %s | %g | %d | %d / %d / %d | %d | %.0f KiB | %.0f KiB | %.3f s | %.3f | %.3f "
                     "| %.3f | %.3f | %.3f | %.3f | %.3f |" % (
                         name, iso, r["strokes_in"], r["hatch_paths"], r["cross_paths"],
                         r["silhouette_paths"], r["points"], r["bytes"] / 1024.0, pdf_bytes / 1024.0,
                         parse, s["total"], s["load"], s["surface"], s["strokes"], s["contours"],
                         s["silhouettes"], s["write"]))
    lines += ["",
              "Simplification on engine: the tolerance is the farthest a dropped point lies from "
              "the drawn line (page px, width counted as a third coordinate), so it is the error "
              "bound; `kept` is points after over before simplification.\n",
              "| tolerance px | points | kept | SVG | total s |", "|---|---|---|---|---|"]
    for tol, r in sweep:
        lines.append("| %g%s | %d | %.2f | %.0f KiB | %.3f |" % (
            tol, " (default)" if tol == 0.2 else "", r["points"],
            r["points"] / max(1, r["points_before_simplify"]), r["bytes"] / 1024.0,
            r["seconds"]["total"]))
    e = inner["engine"]
    lines += ["",
              "Occlusion march step on engine (its %d front-facing stroke points from the default "
              "camera at zoom 1.3, each a ray to the eye through the reconstructed gauss:1 surface, "
              "%d stored 8^3 regions): disagreement with a %g-voxel reference; medians of %d runs. "
              "Reconstructing the surface took %.3f s and the region ranges %.3f s. Of those points, "
              "%d lie inside the raw trilinear surface and %d inside the reconstructed one the "
              "strokes were traced on: why the drawing hides lines by the reconstruction.\n" % (
                  e["rays"], e["stored_regions"], e["reference_step"], args.repeat,
                  e["reconstruct_seconds"], e["range_seconds"], e["inside_raw"],
                  e["inside_reconstructed"]),
              "| step voxels | rays/s | hidden | disagree | fraction |", "|---|---|---|---|---|"]
    for m in e["march"]:
        lines.append("| %g%s | %.2fM | %d | %d | %.4f%% |" % (
            m["step"], " (default)" if m["step"] == 0.5 else "", m["rays_per_second"] / 1e6,
            m["hidden"], m["disagree"], 100.0 * m["disagree_fraction"]))
    lines += ["",
              "Hidden lines on the analytic torus R30 r12 (level set, half-width 5), azimuth 30, no "
              "simplification. `behind`: drawn points whose ray to the eye goes more than 0.25 "
              "voxel into the exact torus past 1.5 voxels; `away`: drawn points whose exact normal "
              "faces away (n.v < -0.05); `missed`: stroke points clearly in sight (n.v >= 0.2, "
              "ray clear by 0.5 voxel) that are not drawn; `contour n.v`: the worst |n.v| at a "
              "drawn silhouette point (0 on the exact contour).\n",
              "| elevation | stroke points | drawn | behind | away | clear | missed | silhouette points "
              "| contour n.v | seconds |", "|---|---|---|---|---|---|---|---|---|---|"]
    for t in inner["torus"]:
        lines.append("| %g | %d | %d | %d | %d | %d | %d | %d | %.4f | %.3f |" % (
            t["elevation"], t["stroke_points"], t["drawn"], t["drawn_behind"], t["drawn_facing_away"],
            t["clear"], t["missed"], t["silhouette_points"], t["worst_contour_nv"], t["seconds"]))
    replace_section(args.results, "drawing", "\n".join(lines) + "\n")
    print("bench: wrote the drawing section of %s" % args.results, file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
