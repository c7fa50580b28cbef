#!/usr/bin/env python3
"""Checks teem_probe.py against analytic curvatures on synthetic volumes it writes itself.

  python3 bench/teem/check_synthetic.py            # accuracy checks, both kernels
  python3 bench/teem/check_synthetic.py --bench    # also 128^3, 100k points, timing
  python3 bench/teem/check_synthetic.py --workdir D --keep   # keep volumes/points/CSVs in D

Volumes are raw little-endian NRRDs whose voxel (i,j,k) sits at world
origin + (i*sx, j*sy, k*sz) (written with 'space directions'/'space origin',
one case with 'spacings' only).  Exit status 0 when every check passes.
Standard library only.
"""

import argparse
import array
import csv
import json
import math
import os
import random
import re
import shutil
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
PROBE = os.path.join(HERE, "teem_probe.py")


def write_volume(path, sizes, spacing, origin, func, uchar=False, spacings_only=False):
    nx, ny, nz = sizes
    xs = [origin[0] + i * spacing[0] for i in range(nx)]
    vals = array.array("B" if uchar else "f")
    for k in range(nz):
        z = origin[2] + k * spacing[2]
        for j in range(ny):
            y = origin[1] + j * spacing[1]
            row = [func(x, y, z) for x in xs]
            if uchar:
                row = [max(0, min(255, int(round(v)))) for v in row]
            vals.extend(row)
    if not uchar and sys.byteorder != "little":
        vals.byteswap()
    lines = ["NRRD0004", "type: %s" % ("unsigned char" if uchar else "float"),
             "dimension: 3", "sizes: %d %d %d" % tuple(sizes)]
    if spacings_only:
        if any(o != 0 for o in origin):
            raise ValueError("spacings-only volumes have origin 0")
        lines.append("spacings: %r %r %r" % tuple(spacing))
    else:
        lines += ["space: 3D-right-handed",
                  "space directions: (%r,0,0) (0,%r,0) (0,0,%r)" % tuple(spacing),
                  "space origin: (%r,%r,%r)" % tuple(origin)]
    lines += ["encoding: raw", "endian: little", "", ""]
    with open(path, "wb") as f:
        f.write("\n".join(lines).encode())
        f.write(vals.tobytes())


def sphere_sdf(c, r):
    return lambda x, y, z: math.sqrt((x - c[0]) ** 2 + (y - c[1]) ** 2 + (z - c[2]) ** 2) - r


def torus_sdf(c, R, r):
    # torus around the z axis through c
    return lambda x, y, z: math.sqrt((math.hypot(x - c[0], y - c[1]) - R) ** 2
                                     + (z - c[2]) ** 2) - r


def sphere_points(c, r, n, rng):
    pts = []
    for _ in range(n):
        v = [rng.gauss(0, 1) for _ in range(3)]
        s = math.sqrt(sum(a * a for a in v))
        pts.append(tuple(c[i] + r * v[i] / s for i in range(3)))
    return pts


def torus_points(c, R, r, n, rng):
    """Returns [(point, theta, phi)]: theta around the tube (0 = outer equator), phi around z."""
    out = []
    for _ in range(n):
        th = rng.uniform(0, 2 * math.pi)
        ph = rng.uniform(0, 2 * math.pi)
        rho = R + r * math.cos(th)
        out.append(((c[0] + rho * math.cos(ph), c[1] + rho * math.sin(ph),
                     c[2] + r * math.sin(th)), th, ph))
    return out


def write_points(path, pts):
    with open(path, "w") as f:
        f.write("# x y z (world)\n")
        for p in pts:
            f.write("%r %r %r\n" % p)


def run_probe(vol, pts_path, kernel, out_csv, repeat=1):
    res = subprocess.run([sys.executable, PROBE, "--volume", vol, "--points", pts_path,
                          "--kernel", kernel, "-o", out_csv, "--repeat", str(repeat)],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, universal_newlines=True)
    if res.returncode != 0:
        raise RuntimeError("teem_probe failed:\n" + res.stderr)
    timing = json.loads(res.stdout.strip().splitlines()[-1])
    with open(out_csv) as f:
        rows = [{k: float(v) for k, v in row.items()} for row in csv.DictReader(f)]
    return rows, timing


def csv_name(work, label, kernel):
    return os.path.join(work, re.sub(r"[^A-Za-z0-9]+", "_", label).strip("_") + "_" + kernel
                        + ".csv")


def absdot(a, b):
    na = math.sqrt(sum(x * x for x in a))
    nb = math.sqrt(sum(x * x for x in b))
    return abs(sum(x * y for x, y in zip(a, b))) / (na * nb)


class Report:
    def __init__(self):
        self.failed = 0

    def check(self, name, value, limit, ok):
        status = "ok  " if ok else "FAIL"
        if not ok:
            self.failed += 1
        print("  %s %-44s %.5g (limit %g)" % (status, name, value, limit))


def stats(errs):
    return max(errs), math.sqrt(sum(e * e for e in errs) / len(errs))


def check_sphere(rep, label, vol, pts, kernel, expect_k, tol, work, mean_tol=None):
    """tol bounds |k - expect_k|; mean_tol (quantized data) bounds the mean curvature instead,
    with tol then bounding the sign-preserving spread."""
    ppath = os.path.join(work, "sphere_pts.txt")
    write_points(ppath, pts)
    rows, _ = run_probe(vol, ppath, kernel, csv_name(work, label, kernel))
    print("%s [%s] expect k1 = k2 = %+.4f" % (label, kernel, expect_k))
    e = [abs(r[k] - expect_k) for r in rows for k in ("k1", "k2")]
    mx, rms = stats(e)
    rep.check("max |k - expected|", mx, tol, mx <= tol)
    if mean_tol is None:
        rep.check("rms |k - expected|", rms, tol / 2, rms <= tol / 2)
    else:
        mh = abs(sum(r["k1"] + r["k2"] for r in rows) / (2 * len(rows)) - expect_k)
        rep.check("|avg over points of (k1+k2)/2 - expected|", mh, mean_tol, mh <= mean_tol)
        sg = min(r[k] * expect_k for r in rows for k in ("k1", "k2"))
        rep.check("min k*expected (sign right everywhere)", sg, 0, sg > 0)
    order = min(r["k1"] - r["k2"] for r in rows)
    rep.check("min (k1 - k2) (k1 >= k2)", order, 0, order >= 0)
    print("    mean k1 %.5f  mean k2 %.5f" % (sum(r["k1"] for r in rows) / len(rows),
                                            sum(r["k2"] for r in rows) / len(rows)))


def check_torus(rep, label, vol, samples, kernel, R, r, sdf, tol, work):
    """sdf=True: gage k1 = -cos/(R+r cos) along the parallel, k2 = -1/r along the meridian.
    density (sdf=False): k1 = +1/r along the meridian, k2 = +cos/(R+r cos) along the parallel."""
    ppath = os.path.join(work, "torus_pts.txt")
    write_points(ppath, [s[0] for s in samples])
    rows, _ = run_probe(vol, ppath, kernel, csv_name(work, label, kernel))
    ek, ed = [], []
    for row, (_p, th, ph) in zip(rows, samples):
        k_mer = 1.0 / r
        k_par = math.cos(th) / (R + r * math.cos(th))
        meridian = (-math.sin(th) * math.cos(ph), -math.sin(th) * math.sin(ph), math.cos(th))
        parallel = (-math.sin(ph), math.cos(ph), 0.0)
        if sdf:
            exp = (-k_par, -k_mer, parallel, meridian)
        else:
            exp = (k_mer, k_par, meridian, parallel)
        ek += [abs(row["k1"] - exp[0]), abs(row["k2"] - exp[1])]
        ed += [1 - absdot((row["e1x"], row["e1y"], row["e1z"]), exp[2]),
               1 - absdot((row["e2x"], row["e2y"], row["e2z"]), exp[3])]
    print("%s [%s] %s" % (label, kernel,
                          "k1=-cos/(R+r cos) (e1 parallel), k2=-1/r (e2 meridian)" if sdf else
                          "k1=+1/r (e1 meridian), k2=+cos/(R+r cos) (e2 parallel)"))
    mx, rms = stats(ek)
    rep.check("max |k - expected|", mx, tol, mx <= tol)
    rep.check("rms |k - expected|", rms, tol / 2, rms <= tol / 2)
    mx, rms = stats(ed)
    rep.check("max (1 - |e . expected|)", mx, 0.01, mx <= 0.01)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--bench", action="store_true", help="also time 100k points on 128^3")
    ap.add_argument("--bench-only", action="store_true", help="only the timing run")
    ap.add_argument("--bench-points", type=int, default=100000)
    ap.add_argument("--bench-size", type=int, default=128)
    ap.add_argument("--workdir", help="where to write files (default: a temp dir)")
    ap.add_argument("--keep", action="store_true", help="keep the work directory")
    args = ap.parse_args()
    work = args.workdir or tempfile.mkdtemp(prefix="teem_check_")
    os.makedirs(work, exist_ok=True)
    rng = random.Random(12345)
    rep = Report()
    try:
        if not args.bench_only:
            n = (48, 48, 48)
            # sphere r=10, centred in the volume, spacing 1,1,1, origin 0
            c = (23.5, 23.5, 23.5)
            v = os.path.join(work, "sphere_sdf_s111.nrrd")
            write_volume(v, n, (1, 1, 1), (0, 0, 0), sphere_sdf(c, 10))
            sp = sphere_points(c, 10, 300, rng)
            # sphere r=10 (world), spacing 1,1,2, non-zero origin
            o2 = (-7.25, 3.0, 11.5)
            c2 = (o2[0] + 23.5, o2[1] + 23.5, o2[2] + 47.0)
            v2 = os.path.join(work, "sphere_sdf_s112.nrrd")
            write_volume(v2, n, (1, 1, 2), o2, sphere_sdf(c2, 10))
            sp2 = sphere_points(c2, 10, 300, rng)
            # the same with a 'spacings'-only header (origin 0)
            c3 = (23.5, 23.5, 47.0)
            v3 = os.path.join(work, "sphere_sdf_s112_spacings.nrrd")
            write_volume(v3, n, (1, 1, 2), (0, 0, 0), sphere_sdf(c3, 10), spacings_only=True)
            sp3 = sphere_points(c3, 10, 300, rng)
            # density sphere, unsigned char: 128 inside-positive ramp of 20 per unit
            v4 = os.path.join(work, "sphere_density_u8.nrrd")
            f = sphere_sdf(c, 10)
            write_volume(v4, n, (1, 1, 1), (0, 0, 0), lambda x, y, z: 128 - 20 * f(x, y, z),
                         uchar=True)
            # torus R=12, r=5 around z through the centre, SDF and density
            R, r = 12.0, 5.0
            vt = os.path.join(work, "torus_sdf.nrrd")
            g = torus_sdf(c, R, r)
            write_volume(vt, n, (1, 1, 1), (0, 0, 0), g)
            vd = os.path.join(work, "torus_density.nrrd")
            write_volume(vd, n, (1, 1, 1), (0, 0, 0), lambda x, y, z: -g(x, y, z))
            ts = torus_points(c, R, r, 400, rng)
            for kernel in ("bspline", "c4hexic"):
                check_sphere(rep, "sphere SDF spacing 1,1,1", v, sp, kernel, -0.1, 0.005, work)
                check_sphere(rep, "sphere SDF spacing 1,1,2 origin offset", v2, sp2, kernel, -0.1,
                             0.01, work)
                check_sphere(rep, "sphere SDF spacing 1,1,2 'spacings' hdr", v3, sp3, kernel,
                             -0.1, 0.01, work)
                # 8-bit quantization makes single principal curvatures noisy
                check_sphere(rep, "sphere density uchar", v4, sp, kernel, 0.1, 0.099, work,
                             mean_tol=0.002)
                check_torus(rep, "torus SDF R=12 r=5", vt, ts, kernel, R, r, True, 0.01, work)
                check_torus(rep, "torus density R=12 r=5", vd, ts, kernel, R, r, False, 0.01,
                            work)
            # a point outside must come back as NaN, the others in order
            pp = os.path.join(work, "outside.txt")
            with open(pp, "w") as fo:
                fo.write("%r %r %r\n1000 0 0\n%r %r %r\n" % (sp[0] + sp[1]))
            rows, _ = run_probe(v, pp, "bspline", os.path.join(work, "outside.csv"))
            ok = (len(rows) == 3 and math.isnan(rows[1]["k1"]) and
                  abs(rows[0]["k1"] + 0.1) < 0.005 and abs(rows[2]["x"] - sp[1][0]) < 1e-12)
            print("outside point -> NaN row, order kept")
            rep.check("outside handling (1 = ok)", 1.0 if ok else 0.0, 1, ok)
        if args.bench or args.bench_only:
            m = args.bench_size
            c = ((m - 1) / 2.0,) * 3
            R, r = 0.3 * m, 0.12 * m
            vb = os.path.join(work, "bench_torus_%d.nrrd" % m)
            write_volume(vb, (m, m, m), (1, 1, 1), (0, 0, 0), torus_sdf(c, R, r))
            pb = os.path.join(work, "bench_pts.txt")
            write_points(pb, [s[0] for s in torus_points(c, R, r, args.bench_points, rng)])
            for kernel in ("bspline", "c4hexic"):
                _, timing = run_probe(vb, pb, kernel, os.path.join(work, "bench.csv"), repeat=3)
                print("bench %d^3 float, %d points, %s: %s"
                      % (m, args.bench_points, kernel, json.dumps(timing)))
        print("%s: %d check(s) failed" % ("FAILED" if rep.failed else "PASSED", rep.failed))
        return 1 if rep.failed else 0
    finally:
        if args.keep or args.workdir:
            print("files in %s" % work)
        else:
            shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    sys.exit(main())
