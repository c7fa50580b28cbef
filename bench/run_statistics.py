#!/usr/bin/env python3
"""Statistics hierarchy and seeding benchmarks: build time and memory on real 256^3 CT volumes,
seeding time on engine.nrrd and on one shape in volumes from 64^3 to 512^3.

Runs `vdb_hatch stats --json` (which times the build itself, load excluded) several times per
volume and kernel, and build/bench/bench_seeding; writes the `statistics` and `seeding`
sections of docs/RESULTS.md.

Usage: python3 bench/run_statistics.py [--build build] [--repeat 5]
"""

import argparse
import datetime
import json
import os
import platform
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path.insert(0, HERE)
from run_curvature import replace_section  # noqa: E402

VOLUMES = ("foot.nrrd", "aneurism.nrrd", "engine.nrrd")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--build", default=os.path.join(ROOT, "build"))
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--results", default=os.path.join(ROOT, "docs", "RESULTS.md"))
    args = ap.parse_args()
    exe = os.path.join(args.build, "tools", "vdb_hatch")
    data = os.path.join(ROOT, "..", "shared", "data", "volumes")
    lines = ["## Statistics hierarchy (issue 4)\n",
             "Written by `python3 bench/run_statistics.py` on %s (%s, %d cores). Build time is "
             "measured inside `vdb_hatch stats` (loading excluded), median of %d runs; it "
             "includes gradient and mean curvature at every voxel of every leaf. Memory is the "
             "level grids' tree memory, against the volume as a dense float array and against "
             "the sparse float grid it was loaded into.\n" % (
                 datetime.date.today().isoformat(), platform.machine(), os.cpu_count(),
                 args.repeat),
             "| volume | dims | kernel | build s (median) | levels | level-1 regions | "
             "memory MiB | / dense float volume | / sparse float grid |",
             "|---|---|---|---|---|---|---|---|---|"]
    for name in VOLUMES:
        path = os.path.join(data, name)
        if not os.path.exists(path):
            print("bench: %s missing, skipped" % path, file=sys.stderr)
            continue
        header = open(path, "rb").read(400).decode("latin-1")
        dims = [int(v) for v in header.split("sizes:")[1].split("\n")[0].split()]
        dense = dims[0] * dims[1] * dims[2] * 4
        for kernel in (None, "bspline"):
            runs = []
            for _ in range(args.repeat):
                cmd = [exe, "stats", path, "--json"] + (["--kernel", kernel] if kernel else [])
                out = subprocess.run(cmd, check=True, capture_output=True, text=True).stdout
                runs.append(json.loads(out.strip().splitlines()[-1]))
            runs.sort(key=lambda r: r["build_seconds"])
            r = runs[len(runs) // 2]
            lines.append("| %s | %s | %s%s | %.3f | %d | %d | %.2f | %.1f%% | %.1f%% |" % (
                name, "x".join(map(str, dims)), r["kernel"], " (default)" if not kernel else "",
                r["build_seconds"], len(r["levels"]), r["levels"][0]["regions"],
                r["memory_bytes"] / 1048576.0, 100.0 * r["memory_bytes"] / dense,
                100.0 * r["memory_bytes"] / r["volume_memory_bytes"]))
    replace_section(args.results, "statistics", "\n".join(lines))

    print("bench: seeding ...", file=sys.stderr)
    out = subprocess.run([os.path.join(args.build, "bench", "bench_seeding"), "--repeat",
                          str(args.repeat), "--engine", os.path.join(data, "engine.nrrd")],
                         check=True, capture_output=True, text=True).stdout
    rows = json.loads(out[:out.rindex("}") + 1])["seeding"]
    lines = ["## Seeding (issue 4)\n",
             "Written by `python3 bench/run_statistics.py`: `placeSeeds` for one iso-value with "
             "default options (B-spline placement), the hierarchy built beforehand, median of "
             "%d runs, all cores. The sphere volumes have every voxel active (a flat value of 1 "
             "around an 8-bit sphere), so the volume's size is all data: with the sphere fixed "
             "the time stays flat while the volume grows 512-fold; with the sphere scaled to "
             "the volume it grows with the surface's area (4x per doubling), not its volume "
             "(8x).\n" % args.repeat,
             "| case | volume | active voxels | seeds | cells on the surface | regions visited | "
             "ms | ms per 50K seeds |",
             "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append("| %s | %s | %d | %d | %d | %d | %.2f | %.1f |" % (
            r["case"], r["dims"], r["active_voxels"], r["seeds"], r["cells_on_surface"],
            r["regions_visited"], 1000 * r["seconds"],
            1000 * r["seconds"] * 50000 / max(1, r["seeds"])))
    replace_section(args.results, "seeding", "\n".join(lines))
    print("bench: wrote %s" % args.results, file=sys.stderr)


if __name__ == "__main__":
    main()
