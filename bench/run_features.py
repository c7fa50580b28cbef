#!/usr/bin/env python3
"""Feature lines benchmark (issue 14): ridge and valley lines on analytic shapes against where
they should lie (bench_features), and what `vdb_hatch hatch --lines ridges,valleys` and
drawing them cost on engine and foot. Writes the `features` section of docs/RESULTS.md.

Usage: python3 bench/run_features.py [--build build] [--repeat 5] [--large]
(--large adds foot upsampled to 512^3, by scripts/upsample.sh, whose mesh the lines find a
region at a time)
"""

import argparse
import datetime
import json
import os
import platform
import statistics
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path.insert(0, HERE)
from run_curvature import median_report, replace_section  # noqa: E402

DATA = os.path.join(ROOT, "..", "shared", "data", "volumes")
MIB = 1048576.0
# name, iso (the gallery's), and the file where not in DATA
VOLUMES = (("engine", 90, None), ("foot", 38, None))
LARGE = (("foot_512", 60, os.path.join(ROOT, "out", "bench", "scale", "foot_512.nrrd")),)


def run(cmd):
    return subprocess.run(cmd, check=True, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                          text=True).stdout


def silhouette_mode(args, cli):
    """The viewer's silhouette mode, both styles: the black share of a plane seen 75 degrees
    from its normal (the middle of a 300 px render at zoom 3, its top face alone), and the
    contour's width around a sphere in 36 sectors."""
    from run_tone import read_png_grey  # numpy, for the PNG
    view = os.path.join(args.build, "viewer", "vdb_hatch_view")
    plane, sphere = (os.path.join(args.workdir, n + ".vdb") for n in ("plane", "sphere"))
    run([cli, "make", "plane", "--half-width", "4", "-o", plane])
    run([cli, "make", "sphere", "--half-width", "4", "-o", sphere])
    png = os.path.join(args.workdir, "silhouette.png")
    rows = []
    for style in ("curvature", "threshold"):
        run([view, plane, "--mode", "silhouette", "--no-strokes", "--elevation", "15", "--zoom",
             "3", "--size", "300x300", "--silhouette-style", style, "--render", png, "--quiet"])
        grey = read_png_grey(png)[1][75:225, 75:225]
        obj = grey < 0.99
        black = float((grey[obj] < 0.1).mean()) if obj.any() else 0.0
        run([view, sphere, "--mode", "silhouette", "--silhouette-base", "white", "--no-strokes",
             "--size", "300x300", "--silhouette-style", style, "--render", png, "--quiet"])
        g = read_png_grey(png)[1]
        import numpy as np
        ys, xs = np.nonzero(g < 0.1)
        ang = np.arctan2(ys + 0.5 - 150.0, xs + 0.5 - 150.0)
        rad = np.hypot(ys + 0.5 - 150.0, xs + 0.5 - 150.0)
        sector = np.minimum(35, ((ang + np.pi) / (2 * np.pi) * 36).astype(int))
        widths = []
        for k in range(36):
            m = sector == k
            widths.append(m.sum() / (2 * np.pi * rad[m].mean() / 36.0) if m.any() else 0.0)
        mean = statistics.mean(widths)
        spread = max(abs(w - mean) for w in widths) / mean if mean > 0 else 0.0
        times = []
        for _ in range(args.repeat):
            out = run([view, sphere, "--mode", "silhouette", "--no-strokes", "--size", "600x600",
                       "--silhouette-style", style, "--bench", "20", "--quiet"])
            times.append(json.loads(out.strip().splitlines()[-1])["fps"])
        rows.append("| %s | %.1f%% | %.2f | %.0f%% | %.1f |" % (
            style, 100 * black, mean, 100 * spread, statistics.median(times)))
    return [
        "",
        "### The viewer's silhouette mode",
        "",
        "`vdb_hatch_view --mode silhouette`, headless on llvmpipe. *curvature* (the default) "
        "draws contours 2 px wide from the normal curvature along the view (Kindlmann et al. "
        "2003); *threshold* blackens (N.V)^2 < 0.15. The plane is seen 75 degrees from its "
        "normal; the sphere's contour width is measured in 36 sectors around it; fps on the "
        "sphere at 600x600, median of %d runs of 20 frames." % args.repeat,
        "",
        "| style | plane: black share | sphere: mean contour width, px | largest deviation "
        "from it | fps |",
        "|---|---|---|---|---|",
    ] + rows + [
        "",
        "Targets: the plane at most 2% black, the sphere's width within 30% of its mean.",
    ]


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--build", default=os.path.join(ROOT, "build"))
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--workdir", default=os.path.join(ROOT, "out", "bench"))
    ap.add_argument("--results", default=os.path.join(ROOT, "docs", "RESULTS.md"))
    ap.add_argument("--large", action="store_true", help="also foot upsampled to 512^3")
    args = ap.parse_args()
    os.makedirs(args.workdir, exist_ok=True)
    cli = os.path.join(args.build, "tools", "vdb_hatch")
    volumes = VOLUMES
    if args.large:
        volumes += LARGE
        for _, _, path in LARGE:
            subprocess.run([os.path.join(ROOT, "scripts", "upsample.sh"), os.path.dirname(path),
                            "512"], check=True)

    print("features: analytic shapes ...", file=sys.stderr)
    shapes = json.loads(run([os.path.join(args.build, "bench", "bench_features"),
                             "--repeat", str(args.repeat)]))
    rows = {r["scene"]: r for r in shapes["scenes"]}
    reference = rows["ellipsoid"]["ridge_length"] + rows["ellipsoid"]["valley_length"]
    opts = shapes["options"]
    lines = [
        "## Feature lines",
        "",
        "Written by `python3 bench/run_features.py` on %s (%s, %d cores); median of %d runs."
        % (datetime.date.today().isoformat(), platform.machine(), os.cpu_count(), args.repeat),
        "Ridges and valleys are where |k1| peaks along e1 (docs/FEATURES.md); the options: "
        "strength %g rad, anisotropy %g, prominence %g at 4 voxels, %g voxels shortest."
        % (opts["strength"], opts["anisotropy"], opts["prominence"], opts["min_length_voxels"]),
        "",
        "### Analytic shapes (`bench_features`)",
        "",
        "Float level sets and 8-bit density (0..255, edge blur 1 voxel), each with the kernel "
        "`vdb_hatch` picks for it. *interior* counts only what lies 4 voxels or more inside the "
        "box the shape was sampled in: a plane or a cylinder cut by that box has real creases "
        "along the cut, which are found (the *all* column).",
        "",
        "| scene | kernel | ridges | valleys | length, all | length, interior | "
        "interior / ellipsoid's | seconds |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in shapes["scenes"]:
        total = r["ridge_length"] + r["valley_length"]
        lines.append("| %s | %s | %d | %d | %.1f | %.1f | %.2f%% | %.3f |" % (
            r["scene"], r["kernel"], r["ridges"], r["valleys"], total, r["interior_length"],
            100.0 * r["interior_length"] / reference, r["seconds"]))
    e, e8 = rows["ellipsoid"], rows["ellipsoid-8bit"]
    b, b8 = rows["rounded-box"], rows["rounded-box-8bit"]
    lines += [
        "",
        "| figure | float | 8-bit | target |",
        "|---|---|---|---|",
        "| ellipsoid: mean distance of line points to the nearest symmetry plane, voxels | "
        "%.3f | %.3f | at most 0.2 float, 0.5 8-bit |" % (e["mean_plane_distance"],
                                                         e8["mean_plane_distance"]),
        "| ellipsoid: ridge length over the three principal ellipses' (%.0f voxels) | "
        "%.2f | %.2f | reported |" % (e["principal_ellipses_length"],
                                     e["ridge_length"] / e["principal_ellipses_length"],
                                     e8["ridge_length"] / e8["principal_ellipses_length"]),
        "| rounded box (fillet %g voxels): edges found as ridges (half covered or more) | "
        "%d of 12 | %d of 12 | 12 |"
        % (b["fillet"], b["edges_found"], b8["edges_found"]),
        "| rounded box: coverage of the least covered edge | %.0f%% | %.0f%% | at least 90%% |"
        % (100 * b["edge_coverage_min"], 100 * b8["edge_coverage_min"]),
        "| rounded box: mean distance to the fillet's mid-line, voxels | %.3f | %.3f | at most "
        "0.5 |" % (b["edge_mean_distance"], b8["edge_mean_distance"]),
        "| sphere, cylinder, plane: interior length over the ellipsoid's | %.2f%% | %.2f%% | "
        "at most 1%% |" % (
            100.0 * max(rows[s]["interior_length"] for s in ("sphere", "cylinder", "plane"))
            / reference,
            100.0 * max(rows[s + "-8bit"]["interior_length"] for s in ("sphere", "cylinder",
                                                                          "plane")) / reference),
        "| 8-bit sphere with noise of 6 levels: longest line, voxels | | %.1f | no long ridges |"
        % rows["sphere-8bit-noisy"]["longest"],
        "",
        "### Suggestive contours (`bench_features`)",
        "",
        "The analytic torus (R 30, r 12 voxels, float level set, %s) seen from 30 degrees "
        "above its plane: where the found points lie against the exact zeros of the radial "
        "curvature kr (hidden ones included)." % shapes["suggestive"]["kernel"],
        "",
        "| curves | points | length, voxels | abs(kr) / abs(k1): median | 90th percentile | "
        "largest | smallest n.v | seconds |",
        "|---|---|---|---|---|---|---|---|",
        "| %d | %d | %.1f | %.5f | %.5f | %.5f | %.3f | %.3f |" % (
            shapes["suggestive"]["curves"], shapes["suggestive"]["points"],
            shapes["suggestive"]["length"], shapes["suggestive"]["kr_over_k1_median"],
            shapes["suggestive"]["kr_over_k1_p90"], shapes["suggestive"]["kr_over_k1_max"],
            shapes["suggestive"]["min_facing"], shapes["suggestive"]["seconds"]),
        "",
        "### Cost on scans (`vdb_hatch hatch` and `draw`)",
        "",
        "Seconds and the whole process's peak from the `--report` JSON (`peak_bytes`), median "
        "of %d runs each; *lines* is the stage that finds ridges and valleys (the kernel's "
        "reconstruction it meshes included, then its mesh a region of 256 voxels at a time). "
        "foot_512 is foot upsampled to 512^3 (`--large`)." % args.repeat,
        "",
        "| volume | iso | ridges | valleys | lines s | hatch total s, without | with | "
        "hatch peak MiB, without | with | draw s, without | with |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for name, iso, path in volumes:
        volume = path or os.path.join(DATA, name + ".nrrd")
        if not os.path.exists(volume):
            lines.append("| %s | %g | (volume absent) | | | | | | | | |" % (name, iso))
            continue
        print("features: %s ..." % name, file=sys.stderr)
        plain = os.path.join(args.workdir, name + "-plain.strokes")
        withl = os.path.join(args.workdir, name + "-lines.strokes")
        rep = os.path.join(args.workdir, name + "-features.json")
        base = [cli, "hatch", volume, "--iso", str(iso)]
        a = median_report(base + ["-o", plain], rep, args.repeat, "total")
        w = median_report(base + ["-o", withl, "--lines", "ridges,valleys"], rep, args.repeat,
                          "lines")
        svg = os.path.join(args.workdir, name + "-features.svg")
        da = median_report([cli, "draw", plain, "--volume", volume, "-o", svg], rep,
                           args.repeat, "total")
        dw = median_report([cli, "draw", withl, "--volume", volume, "-o", svg], rep,
                           args.repeat, "total")
        lines.append("| %s | %g | %d | %d | %.3f | %.3f | %.3f | %.0f | %.0f | %.3f | %.3f |" % (
            name, iso, w["ridges"], w["valleys"], w["seconds"]["lines"], a["seconds"]["total"],
            w["seconds"]["total"], a["peak_bytes"] / MIB, w["peak_bytes"] / MIB,
            da["seconds"]["total"], dw["seconds"]["total"]))
    lines += silhouette_mode(args, cli)
    replace_section(args.results, "features", "\n".join(lines) + "\n")
    print("features: wrote the 'features' section of %s" % args.results, file=sys.stderr)


if __name__ == "__main__":
    main()
