#!/usr/bin/env python3
"""Tone benchmark (issue 13): how well the default hatching carries the tone of a Phong render
(tone fidelity), how coherent its strokes are, and how fast engine hatches. Writes the `tone`
section of docs/RESULTS.md and keeps the images in --workdir.

Usage: python3 bench/run_tone.py [--build build] [--repeat 3] [--volumes engine,foot]
                                 [--label before] [--workdir out/tone] [--results docs/RESULTS.md]
Needs numpy (python3-numpy; scripts/setup.sh --bench installs it).
"""

import argparse
import datetime
import json
import os
import platform
import re
import struct
import subprocess
import sys
import time
import zlib

try:
    import numpy as np
except ImportError:
    sys.exit("bench: needs numpy (apt-get install python3-numpy; run with /usr/bin/python3)")

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path.insert(0, HERE)
from run_curvature import replace_section  # noqa: E402

DATA = os.path.join(ROOT, "..", "shared", "data", "volumes")
# key, volume (a file in DATA, or a `vdb_hatch make` scene), iso, zoom: the README gallery's
# volumes and cameras (examples/gallery.sh; foot with the default azimuth), then analytic ones.
VOLUMES = (("engine", "engine", 90, 1.3), ("hydrogen_atom", "hydrogen_atom", 20, 1.5),
           ("neghip", "neghip", 40, 1.2), ("aneurism", "aneurism", 109, 1.2),
           ("foot", "foot", 38, 1.0), ("foot100", "foot", 100, 1.0),
           ("sphere8", "make sphere", 127.5, 1.0),
           ("ellipsoid8", "make ellipsoid --axes 30 20 12", 127.5, 1.0),
           ("torus8", "make torus", 127.5, 1.0))
COHERENCE = ("engine", "foot", "foot100", "hydrogen_atom")
SIZE, ERODE_PX, SIGMA_PX, RADIUS_VOXELS, MAX_QUERIES = 600, 4, 5.0, 2.0, 20000
TARGET_R, TARGET_RATIO, TARGET_TURN = 0.75, 4.0, 0.15


def run(cmd):
    """Runs a command; on failure prints it with its stderr and exits non-zero."""
    res = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    if res.returncode != 0:
        print("bench: failed (%d): %s\n%s" % (res.returncode, " ".join(cmd), res.stderr),
              file=sys.stderr)
        sys.exit(1)
    return res.stdout


def read_png_grey(path):
    """8-bit non-interlaced PNG (grey, RGB, with or without alpha) as grey 0..1: Rec. 601 luma
    of the stored values, alpha ignored. A small decoder, so the bench needs only numpy."""
    data, pos, idat = open(path, "rb").read(), 8, []
    while pos < len(data):
        n, kind = struct.unpack(">I4s", data[pos:pos + 8])
        if kind == b"IHDR":
            w, h, depth, ctype, _, _, lace = struct.unpack(">IIBBBBB", data[pos + 8:pos + 21])
        elif kind == b"IDAT":
            idat.append(data[pos + 8:pos + 8 + n])
        pos += 12 + n
    if depth != 8 or lace or ctype not in (0, 2, 4, 6):
        raise SystemExit("bench: %s: unsupported PNG (depth %d, type %d)" % (path, depth, ctype))
    bpp = {0: 1, 2: 3, 4: 2, 6: 4}[ctype]
    raw = np.frombuffer(zlib.decompress(b"".join(idat)), np.uint8).reshape(h, w * bpp + 1)
    out, prev = np.zeros((h, w * bpp), np.int64), np.zeros(w * bpp, np.int64)
    for y in range(h):
        f, cur = raw[y, 0], raw[y, 1:].astype(np.int64)
        if f == 1:    # Sub: a running sum along the row, per channel
            cur = cur.reshape(w, bpp).cumsum(axis=0).reshape(-1) & 255
        elif f == 2:  # Up
            cur = (cur + prev) & 255
        elif f in (3, 4):  # Average, Paeth: sequential along the row
            cur, up = cur.tolist(), prev.tolist()
            for i in range(len(cur)):
                a = cur[i - bpp] if i >= bpp else 0
                b, c = up[i], (up[i - bpp] if i >= bpp else 0)
                if f == 3:
                    cur[i] = (cur[i] + ((a + b) >> 1)) & 255
                else:
                    p = a + b - c
                    pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
                    cur[i] = (cur[i] + (a if pa <= pb and pa <= pc else b if pb <= pc else c)) & 255
            cur = np.array(cur, np.int64)
        out[y], prev = cur, cur
    px = out.reshape(h, w, bpp)[:, :, :3 if bpp >= 3 else 1].astype(np.float64)
    if px.shape[2] == 3:
        return px, (px @ np.array([0.299, 0.587, 0.114])) / 255.0
    return px, px[:, :, 0] / 255.0


def blur(img):
    """Separable Gaussian, sigma SIGMA_PX, truncated at 3 sigma, zero outside the image."""
    r = int(3 * SIGMA_PX)
    k = np.exp(-0.5 * (np.arange(-r, r + 1) / SIGMA_PX) ** 2)
    k /= k.sum()
    for axis in (0, 1):
        pad = np.pad(img, [(r, r) if a == axis else (0, 0) for a in (0, 1)])
        n = img.shape[axis]
        img = sum(k[i] * (pad[i:i + n] if axis == 0 else pad[:, i:i + n]) for i in range(2 * r + 1))
    return img


def erode(mask, radius):
    """Erosion by a disc of the given radius (offsets with dx^2 + dy^2 <= radius^2)."""
    h, w = mask.shape
    pad = np.pad(mask, radius, constant_values=False)
    out = np.ones_like(mask)
    for dy in range(-radius, radius + 1):
        for dx in range(-radius, radius + 1):
            if dx * dx + dy * dy <= radius * radius:
                out &= pad[radius + dy:radius + dy + h, radius + dx:radius + dx + w]
    return out


def object_mask(rgb):
    """The object's pixels in a render over a magenta background (--background 1 0 1): every
    pixel of another colour. Holes between an object's parts are background, and highlights
    saturated to white stay in."""
    return ~np.all(rgb == np.array([255, 0, 255]), axis=2)


def fidelity(drawing_png, render_png, mask_png):
    _, ink = read_png_grey(drawing_png)
    _, shade = read_png_grey(render_png)
    ink, dark = 1.0 - ink, 1.0 - shade
    mask = erode(object_mask(read_png_grey(mask_png)[0]), ERODE_PX)
    # Blur within the mask (normalised convolution), so the outlines and the background just
    # outside it do not bleed in over the blur's 15 px reach.
    weight = blur(mask.astype(np.float64))
    ink_b = blur(ink * mask)[mask] / weight[mask]
    dark_b = blur(dark * mask)[mask] / weight[mask]
    order = np.argsort(dark_b, kind="stable")
    q = len(order) // 4
    light_ink, dark_ink = ink_b[order[:q]].mean(), ink_b[order[-q:]].mean()
    ratio = dark_ink / light_ink if light_ink > 0 else (float("inf") if dark_ink > 0 else None)
    r = float(np.corrcoef(ink_b, dark_b)[0, 1]) if ink_b.std() > 0 and dark_b.std() > 0 else None
    return {"pixels": int(mask.sum()), "r": r, "dark_ink": dark_ink, "light_ink": light_ink,
            "ratio": ratio}


def read_obj_strokes(path):
    """Polylines of an OBJ from `vdb_hatch export` and whether it has groups: only those under
    `g hatch` when it has, every `l` line otherwise."""
    verts, lines, group, groups = [], [], None, False
    for row in open(path):
        if row.startswith("v "):
            verts.append([float(t) for t in row.split()[1:4]])
        elif row.startswith("g "):
            group, groups = row.split()[1], True
        elif row.startswith("l "):
            lines.append((group, [int(t) - 1 for t in row.split()[1:]]))
    verts = np.array(verts)
    return [verts[idx] for g, idx in lines if not groups or g == "hatch"], groups


def neighbour_angle(strokes, radius, rng):
    """Mean unsigned angle (0..90 deg) between a segment and the segments of other strokes whose
    midpoints lie within `radius`, over all such pairs; up to MAX_QUERIES query segments."""
    mids = np.concatenate([(s[1:] + s[:-1]) / 2 for s in strokes])
    dirs = np.concatenate([s[1:] - s[:-1] for s in strokes])
    ids = np.concatenate([np.full(len(s) - 1, i) for i, s in enumerate(strokes)])
    keep = np.linalg.norm(dirs, axis=1) > 0
    mids, dirs, ids = mids[keep], dirs[keep], ids[keep]
    dirs /= np.linalg.norm(dirs, axis=1)[:, None]
    # Grid hash with cells of the radius: every neighbour lies in the 27 cells around.
    cells = np.floor(mids / radius).astype(np.int64)
    lo_c = cells.min(axis=0) - 1
    dims = cells.max(axis=0) - lo_c + 2

    def key(c):
        c = c - lo_c
        return (c[:, 0] * dims[1] + c[:, 1]) * dims[2] + c[:, 2]
    order = np.argsort(key(cells), kind="stable")
    sorted_keys = key(cells)[order]
    queries = np.arange(len(mids))
    if len(queries) > MAX_QUERIES:
        queries = np.sort(rng.choice(queries, MAX_QUERIES, replace=False))
    total, pairs = 0.0, 0
    for off in np.array(np.meshgrid([-1, 0, 1], [-1, 0, 1], [-1, 0, 1])).reshape(3, -1).T:
        k = key(cells[queries] + off)
        lo, hi = np.searchsorted(sorted_keys, k, "left"), np.searchsorted(sorted_keys, k, "right")
        n = hi - lo
        q = np.repeat(queries, n)  # every (query, candidate) pair, the candidates by rank:
        c = order[np.repeat(lo - np.cumsum(n) + n, n) + np.arange(n.sum())]
        ok = (ids[q] != ids[c]) & (np.linalg.norm(mids[q] - mids[c], axis=1) <= radius)
        cos = np.abs(np.einsum("ij,ij->i", dirs[q[ok]], dirs[c[ok]]))
        total += np.degrees(np.arccos(np.clip(cos, 0.0, 1.0))).sum()
        pairs += int(ok.sum())
    return (total / pairs if pairs else None), pairs, len(queries), len(mids)


def voxel_size(cli, volume):
    m = re.search(r"voxel size: (\S+) (\S+) (\S+)", run([cli, "info", volume]))
    return max(float(v) for v in m.groups()) if m else 1.0


def fmt(v, spec="%.3f"):
    return "n/a" if v is None else ("inf" if v == float("inf") else spec % v)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--build", default=os.path.join(ROOT, "build"))
    ap.add_argument("--repeat", type=int, default=3, help="hatch runs timed on engine")
    ap.add_argument("--volumes", help="comma-separated keys or volume names (default: all)")
    ap.add_argument("--label", default="", help="added to the section heading (before/after)")
    ap.add_argument("--workdir", default=os.path.join(ROOT, "out", "tone"))
    ap.add_argument("--results", default=os.path.join(ROOT, "docs", "RESULTS.md"))
    args = ap.parse_args()
    cli = os.path.join(args.build, "tools", "vdb_hatch")
    view = os.path.join(args.build, "viewer", "vdb_hatch_view")
    for exe in (cli, view):
        if not os.access(exe, os.X_OK):
            sys.exit("bench: %s missing (build first: scripts/setup.sh --bench)" % exe)
    want = set(args.volumes.split(",")) if args.volumes else None
    chosen = [v for v in VOLUMES if want is None or v[0] in want or v[1] in want]
    if not chosen:
        ap.error("no volume matches --volumes %s" % args.volumes)
    os.makedirs(args.workdir, exist_ok=True)
    rng, started = np.random.default_rng(0), time.perf_counter()
    fid_rows, coh_rows, hatched = [], [], {}
    for key, source, iso, zoom in chosen:
        if source.startswith("make "):
            volume = os.path.join(args.workdir, key + ".nrrd")
            shape, *extra = source.split()[1:]
            run([cli, "make", shape] + extra + ["--form", "density8", "-o", volume])
        else:
            volume = os.path.join(DATA, source + ".nrrd")
        base = os.path.join(args.workdir, key)
        camera = ["--size", "%dx%d" % (SIZE, SIZE), "--zoom", str(zoom)]
        print("bench: %s (iso %g): hatch ..." % (key, iso), file=sys.stderr)
        t0 = time.perf_counter()
        run([cli, "hatch", volume, "--iso", str(iso), "-o", base + ".strokes", "--report",
             base + ".json", "--quiet"])
        hatch_s = time.perf_counter() - t0
        report = json.load(open(base + ".json"))
        hatched[key] = (volume, iso)
        print("bench: %s: draw, render, measure ..." % key, file=sys.stderr)
        run([cli, "draw", base + ".strokes", "--volume", volume, "-o", base + "_draw.png",
             "--quiet"] + camera)
        run([view, volume, "--iso", str(iso), "--no-strokes", "--mode", "phong", "--render",
             base + "_phong.png", "--quiet"] + camera)
        run([view, volume, "--iso", str(iso), "--no-strokes", "--mode", "phong", "--background",
             "1", "0", "1", "--render", base + "_mask.png", "--quiet"] + camera)
        fid = fidelity(base + "_draw.png", base + "_phong.png", base + "_mask.png")
        # The paper's curvature hatching on the same camera: the "before" in the same run.
        run([cli, "hatch", volume, "--iso", str(iso), "--hatching", "curvature", "-o",
             base + "_curv.strokes", "--report", base + "_curv.json", "--quiet"])
        run([cli, "draw", base + "_curv.strokes", "--volume", volume, "-o",
             base + "_curv_draw.png", "--quiet"] + camera)
        fid["curvature_r"] = fidelity(base + "_curv_draw.png", base + "_phong.png",
                                      base + "_mask.png")["r"]
        fid_rows.append((key, iso, report, hatch_s, fid))
        if key in COHERENCE:
            print("bench: %s: coherence ..." % key, file=sys.stderr)
            run([cli, "export", base + ".strokes", "-o", base + ".obj"])
            strokes, groups = read_obj_strokes(base + ".obj")
            radius = RADIUS_VOXELS * voxel_size(cli, volume)
            angle = neighbour_angle(strokes, radius, rng)
            run([cli, "export", base + "_curv.strokes", "-o", base + "_curv.obj"])
            before = neighbour_angle(read_obj_strokes(base + "_curv.obj")[0], radius, rng)[0]
            coh_rows.append((key, iso, report, angle, groups,
                             json.load(open(base + "_curv.json")), before))
        print("bench: %s: done at %.0f s" % (key, time.perf_counter() - started), file=sys.stderr)

    # Accuracy kept: on the float torus (R 30, r 12, axis z) e1 is confident everywhere, and
    # the hatches' chords should lie in the meridian planes as curvature hatching's do.
    accuracy = []
    torus = os.path.join(args.workdir, "torus_float.vdb")
    run([cli, "make", "torus", "-o", torus])
    for hatching in ("tone", "curvature"):
        base = os.path.join(args.workdir, "torus_float_" + hatching)
        run([cli, "hatch", torus, "--iso", "0", "--hatching", hatching, "-o", base + ".strokes",
             "--quiet"])
        run([cli, "export", base + ".strokes", "-o", base + ".obj"])
        angles = []
        for line in read_obj_strokes(base + ".obj")[0]:
            chord = line[1:] - line[:-1]
            length = np.linalg.norm(chord, axis=1)
            mid = 0.5 * (line[1:] + line[:-1])
            around = np.stack([-mid[:, 1], mid[:, 0], np.zeros(len(mid))], axis=1)
            around /= np.linalg.norm(around, axis=1)[:, None]
            ok = length > 0
            cos = np.abs(np.sum(chord[ok] * around[ok], axis=1)) / length[ok]
            angles.extend(np.degrees(np.arcsin(np.minimum(1.0, cos))))
        accuracy.append((hatching, len(angles), float(np.mean(angles))))

    speed = None
    if "engine" in hatched:
        volume, iso = hatched["engine"]
        runs = []
        for i in range(args.repeat):
            print("bench: engine speed, run %d of %d ..." % (i + 1, args.repeat), file=sys.stderr)
            rep = os.path.join(args.workdir, "speed_%d.json" % i)
            t0 = time.perf_counter()
            run([cli, "hatch", volume, "--iso", str(iso), "-o",
                 os.path.join(args.workdir, "speed.strokes"), "--report", rep, "--quiet"])
            runs.append((time.perf_counter() - t0, json.load(open(rep))))
        runs.sort(key=lambda r: r[0])
        speed = (runs[len(runs) // 2], [r[0] for r in runs])

    label = " — %s" % args.label if args.label else ""
    lines = ["## Tone: hatching that carries tone and form (issue 13)%s\n" % label,
             "Written by `python3 bench/run_tone.py` on %s (%s, %d cores); whole run %.0f s. "
             "Strokes from `vdb_hatch hatch VOLUME --iso V` with its defaults.\n" % (
                 datetime.date.today().isoformat(), platform.processor() or platform.machine(),
                 os.cpu_count(), time.perf_counter() - started),
             "**Tone fidelity.** `vdb_hatch draw X.strokes --volume VOLUME --size 600x600 --zoom "
             "Z -o X.png` beside `vdb_hatch_view VOLUME --iso V --no-strokes --mode phong --size "
             "600x600 --zoom Z --render R.png`, both from the default camera (azimuth 30, "
             "elevation 20); the viewer renders the surface the strokes are traced on (the "
             "hatching kernel's reconstruction). Grey = (0.299 R + 0.587 G + 0.114 B) / 255 of "
             "the PNG values. The object: the pixels of the same render over a magenta background "
             "(`--background 1 0 1`) that are not magenta, so holes between parts are background "
             "and highlights saturated to white are object, eroded by a disc of radius 4 px (offsets "
             "dx^2 + dy^2 <= 16) so outlines do not count. Ink = 1 - grey of the drawing, "
             "darkness = 1 - grey of the render, both blurred by a Gaussian of sigma 5 px "
             "truncated at 3 sigma (15 px) normalised over the eroded object (blur(x mask) / "
             "blur(mask)), so the silhouettes and background outside it do not bleed in (contour "
             "lines inside it count as ink). `r`: the Pearson correlation of blurred ink with "
             "blurred darkness over the object's pixels; the quarters are those pixels ranked by "
             "blurred darkness, the ink columns their mean blurred ink. Targets: r >= %.2f, "
             "dark / light >= %g.\n" % (TARGET_R, TARGET_RATIO),
             "`r, curvature`: the same r for `--hatching curvature` (the paper's method, the "
             "default before issue 13).\n",
             "| volume | iso | strokes | pixels | r | r, curvature | ink, darkest quarter | ink, "
             "lightest quarter | dark / light | target met? | hatch s |", "|---" * 11 + "|"]
    for key, iso, rep, hatch_s, f in fid_rows:
        miss = [n for n, v, t in (("r", f["r"], TARGET_R), ("ratio", f["ratio"], TARGET_RATIO))
                if v is None or v < t]
        lines.append("| %s | %g | %d | %d | %s | %s | %.4f | %.4f | %s | %s | %.2f |" % (
            key, iso, rep["strokes"], f["pixels"], fmt(f["r"]), fmt(f["curvature_r"]),
            f["dark_ink"], f["light_ink"],
            fmt(f["ratio"], "%.2f"), "yes" if not miss else "no (%s)" % ", ".join(miss), hatch_s))
    lines += ["", "**Coherence.** `turn stops`: stroke ends from the turn limit over all stroke "
              "ends (the report's `stops`; target <= %d%%). `neighbour angle`: strokes exported "
              "with `vdb_hatch export` to OBJ (only the `g hatch` group when the file has groups), "
              "each segment's midpoint and line direction; for up to %d segments drawn at random "
              "(seed 0), every segment of another stroke whose midpoint lies within %g voxels, "
              "and the mean unsigned angle between the lines (0..90 deg) over all those pairs. "
              "`angle over`: which strokes the angle compares. `curvature`: the same figures "
              "for `--hatching curvature` in the same run (the target: a lower angle than it).\n"
              % (100 * TARGET_TURN, MAX_QUERIES, RADIUS_VOXELS),
              "| volume | iso | strokes (cross) | turn stops | turn stops, curvature | target "
              "met? | segments / stroke | segments / stroke, curvature | neighbour angle deg | "
              "neighbour angle, curvature | lower? | angle over | pairs (queries / segments) | "
              "hatch seconds total |", "|---" * 14 + "|"]

    def turn_share(rep):
        stops = rep["stops"]
        return stops.get("turn", 0) / max(1, sum(stops.values()))
    for key, iso, rep, (angle, pairs, queries, segs), groups, curv, before in coh_rows:
        turn = turn_share(rep)
        lower = angle is not None and before is not None and angle < before
        lines.append("| %s | %g | %d (%d) | %.1f%% | %.1f%% | %s | %.2f | %.2f | %s | %s | %s | %s "
                     "| %d (%d / %d) | %.3f |"
                     % (key, iso, rep["strokes"], rep.get("cross_hatches", 0), 100 * turn,
                        100 * turn_share(curv), "yes" if turn <= TARGET_TURN else "no",
                        rep["mean_segments_per_stroke"], curv["mean_segments_per_stroke"],
                        fmt(angle, "%.1f"), fmt(before, "%.1f"), "yes" if lower else "no",
                        "hatches" if groups else "all strokes", pairs, queries, segs,
                        rep["seconds"]["total"]))
    lines += ["", "**Accuracy kept.** `vdb_hatch make torus` (float level set, R 30, r 12), hatched "
              "with the defaults of each method; the mean angle of the hatch chords (the OBJ's "
              "`g hatch` segments) to the meridian planes. Target for tone: <= 0.05 deg.\n",
              "| hatching | hatch segments | mean angle to the meridian, deg |", "|---|---|---|"]
    for hatching, n, angle in accuracy:
        lines.append("| %s | %d | %.4f |" % (hatching, n, angle))
    if speed:
        (wall, rep), walls = speed
        stages = list(rep["seconds"])
        lines += ["", "**Speed.** `vdb_hatch hatch engine.nrrd --iso 90` end to end: wall time, "
                  "median of %d runs (min..max), and the median run's report `seconds`.\n"
                  % args.repeat,
                  "| volume | wall s | " + " | ".join(stages) + " |",
                  "|---|---|" + "---|" * len(stages),
                  "| engine | %.3f (%.3f..%.3f) | " % (wall, min(walls), max(walls))
                  + " | ".join("%.3f" % rep["seconds"][s] for s in stages) + " |"]
    replace_section(args.results, "tone", "\n".join(lines) + "\n")
    print("bench: wrote the tone section of %s (%.0f s)" % (
        args.results, time.perf_counter() - started), file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
