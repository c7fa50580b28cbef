#!/usr/bin/env python3
"""Curvature benchmark: ours (bench_curvature) beside Teem's gage and OpenVDB's stencil.

Runs build/bench/bench_curvature, which writes the analytic scenes, near-surface points and
exact curvatures and measures our kernels; runs Teem's gage (bench/teem/teem_probe.py) on the
same volumes and points with its cubic B-spline and C4 hexic kernels; scores every result with
the same rules; and writes the `curvature` section of docs/RESULTS.md.

Usage: python3 bench/run_curvature.py [--build build] [--points 4000] [--rate-points 200000]
"""

import argparse
import csv
import datetime
import json
import math
import os
import platform
import re
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
TEEM_KERNELS = ("bspline", "c4hexic")


def read_truth(path):
    with open(path) as f:
        return [dict((k, float(v)) for k, v in row.items()) for row in csv.DictReader(f)]


def angle_deg(a, b):
    na = math.sqrt(sum(x * x for x in a))
    nb = math.sqrt(sum(x * x for x in b))
    if na == 0 or nb == 0:
        return 90.0
    c = min(1.0, abs(sum(x * y for x, y in zip(a, b))) / (na * nb))
    return math.degrees(math.acos(c))


def score_teem(truth, teem_csv, form):
    """Teem measures curvature against -grad f and orders k1 >= k2 by value: for a signed
    distance (negative inside) that flips signs; we then name k1 the larger magnitude."""
    sign = -1.0 if form.startswith("float") else 1.0
    with open(teem_csv) as f:
        rows = list(csv.DictReader(f))
    angles, k1err, k2err = [], 0.0, 0.0
    for t, r in zip(truth, rows):
        ka, kb = sign * float(r["k1"]), sign * float(r["k2"])
        da = (float(r["e1x"]), float(r["e1y"]), float(r["e1z"]))
        db = (float(r["e2x"]), float(r["e2y"]), float(r["e2z"]))
        if any(math.isnan(v) for v in (ka, kb)):
            ka = kb = 0.0
        k1, k2, e1 = (ka, kb, da) if abs(ka) >= abs(kb) else (kb, ka, db)
        k1err += abs(k1 - t["k1"]) / abs(t["k1"])
        k2err += abs(k2 - t["k2"])
        if t["directional"] > 0.5:
            angles.append(angle_deg(e1, (t["e1x"], t["e1y"], t["e1z"])))
    n = len(truth)
    out = {"k1_rel": k1err / n, "k2_abs": k2err / n, "directional": len(angles)}
    if angles:
        angles.sort()
        out["e1_mean_deg"] = sum(angles) / len(angles)
        out["e1_p95_deg"] = angles[min(len(angles) - 1, int(0.95 * len(angles)))]
    else:
        out["e1_mean_deg"] = out["e1_p95_deg"] = 0.0
    return out


def run_teem(volume, points, kernel, out_csv, repeat):
    cmd = [sys.executable, os.path.join(HERE, "teem", "teem_probe.py"), "--volume", volume,
           "--points", points, "--kernel", kernel, "-o", out_csv, "--repeat", str(repeat)]
    res = subprocess.run(cmd, check=True, capture_output=True, text=True)
    return json.loads(res.stdout.strip().splitlines()[-1])


def fmt(v, digits=3):
    if v == 0:
        return "0"
    if abs(v) >= 100:
        return "%.0f" % v
    return "%.*g" % (digits, v)


def median_report(cmd, report, repeat, key="total"):
    """Runs `cmd` (a vdb_hatch command) `repeat` times with `--report report --quiet` and
    returns the report of the run whose `key` seconds are the median (its other stages with
    it), the way every bench quotes a command's stages."""
    reports = []
    for _ in range(repeat):
        subprocess.run(cmd + ["--report", report, "--quiet"], check=True,
                       stdout=subprocess.PIPE, stderr=subprocess.PIPE)
        with open(report) as f:
            reports.append(json.load(f))
    reports.sort(key=lambda r: r["seconds"][key])
    return reports[len(reports) // 2]


def replace_section(path, name, body):
    begin, end = "<!-- BEGIN %s -->" % name, "<!-- END %s -->" % name
    text = open(path).read() if os.path.exists(path) else (
        "# Results\n\nEvery figure here is written by a script in bench/; do not edit by hand.\n")
    block = "%s\n%s\n%s" % (begin, body.rstrip(), end)
    if begin in text:
        text = re.sub(re.escape(begin) + ".*?" + re.escape(end), lambda m: block, text,
                      flags=re.S)
    else:
        text = text.rstrip() + "\n\n" + block + "\n"
    with open(path, "w") as f:
        f.write(text)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--build", default=os.path.join(ROOT, "build"))
    ap.add_argument("--points", type=int, default=4000)
    ap.add_argument("--rate-points", type=int, default=200000)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--workdir", default=os.path.join(ROOT, "out", "bench"))
    ap.add_argument("--results", default=os.path.join(ROOT, "docs", "RESULTS.md"))
    args = ap.parse_args()
    os.makedirs(args.workdir, exist_ok=True)
    ours_json = os.path.join(args.workdir, "ours.json")
    print("bench: measuring our kernels ...", file=sys.stderr)
    subprocess.run([os.path.join(args.build, "bench", "bench_curvature"), "--workdir",
                    args.workdir, "--points", str(args.points), "--rate-points",
                    str(args.rate_points), "--json", ours_json], check=True)
    ours = json.load(open(ours_json))

    rows = []      # (scene, kernel, result, is_peer)
    rates = {}
    voxel_rows = []
    for sc in ours["scenes"]:
        scene = "%s %s" % (sc["shape"], {"float": "float level set",
                                         "float-band3": "float level set, 3-voxel band",
                                         "uint8": "8-bit"}[sc["form"]])
        truth = read_truth(sc["truth"])
        for k in sc["kernels"]:
            rows.append((scene, k["kernel"], k, False))
            if "rate_1thread" in k:
                rates.setdefault(scene, {})[k["kernel"]] = (k["rate_1thread"], k["rate_all"])
        for tk in TEEM_KERNELS:
            print("bench: Teem gage %s on %s ..." % (tk, scene), file=sys.stderr)
            out_csv = os.path.join(args.workdir, "teem_%s_%s_%s.csv" % (sc["shape"], sc["form"], tk))
            run_teem(sc["volume"], sc["points"], tk, out_csv, 1)
            res = score_teem(truth, out_csv, sc["form"])
            if sc["shape"] == "torus" and sc["form"] != "float-band3":
                rate_pts = sc["volume"][:-len(".nrrd")] + ".rate.pts"
                timing = run_teem(sc["volume"], rate_pts, tk, out_csv + ".rate.csv", args.repeat)
                # curvdir1 alone makes gage compute gradient, Hessian, k1, k2 and e1: the
                # closest single query to one of our probes (which return all of them).
                rates.setdefault(scene, {})["Teem " + tk] = (
                    timing["items"]["curvdir1"]["probes_per_second"], None)
            rows.append((scene, "Teem " + tk, res, True))
        voxel_rows.append((scene, sc["voxel_centres"]))

    lines = []
    lines.append("## Curvature: speed against error (issue 3)\n")
    lines.append("Written by `python3 bench/run_curvature.py` on %s (%s, %d cores). "
                 "%d points per scene within half a voxel of the iso-surface, off-grid; "
                 "e1 errors over points where |k1| - |k2| >= 5%% of |k1| (none on the sphere). "
                 "Float shapes are level sets (band half-width 6 voxels, and 3 for the row so "
                 "marked), 8-bit shapes are "
                 "density ramps round(255 (1 - Phi(phi / 1 voxel))). Torus R = 30, r = 12 voxels; "
                 "ellipsoid semi-axes 30, 22, 15; sphere r = 20; hyperboloid saddle a = b = 12, "
                 "c = 16.\n" % (datetime.date.today().isoformat(), platform.processor() or
                                platform.machine(), os.cpu_count(), args.points))
    lines.append("| scene | kernel | e1 mean (deg) | e1 p95 (deg) | k1 mean rel. error | "
                 "k2 mean abs. error (1/voxel) |")
    lines.append("|---|---|---|---|---|---|")
    for scene, kernel, r, peer in rows:
        name = "**%s**" % kernel if peer else kernel
        e1 = fmt(r["e1_mean_deg"]) if r["directional"] else "-"
        p95 = fmt(r["e1_p95_deg"]) if r["directional"] else "-"
        lines.append("| %s | %s | %s | %s | %s%% | %s |" % (
            scene, name, e1, p95, fmt(100 * r["k1_rel"]), fmt(r["k2_abs"])))
    lines.append("")
    lines.append("### Probe throughput (arbitrary points, torus, %d probes, median of %d runs)\n"
                 % (args.rate_points, args.repeat))
    lines.append("Ours: value, gradient, Hessian, k1, k2, e1, e2 and flags per probe, in "
                 "process. Teem: `teem-gprobe` with item `curvdir1` (which computes gradient, "
                 "Hessian, k1, k2 and e1), process start and volume load subtracted; "
                 "single-threaded.\n")
    lines.append("| scene | kernel | probes/s, 1 thread | probes/s, all cores | "
                 "ratio to Teem same kernel |")
    lines.append("|---|---|---|---|---|")
    for scene, table in rates.items():
        teem_b = table.get("Teem bspline", (None,))[0]
        for kernel, (one, allc) in table.items():
            ratio = ""
            if kernel == "bspline" and teem_b:
                ratio = "%.2fx (1 thread %.2fx)" % (allc / teem_b, one / teem_b)
            lines.append("| %s | %s | %s | %s | %s |" % (
                scene, kernel, "%.3g" % one, "%.3g" % allc if allc else "-", ratio))
    lines.append("")
    lines.append("Paired rounds, for the ratio the issue asks for: each round measures ours "
                 "(bspline, median of 5 runs in process) and then Teem's (bspline, curvdir1) on "
                 "the same %d points, so both see the machine in the same state; the ratio is "
                 "the median over %d rounds.\n" % (args.rate_points, args.repeat))
    lines.append("| scene | ours probes/s, all cores (median) | ours, 1 thread | Teem probes/s "
                 "(median) | ratio all cores (median, min..max) | ratio 1 thread (median) |")
    lines.append("|---|---|---|---|---|---|")
    for form in ("float", "uint8"):
        print("bench: paired rate rounds, torus %s ..." % form, file=sys.stderr)
        rate_dir = os.path.join(args.workdir, "rate")
        os.makedirs(rate_dir, exist_ok=True)
        base = os.path.join(rate_dir, "torus_" + form)
        ours_all, ours_one, teem, ratios, ratios_one = [], [], [], [], []
        for _ in range(args.repeat):
            subprocess.run([os.path.join(args.build, "bench", "bench_curvature"), "--workdir",
                            rate_dir, "--points", str(args.points), "--rate-points",
                            str(args.rate_points), "--only", "torus_%s:bspline" % form,
                            "--json", base + ".json"], check=True)
            k = json.load(open(base + ".json"))["scenes"][0]["kernels"][0]
            t = run_teem(base + ".nrrd", base + ".rate.pts", "bspline", base + ".teem.csv",
                         1)["items"]["curvdir1"]["probes_per_second"]
            ours_all.append(k["rate_all"])
            ours_one.append(k["rate_1thread"])
            teem.append(t)
            ratios.append(k["rate_all"] / t)
            ratios_one.append(k["rate_1thread"] / t)
        med = lambda v: sorted(v)[len(v) // 2]
        lines.append("| torus %s | %.3g | %.3g | %.3g | %.2fx (%.2f..%.2f) | %.2fx |" % (
            "float level set" if form == "float" else "8-bit", med(ours_all), med(ours_one),
            med(teem), med(ratios), min(ratios), max(ratios), med(ratios_one)))
    lines.append("")
    lines.append("### At voxel centres: OpenVDB's CurvatureStencil beside ours\n")
    lines.append("`math::CurvatureStencil::principalCurvatures` gives magnitudes only; both "
                 "scored on max(|k|) at active voxels within half a voxel of the surface.\n")
    lines.append("| scene | voxels | OpenVDB k1 rel. error | ours (bspline) k1 rel. error |")
    lines.append("|---|---|---|---|")
    for scene, v in voxel_rows:
        lines.append("| %s | %d | %s%% | %s%% |" % (scene, v["voxels"],
                                                    fmt(100 * v["openvdb_k1_rel"]),
                                                    fmt(100 * v["ours_k1_rel"])))
    print("bench: bulk curvature at every voxel ...", file=sys.stderr)
    bulk = json.loads(subprocess.run(
        [os.path.join(args.build, "bench", "bench_bulk"), "--repeat", str(args.repeat), "--foot",
         os.path.join(ROOT, "..", "shared", "data", "volumes", "foot.nrrd")],
        check=True, capture_output=True, text=True).stdout)
    lines.append("")
    lines.append("### Bulk: k1, k2 and flags at every active voxel (median of %d runs)\n"
                 % args.repeat)
    lines.append("`forEachLeafCurvature`: derivatives by separable passes over each leaf's "
                 "padded block, curvature values from the trace and norm of the geometry "
                 "tensor (no directions), TBB over leaves, with a per-leaf reduction as the "
                 "statistics hierarchy does.\n")
    lines.append("| volume | active voxels | kernel | seconds, all cores | seconds, 1 thread | "
                 "voxels/s, all cores |")
    lines.append("|---|---|---|---|---|---|")
    for b in bulk["bulk"]:
        lines.append("| %s | %d | %s | %.3f | %.3f | %.3g |" % (
            b["volume"], b["active_voxels"], b["kernel"], b["seconds_all"],
            b["seconds_1thread"], b["active_voxels"] / b["seconds_all"]))
    replace_section(args.results, "curvature", "\n".join(lines))
    print("bench: wrote %s" % args.results, file=sys.stderr)


if __name__ == "__main__":
    main()
