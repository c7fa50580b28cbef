#!/usr/bin/env python3
"""Hard cases end to end (issue 7): runs `vdb_hatch hatch` (and `probe`) on every case of
docs/ROBUSTNESS.md and records the exit code, strokes, points, seconds and peak memory;
writes the `robustness` section of docs/RESULTS.md. The assertions live in
tests/TestHardCases.cc; this table shows what a user sees.

Usage: python3 bench/run_robustness.py [--build build]
"""

import argparse
import datetime
import json
import math
import os
import platform
import random
import resource
import struct
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path.insert(0, HERE)
from run_curvature import replace_section  # noqa: E402

DATA = os.path.join(ROOT, "..", "shared", "data")


def torus_sdf_raw(path, n, scale, nan_every=0):
    """A torus (R 20, r 8 voxels) signed distance, float32 little-endian, x fastest."""
    c = (n - 1) / 2.0
    out = bytearray()
    i = 0
    for z in range(n):
        for y in range(n):
            for x in range(n):
                rho = math.hypot(x - c, y - c)
                d = math.hypot(rho - 20.0, z - c) - 8.0
                v = max(-4.0, min(4.0, d)) * scale
                if nan_every and i % nan_every == 0 and abs(d) < 2:
                    v = float("nan")
                out += struct.pack("<f", v)
                i += 1
    with open(path, "wb") as f:
        f.write(out)


def run(cmd):
    """Exit code, wall seconds, peak RSS MiB of the child, stderr."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    t0 = time.monotonic()
    p = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    sec = time.monotonic() - t0
    peak = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    return p.returncode, sec, max(peak, before) / 1024.0, p.stderr.strip()


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--build", default=os.path.join(ROOT, "build"))
    ap.add_argument("--results", default=os.path.join(ROOT, "docs", "RESULTS.md"))
    args = ap.parse_args()
    exe = os.path.join(args.build, "tools", "vdb_hatch")
    rows = []
    with tempfile.TemporaryDirectory() as w:
        def make(shape, name, *extra):
            path = os.path.join(w, name)
            subprocess.run([exe, "make", shape, "-o", path] + list(extra), check=True,
                           stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
            return path

        cases = [
            ("sphere (umbilic everywhere)", make("sphere", "sphere.vdb", "--half-width", "5"), 0, []),
            ("plane (no curvature)", make("plane", "plane.vdb"), 0, []),
            ("one-voxel sheet", make("sheet", "sheet.nrrd", "--form", "density8"), 127.5, []),
            ("cylinder (k2 = 0)", make("cylinder", "cyl.vdb", "--half-width", "24"), 0, []),
            ("torus, 8-bit", make("torus", "torus8.nrrd", "--form", "density8"), 127.5, []),
            ("torus far from the origin (1e6 voxels)",
             make("torus", "far.vdb", "--half-width", "5", "--center", "1e6", "-1e6", "2e6"), 0, []),
            ("torus, anisotropic voxels 1 x 1 x 2",
             make("torus", "aniso.vdb", "--half-width", "5", "--spacing", "1", "1", "2"), 0, []),
        ]
        n = 64
        for scale, label in ((1.0, "torus SDF, float raw"), (1e30, "torus SDF x 1e30"),
                             (1e-30, "torus SDF x 1e-30")):
            p = os.path.join(w, "t%g.raw" % scale)
            torus_sdf_raw(p, n, scale)
            cases.append((label, p, 0, ["--dims", str(n), str(n), str(n), "--type", "float32",
                                        "--polarity", "levelset"]))
        p = os.path.join(w, "nan.raw")
        torus_sdf_raw(p, n, 1.0, nan_every=7)
        cases.append(("torus SDF with NaN voxels near the surface", p, 0,
                      ["--dims", str(n), str(n), str(n), "--type", "float32", "--polarity", "levelset"]))
        noise = os.path.join(w, "noise.raw")
        rnd = random.Random(7)
        with open(noise, "wb") as f:
            f.write(bytes(rnd.randrange(256) for _ in range(n ** 3)))
        cases.append(("pure noise, 8-bit", noise, 127.5, ["--dims", str(n), str(n), str(n)]))
        const = os.path.join(w, "const.raw")
        with open(const, "wb") as f:
            f.write(bytes([7]) * (32 ** 3))
        cases.append(("constant volume, iso on the plateau", const, 7, ["--dims", "32", "32", "32"]))
        torus8 = cases[4][1]
        for iso in (0, 255, 300, -1e300):
            cases.append(("torus 8-bit, iso %g (plateau or outside)" % iso, torus8, iso, []))
        for name, iso in (("openvdb_cube.vdb", 0), ("openvdb_icosahedron.vdb", 0),
                          ("elyg_fogTommy.vdb", 0.5), ("zeno_res.vdb", 0), ("zeno_sphere.vdb", 0)):
            path = os.path.join(DATA, "vdb", name)
            if os.path.exists(path):
                cases.append((name, path, iso, []))

        for label, path, iso, extra in cases:
            out = os.path.join(w, "o.strokes")
            rep = os.path.join(w, "o.json")
            for f in (out, rep):
                if os.path.exists(f):
                    os.remove(f)
            rc, sec, mib, err = run([exe, "hatch", path, "--iso", repr(float(iso)), "-o", out,
                                     "--report", rep, "--quiet"] + extra)
            strokes = points = "-"
            if rc == 0:
                r = json.load(open(rep))
                strokes, points = r["strokes"], r["points"]
            # probe the same volume at its centre and corners
            pts = os.path.join(w, "p.txt")
            with open(pts, "w") as f:
                f.write("0 0 0\n1e6 -1e6 2e6\n31.5 31.5 31.5\n-5 7 3\n")
            prc, _, _, _ = run([exe, "probe", path, "--points", pts, "-o", os.path.join(w, "p.csv")] + extra)
            warn = err.splitlines()[0] if err else ""
            rows.append((label, iso, rc, strokes, points, sec, mib, prc, warn))
            print("robustness: %s: exit %d, %s strokes, %.2f s" % (label, rc, strokes, sec),
                  file=sys.stderr)

    lines = ["## Hard cases end to end (issue 7)\n",
             "Written by `python3 bench/run_robustness.py` on %s (%s, %d cores): `vdb_hatch hatch` "
             "with default options on each case of docs/ROBUSTNESS.md, then `vdb_hatch probe` at "
             "four points of it. Seconds and peak memory are the whole process's. "
             "tests/TestHardCases.cc asserts the properties (finite output, counts, invariance); "
             "this is what a user sees.\n" % (datetime.date.today().isoformat(),
                                               platform.machine(), os.cpu_count()),
             "| case | iso | hatch exit | strokes | points | seconds | peak MiB | probe exit | "
             "message |",
             "|---|---|---|---|---|---|---|---|---|"]
    for label, iso, rc, strokes, points, sec, mib, prc, warn in rows:
        lines.append("| %s | %g | %d | %s | %s | %.2f | %.0f | %d | %s |" % (
            label, iso, rc, strokes, points, sec, mib, prc, warn.replace("|", "/")))
    replace_section(args.results, "robustness", "\n".join(lines))
    print("robustness: wrote the robustness section of %s" % args.results, file=sys.stderr)


if __name__ == "__main__":
    main()
