#!/usr/bin/env python3
"""MPI benchmark (issue 15): `mpirun -np N vdb_hatch hatch` and `draw` for N = 1, 2, 3 on this
machine, the stroke file and the drawing against one process's, wall times per stage; and a model of 64 ranks on a
4096^3 volume: work per rank and halo bytes. Writes the `mpi` section of docs/RESULTS.md.

Usage: python3 bench/run_mpi.py [--build build] [--repeat 3]
(run bench/run_scale.py first: it makes the 18M-voxel torus this uses)
"""

import argparse
import datetime
import filecmp
import json
import os
import platform
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path.insert(0, HERE)
from run_curvature import replace_section  # noqa: E402

DATA = os.path.join(ROOT, "..", "shared", "data", "volumes")
ENV = dict(os.environ, OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1",
           OMPI_MCA_btl_vader_single_copy_mechanism="none")


def hatch(cli, ranks, threads, volume, iso, out, report):
    return launch([cli, "hatch", volume, "--iso", str(iso), "-o", out, "--report", report,
                   "--quiet", "--threads", str(threads)], ranks, report)


def draw(cli, ranks, threads, strokes, volume, out, report):
    return launch([cli, "draw", strokes, "--volume", volume, "-o", out, "--report", report,
                   "--quiet", "--threads", str(threads)], ranks, report)


def launch(cmd, ranks, report):
    """Runs @a cmd alone (ranks 0) or under mpirun, and returns its report."""
    if ranks > 0:
        # Open MPI binds each of up to 2 ranks to a core by default, which would hold a rank's
        # TBB threads to one core: unbound, ranks x threads is what the row says.
        cmd = ["mpirun", "-np", str(ranks), "--oversubscribe", "--bind-to", "none"] + cmd
    subprocess.run(cmd, check=True, env=ENV, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    with open(report) as f:
        return json.load(f)


def median_run(repeat, *args, run=hatch):
    runs = sorted((run(*args) for _ in range(repeat)), key=lambda r: r["seconds"]["total"])
    return runs[len(runs) // 2]


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--build", default=os.path.join(ROOT, "build"))
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--workdir", default=os.path.join(ROOT, "out", "bench", "scale"))
    ap.add_argument("--results", default=os.path.join(ROOT, "docs", "RESULTS.md"))
    args = ap.parse_args()
    cli = os.path.join(args.build, "tools", "vdb_hatch")
    w = args.workdir
    os.makedirs(w, exist_ok=True)
    torus = os.path.join(w, "torus_18m.vdb")
    if not os.path.exists(torus):
        subprocess.run([cli, "make", "torus", "--major", "480", "--minor", "160", "-o", torus],
                       check=True, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    volumes = (("engine", os.path.join(DATA, "engine.nrrd"), 90),
               ("torus_18m", torus, 0))
    lines = [
        "## MPI",
        "",
        "Written by `python3 bench/run_mpi.py` on %s (%s, %d cores); median of %d runs; Open "
        "MPI from Debian, `mpirun -np N --oversubscribe --bind-to none`; the speed-up is against one "
        "process without mpirun and with 1 thread. Each rank loads the volume and builds "
        "the hierarchy and seeds itself (replicated); the direction field's first pass and the "
        "tracing are split by region (contiguous shares of the sorted band blocks and of each "
        "phase's tiles) and gathered, so every rank holds every stroke and the first writes. "
        "*threads* is TBB's per rank: this machine has 2 cores, so 2 and 3 ranks of 1 thread "
        "compare with 1 rank of 1 thread, and 2 or 3 ranks of 2 threads oversubscribe." % (
            datetime.date.today().isoformat(), platform.machine(), os.cpu_count(), args.repeat),
        "",
        "| volume | ranks | threads | same bytes as 1 process | hierarchy s | field s | "
        "tracing s | total s | speed-up of field + tracing |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for name, path, iso in volumes:
        one = os.path.join(w, "mpi_%s_one.strokes" % name)
        base = median_run(args.repeat, cli, 0, 1, path, iso, one, os.path.join(w, "mpi.json"))
        base_work = base["seconds"]["field"] + base["seconds"]["tracing"]
        for ranks, threads in ((1, 1), (2, 1), (3, 1), (1, 2), (2, 2)):
            out = os.path.join(w, "mpi_%s_%d_%d.strokes" % (name, ranks, threads))
            r = median_run(args.repeat, cli, ranks, threads, path, iso, out,
                           os.path.join(w, "mpi.json"))
            s = r["seconds"]
            work = s["field"] + s["tracing"]
            lines.append("| %s | %d | %d | %s | %.2f | %.2f | %.2f | %.2f | %.2fx |" % (
                name, r["ranks"], threads, "yes" if filecmp.cmp(one, out, shallow=False) else "NO",
                s["hierarchy"], s["field"], s["tracing"], s["total"], base_work / work))
    # draw: the strokes one process traced, drawn as SVG.
    lines += [
        "",
        "### draw",
        "",
        "`mpirun -np N vdb_hatch draw` of the strokes above (one process's) as SVG, with the same "
        "options: each rank meshes a share of the contours' regions and finds their segments, "
        "and tests a share of the lines for visibility, and all gather the rest; every rank "
        "reconstructs the surface and chains the contours itself (replicated).",
        "",
        "| volume | ranks | threads | same bytes as 1 process | surface s | strokes s | "
        "contours s | silhouettes s | total s | speed-up of surface + strokes + contours + "
        "silhouettes |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    stages = ("surface", "strokes", "contours", "silhouettes")
    for name, path, iso in volumes:
        strokes = os.path.join(w, "mpi_%s_one.strokes" % name)
        one = os.path.join(w, "mpi_%s_one.svg" % name)
        report = os.path.join(w, "mpi_draw.json")
        base = median_run(args.repeat, cli, 0, 1, strokes, path, one, report, run=draw)
        base_work = sum(base["seconds"][k] for k in stages)
        for ranks, threads in ((1, 1), (2, 1), (3, 1), (1, 2), (2, 2)):
            out = os.path.join(w, "mpi_%s_%d_%d.svg" % (name, ranks, threads))
            r = median_run(args.repeat, cli, ranks, threads, strokes, path, out, report, run=draw)
            s = r["seconds"]
            lines.append("| %s | %d | %d | %s | %.2f | %.2f | %.2f | %.2f | %.2f | %.2fx |" % (
                name, r["ranks"], threads, "yes" if filecmp.cmp(one, out, shallow=False) else "NO",
                s["surface"], s["strokes"], s["contours"], s["silhouettes"], s["total"],
                base_work / sum(s[k] for k in stages)))
    # The model: a dense 8-bit 4096^3 volume over 64 ranks as 4 x 4 x 4 bricks of 1024^3,
    # each with the kernel's apron (gauss:1 reaches 3 voxels, the B-splines 2), against
    # slabs of 64 x 4096 x 4096.
    n, ranks = 4096, 64
    brick = n // 4
    lines += [
        "",
        "### Model: 64 ranks on a 4096^3 volume",
        "",
        "Per rank, for a dense volume split into 4 x 4 x 4 bricks of 1024^3 or into 64 slabs "
        "of 64 x 4096^2, each read with the kernel's apron of a voxels (gauss:1: 3; the "
        "B-splines: 2). *halo* is the apron's voxels, read by two ranks; at 1 byte (8-bit) and "
        "4 bytes (float).",
        "",
        "| split | apron | voxels per rank | halo voxels per rank | halo MiB, 8-bit | "
        "halo MiB, float | halo / own |",
        "|---|---|---|---|---|---|---|",
    ]
    own = n ** 3 // ranks
    for split in ("bricks", "slabs"):
        for apron in (2, 3):
            if split == "bricks":
                halo = (brick + 2 * apron) ** 3 - brick ** 3
            else:
                halo = 2 * apron * n * n
            lines.append("| %s | %d | %.2fG | %.1fM | %.0f | %.0f | %.1f%% |" % (
                split, apron, own / 1e9, halo / 1e6, halo / 1048576.0, 4 * halo / 1048576.0,
                100.0 * halo / own))
    foot = os.path.join(w, "foot_512.json")  # bench/run_scale.py's report
    if os.path.exists(foot):
        with open(foot) as f:
            r = json.load(f)
        rate = 512 ** 3 / (r["seconds"]["load"] + r["seconds"]["hierarchy"])
        lines += ["", "At the rate measured for foot at 512^3 in \"Scale\" (load plus hierarchy "
                  "%.0fM voxels/s on this machine's 2 cores), one rank's %.2fG voxels take %.0f s "
                  "before seeding; a 64-rank run reads %.1f%% more than the volume (bricks, apron "
                  "3)." % (rate / 1e6, own / 1e9, own / rate,
                           100.0 * ((brick + 6) ** 3 - brick ** 3) / brick ** 3)]
    replace_section(args.results, "mpi", "\n".join(lines))
    print("mpi: wrote the mpi section of %s" % args.results, file=sys.stderr)


if __name__ == "__main__":
    main()
