#!/usr/bin/env python3
"""Tracing benchmarks (issue 5): stroke accuracy on the analytic torus, the tolerance table,
closed loops, tracing speed, stroke-file size against the float volume, and `vdb_hatch hatch`
end to end on engine.nrrd.

Runs build/bench/bench_tracing (accuracy, tolerance, speed; in process, medians) and the
`vdb_hatch hatch` program on real volumes (its --report JSON); writes the `tracing` section of
docs/RESULTS.md.

Usage: python3 bench/run_tracing.py [--build build] [--repeat 5]
"""

import argparse
import datetime
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path.insert(0, HERE)
from run_curvature import replace_section  # noqa: E402

DATA = os.path.join(ROOT, "..", "shared", "data", "volumes")
# Volumes and iso-values for the file-size table (../shared/data/README.md).
SIZE_CASES = (("foot.nrrd", 38), ("aneurism.nrrd", 109), ("bonsai.nrrd", 78),
              ("engine.nrrd", 90), ("hydrogen_atom.nrrd", 20), ("neghip.nrrd", 40))


def hatch(exe, volume, iso, workdir, extra=()):
    out = os.path.join(workdir, "b.strokes")
    report = os.path.join(workdir, "b.json")
    subprocess.run([exe, "hatch", volume, "--iso", str(iso), "-o", out, "--report", report,
                    "--quiet"] + list(extra), check=True)
    with open(report) as f:
        return json.load(f)


def nrrd_voxels(path):
    with open(path, "rb") as f:
        head = f.read(2000).decode("latin-1")
    for line in head.splitlines():
        if line.startswith("sizes:"):
            n = 1
            for s in line.split(":")[1].split():
                n *= int(s)
            return n, "x".join(line.split(":")[1].split())
    raise ValueError(path)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--build", default=os.path.join(ROOT, "build"))
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--results", default=os.path.join(ROOT, "docs", "RESULTS.md"))
    args = ap.parse_args()
    exe = os.path.join(args.build, "tools", "vdb_hatch")
    bench = os.path.join(args.build, "bench", "bench_tracing")
    engine = os.path.join(DATA, "engine.nrrd")
    cmd = [bench, "--repeat", str(args.repeat)]
    if os.path.exists(engine):
        cmd += ["--engine", engine]
    print("bench: bench_tracing ...", file=sys.stderr)
    b = json.loads(subprocess.run(cmd, check=True, stdout=subprocess.PIPE).stdout)

    lines = ["## Tracing (issue 5)\n",
             "Written by `python3 bench/run_tracing.py` on %s (%s, %d cores); tracing times are "
             "medians of %d runs in process (`bench/bench_tracing.cc`), seeding excluded. Scores "
             "are against the exact torus (R = 30, r = 12 voxels, about the z axis): distance of "
             "stroke points to the surface and the share on its front side (outside); chord angle "
             "of hatch segments to the meridian (the analytic e1 line) and of cross-hatch "
             "segments to the parallel (e2); distance of hatch points from their seed's meridian "
             "plane (the analytic line through the seed); the deepest chord midpoint below the "
             "surface (negative: inside)." % (
                 datetime.date.today().isoformat(), platform.machine(), os.cpu_count(),
                 args.repeat)]

    rows = b["tolerance"]
    default = [r for r in rows if r["tolerance"] == 0.01 and r["control"] == "default"]
    lines += ["\n### Accuracy at the default options\n",
              "| scene | kernel | field | strokes (cross) | points | segments / stroke | "
              "distance (voxel) | outside | hatch angle (deg) | cross angle (deg) | "
              "off the seed's meridian (voxel) | deepest chord (voxel) |",
              "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in default:
        lines.append("| %s | %s | %s | %d (%d) | %d | %.2f | %.4f | %.1f%% | %.4f | %.4f | %.5f | %.4f |" % (
            r["scene"], r["kernel"], r["field"], r["strokes"], r["cross"], r["points"],
            r["segments_per_stroke"], r["distance"], 100 * r["outside"], r["hatch_angle"],
            r["cross_angle"], r["plane_deviation"], r["worst_dip"]))
    lines.append("\nOn the 8-bit torus the reconstructed iso-surface itself lies a few hundredths "
                 "of a voxel from the exact one on either side, so 'outside' there measures that "
                 "offset, not the tracer: the tracer keeps points outside its own surface.")

    lp = b["loops"]
    lines += ["\n### Strokes that close around the tube\n",
              "No turn limit and room for three turns: %d of %d strokes came back to their seed "
              "and closed. Drift: the farthest point from the seed's meridian plane is %.4f voxel "
              "on average over the loops (worst %.4f); the loop's length differs from 2 pi r by "
              "%.3f voxel on average (the polyline and the 0.03-voxel offset); the closing "
              "segment is %.2f voxel long." % (lp["closed"], lp["strokes"], lp["mean_worst_plane"],
                                                lp["worst_plane"], lp["length_error"],
                                                lp["closing_step"])]

    lines += ["\n### Tolerance\n",
              "`default`: the step is bounded by the RK4(3) error estimate and by the chord rule "
              "(sagitta h^2 |k| / 8 within 0.02 voxel, steps 0.05 to 2 voxels). `rk`: the error "
              "estimate alone, steps up to 8 voxels. Cached field.\n",
              "| scene | tolerance (voxel) | control | points / stroke | steps rejected | "
              "hatch angle (deg) | off the seed's meridian (voxel) | deepest chord (voxel) | ms |",
              "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        if r["field"] != "cached":
            continue
        lines.append("| %s | %g | %s | %.2f | %d | %.4f | %.5f | %.4f | %.1f |" % (
            r["scene"], r["tolerance"], r["control"], r["points"] / max(1, r["strokes"]),
            r["rejected"], r["hatch_angle"], r["plane_deviation"], r["worst_dip"],
            1000 * r["seconds"]))
    lines.append("\nOn smooth data the chord rule, not the error estimate, sets the step: the "
                 "estimate stays under every tolerance in the table at steps the chord rule "
                 "allows. Without the chord rule steps grow to the whole stroke side and chords "
                 "cut a third of a voxel into the surface, which a depth test would hide.")

    lines += ["\n### Speed\n",
              "| scene | kernel | field | threads | seeds | strokes | points | seconds | "
              "seconds per 50K strokes | field samples | cache MiB |",
              "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in b["speed"]:
        if not r:
            continue
        lines.append("| %s | %s | %s | %s | %d | %d | %d | %.3f | %.3f | %d | %.1f |" % (
            r["scene"], r["kernel"], r["field"], "all" if r["threads"] == 0 else r["threads"],
            r["seeds"], r["strokes"], r["points"], r["seconds"],
            r["seconds"] * 50000 / max(1, r["strokes"]), r["samples"], r["cache_mib"]))

    with tempfile.TemporaryDirectory() as work:
        lines += ["\n### Stroke file size and `vdb_hatch hatch` end to end\n",
                  "Default options. Size against the volume as dense float voxels; times from "
                  "the command's own report, median of %d runs (load, hierarchy, seeding, "
                  "tracing, write)." % args.repeat,
                  "\n| volume | dims | iso | kernel | seeds | strokes (cross) | points | "
                  "segments / stroke | bytes | / float volume | total s | load | hierarchy | "
                  "seeding | tracing | write |",
                  "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
        for name, iso in SIZE_CASES:
            path = os.path.join(DATA, name)
            if not os.path.exists(path):
                print("bench: %s missing, skipped" % path, file=sys.stderr)
                continue
            print("bench: hatch %s ..." % name, file=sys.stderr)
            runs = [hatch(exe, path, iso, work) for _ in range(args.repeat)]
            r = runs[-1]
            sec = {k: statistics.median(x["seconds"][k] for x in runs) for k in r["seconds"]}
            voxels, dims = nrrd_voxels(path)
            lines.append("| %s | %s | %g | %s | %d | %d (%d) | %d | %.2f | %d | 1/%.1f | %.3f | "
                         "%.3f | %.3f | %.3f | %.3f | %.3f |" % (
                             name, dims, iso, r["options"]["kernel"], r["seeds"], r["strokes"],
                             r["cross_hatches"], r["points"], r["mean_segments_per_stroke"],
                             r["bytes"], 4.0 * voxels / r["bytes"], sec["total"], sec["load"],
                             sec["hierarchy"], sec["seeding"], sec["tracing"], sec["write"]))
    replace_section(args.results, "tracing", "\n".join(lines))
    print("bench: wrote the tracing section of %s" % args.results, file=sys.stderr)


if __name__ == "__main__":
    main()
