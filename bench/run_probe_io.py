#!/usr/bin/env python3
"""probe as a whole process against teem-gprobe (issue 16, item 7): 200000 random points in
engine.nrrd, cubic B-spline on both sides (ours `--kernel bspline`, gage's bspl3 with item
curvdir1, which computes gradient, Hessian and the principal curvatures). Ours is timed with
text in and CSV out, with NRRD in and out, and with .npy in and out; Teem's with its own NRRD
in and out. Paired rounds: each round runs all of them back to back on the same points, so
that every ratio compares runs that saw the machine in the same state; the figures are
medians over the rounds. One-point runs give each program's fixed cost (start and volume
load). Writes the `probe_io` section of docs/RESULTS.md.

Usage: python3 bench/run_probe_io.py [--build build] [--rounds 5] [--points 200000]
"""

import argparse
import datetime
import os
import random
import shutil
import statistics
import struct
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path.insert(0, HERE)
from run_curvature import replace_section  # noqa: E402

ENGINE = os.path.join(ROOT, "..", "shared", "data", "volumes", "engine.nrrd")


def write_points(work, points):
    """The same points as text, a 3 x N double NRRD (gprobe's -pi) and an N x 3 .npy."""
    text = os.path.join(work, "points.txt")
    with open(text, "w") as f:
        f.write("".join("%r %r %r\n" % p for p in points))
    flat = struct.pack("<%dd" % (3 * len(points)), *[c for p in points for c in p])
    nrrd = os.path.join(work, "points.nrrd")
    with open(nrrd, "wb") as f:
        f.write(b"NRRD0004\ntype: double\ndimension: 2\nsizes: 3 %d\nendian: little\n"
                b"encoding: raw\n\n" % len(points))
        f.write(flat)
    npy = os.path.join(work, "points.npy")
    header = "{'descr': '<f8', 'fortran_order': False, 'shape': (%d, 3), }" % len(points)
    header += " " * (63 - (10 + len(header)) % 64) + "\n"
    with open(npy, "wb") as f:
        f.write(b"\x93NUMPY\x01\x00" + struct.pack("<H", len(header)) + header.encode() + flat)
    return {"text": text, "nrrd": nrrd, "npy": npy}


# glibc's malloc asks for transparent huge pages with this tunable (read at process start, so
# it can only be given from outside): a fifth as many page faults on this VM.
HUGE_PAGES = dict(os.environ, GLIBC_TUNABLES="glibc.malloc.hugetlb=1")


def relocation_count(cmd):
    """The symbol relocations the dynamic loader processes to start @a cmd (LD_DEBUG)."""
    run = subprocess.run(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                         env=dict(os.environ, LD_DEBUG="statistics"))
    for line in run.stderr.splitlines():
        if "final number of relocations:" in line:
            return "{:,}".format(int(line.split(":")[-1]))
    return "an unknown number of"


def openvdb_symbol_relocations(cli):
    """Symbol (not relative) relocations in the libopenvdb that @a cli loads (readelf)."""
    ldd = subprocess.run(["ldd", cli], capture_output=True, text=True).stdout
    for line in ldd.splitlines():
        if "libopenvdb" in line and "=>" in line:
            lib = os.path.realpath(line.split("=>")[1].split()[0])
            out = subprocess.run(["readelf", "-rW", lib], capture_output=True, text=True).stdout
            return "{:,}".format(sum(1 for l in out.splitlines()
                                     if l[:1] in "0123456789abcdef" and " R_X86_64_" in l
                                     and "RELATIVE" not in l))
    return "?"


def timed(cmd, env=None):
    t = time.perf_counter()
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                   env=env)
    return time.perf_counter() - t


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--build", default=os.path.join(ROOT, "build"))
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--points", type=int, default=200000)
    ap.add_argument("--results", default=os.path.join(ROOT, "docs", "RESULTS.md"))
    args = ap.parse_args()
    cli = os.path.join(args.build, "tools", "vdb_hatch")
    gprobe = shutil.which("teem-gprobe")
    if not gprobe:
        sys.exit("run_probe_io: teem-gprobe (teem-apps) is not installed")
    rng = random.Random(1)
    points = [(rng.uniform(10, 245), rng.uniform(10, 245), rng.uniform(10, 117))
              for _ in range(args.points)]
    with tempfile.TemporaryDirectory() as work:
        files = write_points(work, points)
        os.mkdir(os.path.join(work, "one"))
        one = write_points(os.path.join(work, "one"), points[:1])

        def ours(inp, out):
            return [cli, "probe", ENGINE, "--kernel", "bspline", "--points", inp,
                    "-o", os.path.join(work, out)]

        def teem(inp):
            return [gprobe, "-v", "0", "-i", ENGINE, "-k", "scalar", "-q", "curvdir1",
                    "-k00", "bspl3", "-k11", "bspl3d", "-k22", "bspl3dd", "-pi", inp,
                    "-t", "double", "-o", os.path.join(work, "teem.nrrd")]

        runs = {
            "teem": teem(files["nrrd"]),
            "csv": ours(files["text"], "out.csv"),
            "nrrd": ours(files["nrrd"], "out.nrrd"),
            "npy": ours(files["npy"], "out.npy"),
            "teem one": teem(one["nrrd"]),
            "ours one": ours(one["nrrd"], "one.nrrd"),
            "ours start": [cli, "--version"],
            "csv thp": ours(files["text"], "out.csv"),
            "nrrd thp": ours(files["nrrd"], "out.nrrd"),
        }
        times = {k: [] for k in runs}
        marginal = {k: [] for k in ("csv", "nrrd", "npy")}
        ratios = {k: [] for k in ("csv", "nrrd", "npy", "csv thp", "nrrd thp")}
        for _ in range(args.rounds):
            t = {k: timed(cmd, HUGE_PAGES if k.endswith("thp") else None)
                 for k, cmd in runs.items()}
            for k in runs:
                times[k].append(t[k])
            for k in ratios:
                ratios[k].append(t["teem"] / t[k])
            # The cost per point beyond the fixed cost, each side's one-point run subtracted.
            for k in ("csv", "nrrd", "npy"):
                marginal[k].append((t["teem"] - t["teem one"]) / (t[k] - t["ours one"]))
        sizes = {k: os.path.getsize(os.path.join(work, n))
                 for k, n in (("csv", "out.csv"), ("nrrd", "out.nrrd"), ("npy", "out.npy"))}
    med = statistics.median
    label = {"csv": "text points in, CSV out", "nrrd": "NRRD points in, NRRD out",
             "npy": ".npy points in, .npy out",
             "csv thp": "text in, CSV out, `GLIBC_TUNABLES=glibc.malloc.hugetlb=1`",
             "nrrd thp": "NRRD in and out, `GLIBC_TUNABLES=glibc.malloc.hugetlb=1`"}
    lines = ["## Probe I/O against teem-gprobe (issue 16)", "",
             "Written by `python3 bench/run_probe_io.py` on %s (%d cores): %d random points "
             "in engine.nrrd (256 x 256 x 128, gzip), cubic B-spline on both sides; whole "
             "processes, %d paired rounds, medians. Teem: `teem-gprobe -q curvdir1` with "
             "bspl3 kernels, NRRD in and out, one thread. Ours: `vdb_hatch probe --kernel "
             "bspline`, all cores, writing all 16 columns." % (
                 datetime.date.today(), os.cpu_count(), args.points, args.rounds), "",
             "| ours | seconds | Teem seconds | Teem / ours (median, min..max) | output MB |",
             "|---|---|---|---|---|"]
    for k in ("csv", "nrrd", "npy", "csv thp", "nrrd thp"):
        lines.append("| %s | %.3f | %.3f | **%.2fx** (%.2f..%.2f) | %.1f |" % (
            label[k], med(times[k]), med(times["teem"]), med(ratios[k]), min(ratios[k]),
            max(ratios[k]), sizes[k.split()[0]] / 1e6))
    relocations = relocation_count([cli, "--version"])
    lines += ["", "Fixed cost (one point: start, volume load, write): Teem %.3f s, ours %.3f s, "
              "of which %.3f s is starting the process (`vdb_hatch --version`: the dynamic "
              "loader binds %s symbols; Debian's libopenvdb, linked with BIND_NOW, holds %s "
              "symbol relocations). Ours then builds a sparse grid of the whole scan; Teem probes "
              "the dense array it read. Per point beyond the fixed cost (each side's one-point "
              "run subtracted), Teem / ours is %.2fx for CSV, %.2fx for NRRD and %.2fx for "
              ".npy. The tunable rows show what page faults cost on this VM: glibc's malloc "
              "asks for transparent huge pages only when told at process start." % (
                  med(times["teem one"]), med(times["ours one"]), med(times["ours start"]),
                  relocations, openvdb_symbol_relocations(cli), med(marginal["csv"]), med(marginal["nrrd"]),
                  med(marginal["npy"]))]
    replace_section(args.results, "probe_io", "\n".join(lines))
    print("\n".join(lines))


if __name__ == "__main__":
    main()
