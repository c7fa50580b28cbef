#!/usr/bin/env python3
"""Scale benchmark (issue 15): peak memory and seconds per stage against volume size, for
dense 8-bit scans (foot at 256^3, upsampled to 512^3 and with --large 1024^3) and sparse level-set tori of 10M and
18M active voxels (100M with --large); the 18M torus and foot at 512^3 under --memory-limit;
drawing the foot scans; what `make` costs.
Peak memory is the whole process's (getrusage), against the grid's own (OpenVDB memUsage).
Writes the `scale` section of docs/RESULTS.md.

Usage: python3 bench/run_scale.py [--build build] [--repeat 3] [--large] [--largest]
(--large adds foot at 1024^3 and the 100M-voxel torus; --largest foot at 2048^3, 8 GiB of
8-bit samples whose grid takes more than half this machine's memory, and a limit it cannot
keep)
"""

import argparse
import datetime
import filecmp
import json
import os
import platform
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path.insert(0, HERE)
from run_curvature import median_report, replace_section  # noqa: E402

DATA = os.path.join(ROOT, "..", "shared", "data", "volumes")
MIB = 1048576.0
# name, major, minor: active voxels grow with major x minor (18.2M at 480 x 160)
TORI = (("torus_10m", 360, 120), ("torus_18m", 480, 160))
LARGE = (("torus_100m", 1120, 380),)
# (scene, limits): "2x" is twice the scene's grid, the peak issue 15 asks for
LIMITS = (("torus_18m", ("1G", "900M", "800M", "750M")), ("foot_512", ("700M", "600M", "2x")))
LARGE_LIMITS = (("foot_1024", ("2x",)),)
LARGEST_LIMITS = (("foot_2048", ()),)  # its default limit binds: the row shows it kept
SINGLE_RUN = ("torus_100m", "foot_1024", "foot_2048")  # a minute or more each: one run
# --largest: a limit under foot at 2048^3's grid, refused while the grid is read
REFUSED = ("foot_2048", "10G")


def timed(cmd):
    t0 = time.monotonic()
    subprocess.run(cmd, check=True, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    return time.monotonic() - t0


def hatch_row(cli, name, volume, iso, out, repeat, extra=()):
    strokes = os.path.join(out, name + ".strokes")
    r = median_report([cli, "hatch", volume, "--iso", str(iso), "-o", strokes] + list(extra),
                      os.path.join(out, name + ".json"), repeat)
    return r, strokes


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--build", default=os.path.join(ROOT, "build"))
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--large", action="store_true",
                    help="also the 100M-voxel torus and foot at 1024^3 (minutes, about 12 GB)")
    ap.add_argument("--largest", action="store_true",
                    help="also foot at 2048^3 (an 8 GiB file; about 8 minutes, 18 GB)")
    ap.add_argument("--workdir", default=os.path.join(ROOT, "out", "bench", "scale"))
    ap.add_argument("--results", default=os.path.join(ROOT, "docs", "RESULTS.md"))
    args = ap.parse_args()
    os.makedirs(args.workdir, exist_ok=True)
    cli = os.path.join(args.build, "tools", "vdb_hatch")
    w = args.workdir

    print("scale: scenes ...", file=sys.stderr)
    make = []
    scenes = []  # (label, kind, path, iso)
    for name, major, minor in TORI + (LARGE if args.large else ()):
        path = os.path.join(w, name + ".vdb")
        seconds = timed([cli, "make", "torus", "--major", str(major), "--minor", str(minor),
                         "-o", path])
        make.append((name, major, minor, seconds))
        scenes.append((name, "level set, torus R %d r %d" % (major, minor), path, 0))
    sizes = ["512", "1024"] if args.large else ["512"]
    if args.largest:
        sizes.append("2048")
    subprocess.run([os.path.join(ROOT, "scripts", "upsample.sh"), w] + sizes, check=True)
    dense = [("foot_256", "8-bit CT, 256^3", os.path.join(DATA, "foot.nrrd"), 60)]
    for n in sizes:
        dense.append(("foot_%s" % n, "8-bit CT upsampled, %s^3" % n,
                      os.path.join(w, "foot_%s.nrrd" % n), 60))
    scenes = dense + scenes

    print("scale: hatching ...", file=sys.stderr)
    rows = []
    unlimited = {}  # name: (report, strokes, volume, iso)
    for name, kind, path, iso in scenes:
        repeat = 1 if name in SINGLE_RUN else args.repeat
        r, strokes = hatch_row(cli, name, path, iso, w, repeat)
        rows.append((name, kind, r, repeat))
        unlimited[name] = (r, strokes, path, iso)

    print("scale: memory limits ...", file=sys.stderr)
    limited = []  # (scene, limit, report, same bytes)
    for name, limits in (LIMITS + (LARGE_LIMITS if args.large else ()) +
                         (LARGEST_LIMITS if args.largest else ())):
        free, free_strokes, path, iso = unlimited[name]
        limited.append((name, "none (default %.0f GiB)" % (free["memory_limit"] / MIB / 1024),
                        free, True))
        for limit in limits:
            label = limit
            if limit == "2x":
                limit = "%dM" % int(2 * free["volume_bytes"] / MIB)
                label = limit + " (2x grid)"
            repeat = 1 if name in SINGLE_RUN else args.repeat
            r, strokes = hatch_row(cli, "%s_%s" % (name, limit), path, iso, w, repeat,
                                   ["--memory-limit", limit])
            limited.append((name, label, r, filecmp.cmp(strokes, free_strokes, shallow=False)))
    print("scale: drawing ...", file=sys.stderr)
    drawn = []  # (scene, options, report or None, refusal message)

    def draw(name, options, cmd, report, repeat):
        """Appends the drawing's row; True when it was drawn, False when refused."""
        try:
            drawn.append((name, " ".join(options), median_report(cmd + options, report, repeat),
                          ""))
            return True
        except subprocess.CalledProcessError as e:
            said = [l for l in e.stderr.decode().splitlines() if l.startswith("vdb_hatch:")]
            drawn.append((name, " ".join(options), None,
                          said[0][len("vdb_hatch: "):] if said else str(e)))
            return False

    for name, _, _, _ in dense:
        _, strokes, path, _ = unlimited[name]
        repeat = 1 if name in SINGLE_RUN else args.repeat
        report = os.path.join(w, name + "_draw.json")
        cmd = [cli, "draw", strokes, "--volume", path, "-o", os.path.join(w, name + ".svg")]
        # The default limit can refuse the contours' mesh of the largest scan.
        if not draw(name, [], cmd, report, repeat):
            draw(name, ["--no-silhouettes"], cmd, report, repeat)
    refused = None  # (scene, limit, exit code, seconds, peak MiB, message, wrote a file)
    if args.largest:
        name, limit = REFUSED
        path = unlimited[name][2]
        out = os.path.join(w, "refused.strokes")
        t0 = time.monotonic()
        p = subprocess.run(["/usr/bin/time", "-f", "peak %M", cli, "hatch", path, "--iso", "60",
                            "-o", out, "--memory-limit", limit],
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        seconds = time.monotonic() - t0
        said = [l for l in p.stderr.splitlines() if l.startswith("vdb_hatch:")]
        peak = [int(l.split()[1]) / 1024 for l in p.stderr.splitlines() if l.startswith("peak ")]
        refused = (name, limit, p.returncode, seconds, peak[0] if peak else 0,
                   said[0][len("vdb_hatch: "):] if said else "", os.path.exists(out))

    lines = [
        "## Scale",
        "",
        "Written by `python3 bench/run_scale.py%s` on %s (%s, %d cores); median of %d runs "
        "(1 for the 100M torus and foot at 1024^3 and 2048^3). `vdb_hatch hatch` with default "
        "options at the iso-value shown; "
        "peak is the whole process's resident maximum, *grid* the loaded OpenVDB grid's own "
        "memory (`volume_bytes` in the report)." % (
            (" --large" if args.large else "") + (" --largest" if args.largest else ""),
            datetime.date.today().isoformat(),
            platform.machine(), os.cpu_count(), args.repeat),
        "",
        "### Memory and seconds per stage against size",
        "",
        "| volume | kind | active voxels | grid MiB | peak MiB | peak / grid | grid leaves kept | "
        "load s | hierarchy s | seeding s | trim s | field s | tracing s | total s | cache MiB | "
        "cache blocks | completions |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for name, kind, r, _ in rows:
        s = r["seconds"]
        leaves = r.get("leaves", 0)
        kept = "%.0f%%" % (100.0 * (leaves - r["trimmed_leaves"]) / leaves) if leaves else "-"
        lines.append("| %s | %s | %.1fM | %.0f | %.0f | %.1fx | %s | %.2f | %.2f | %.2f | %.2f | "
                     "%.2f | %.2f | %.2f | %.0f | %d | %d |" % (
                         name, kind, r.get("active_voxels", 0) / 1e6, r["volume_bytes"] / MIB,
                         r["peak_bytes"] / MIB, r["peak_bytes"] / r["volume_bytes"], kept,
                         s["load"], s["hierarchy"], s["seeding"], s.get("trim", 0.0), s["field"],
                         s["tracing"], s["total"], r["cache_bytes"] / MIB, r["cache_blocks"],
                         r.get("cache_completions", 0)))
    lines += ["", "*grid leaves kept* is the share of the grid's leaves hatch keeps once the seeds "
              "are placed, those within tracing's reach of the surface and on the active box's "
              "faces (`trimmed_leaves` in the report, docs/TRACING.md), *trim s* what finding them "
              "took. *cache MiB* is the field cache's arena at its largest; a block keeps only its "
              "voxels within 3 voxels of the surface, and *completions* counts the blocks "
              "computed again in full because a stroke's cell reached past them "
              "(docs/TRACING.md). Issue 15 asks a peak of at most 2x the grid; without a limit "
              "it is %.1fx to %.1fx here." % (
                  min(r["peak_bytes"] / r["volume_bytes"] for _, _, r, _ in rows),
                  max(r["peak_bytes"] / r["volume_bytes"] for _, _, r, _ in rows))]
    largest = max(rows, key=lambda row: row[2]["active_voxels"])
    lines += ["", "The largest volume hatched here: %s (%s), %.1fM active voxels, in %.0f s at a "
              "peak of %.1f GiB of this machine's %.0f GiB." % (
                  largest[0], largest[1], largest[2]["active_voxels"] / 1e6,
                  largest[2]["seconds"]["total"], largest[2]["peak_bytes"] / MIB / 1024,
                  os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES") / MIB / 1024)]
    lines += ["", "### Throughput of dense 8-bit input", "",
              "Load plus hierarchy in voxels of the box per second, and `vdb_hatch stats` (load, "
              "hierarchy, summary) as a whole process against `teem-unu minmax` reading the same "
              "file, median of %d runs each (one at 1024^3 and 2048^3); the file is in the page "
              "cache where it fits beside the run. The physical limit is "
              "one read of the file at memory speed: *one read* is `dd bs=4M` of it into "
              "/dev/null (a copy out of the page cache), and *read-limited* the box's voxels "
              "over that time. *stats peak / grid* is `stats`' resident peak against the "
              "loaded grid's memory, with the hierarchy's passes under the default limit." %
              args.repeat, "",
              "| volume | voxels | load + hierarchy M voxels/s | stats s | stats peak / grid "
              "(passes) | teem-unu minmax s | stats / minmax | one read s | "
              "read-limited M voxels/s | stats / one read |",
              "|---|---|---|---|---|---|---|---|---|---|"]
    for name, kind, r, _ in rows:
        if not name.startswith("foot_"):
            continue
        n = int(name.split("_")[1])
        path = os.path.join(DATA, "foot.nrrd") if n == 256 else os.path.join(w, name + ".nrrd")
        rate = n ** 3 / (r["seconds"]["load"] + r["seconds"]["hierarchy"])
        repeat = 1 if name in SINGLE_RUN else args.repeat

        def median(cmd):
            return sorted(timed(cmd) for _ in range(repeat))[repeat // 2]

        stats = median([cli, "stats", path])
        stats_report = json.loads(subprocess.run([cli, "stats", path, "--json"], check=True,
                                                 stdout=subprocess.PIPE).stdout)
        stats_peak = stats_report["peak_bytes"] / stats_report["volume_memory_bytes"]
        unu = median(["teem-unu", "minmax", path])
        read = median(["dd", "if=" + path, "of=/dev/null", "bs=4M"])
        lines.append("| %s | %d^3 | %.0f | %.2f | %.1fx (%d) | %.2f | %.1fx | %.3f | %.0f | "
                     "%.0fx |" % (
                         name, n, rate / 1e6, stats, stats_peak, stats_report["hierarchy_passes"],
                         unu, stats / unu, read, n ** 3 / read / 1e6, stats / read))
    lines += [
        "",
        "### Under `--memory-limit`",
        "",
        "The field cache keeps to what the limit leaves it and evicts (CLOCK); blocks evicted "
        "are computed again, so *cache blocks* counts computations. Where the limit leaves the "
        "statistics hierarchy no room for its accumulators, it is built in two passes (the same "
        "levels). *same bytes* compares the stroke file with the one written without a limit; "
        "*peak / limit* is against the limit in MiB.",
        "",
        "| volume | limit | peak MiB | peak / limit | peak / grid | hierarchy passes | "
        "hierarchy s | cache MiB | cache blocks | evictions | field s | tracing s | total s | "
        "same bytes |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for name, limit, r, same in limited:
        s = r["seconds"]
        lines.append("| %s | %s | %.0f | %.2f | %.2fx | %d | %.2f | %.0f | %d | %d | %.2f | %.2f | "
                     "%.2f | %s |" % (
                         name, limit, r["peak_bytes"] / MIB, r["peak_bytes"] / r["memory_limit"],
                         r["peak_bytes"] / r["volume_bytes"], r["hierarchy_passes"],
                         s["hierarchy"], r["cache_bytes"] / MIB, r["cache_blocks"],
                         r["cache_evictions"], s["field"], s["tracing"], s["total"],
                         "yes" if same else "NO"))
    if refused:
        name, limit, code, seconds, peak, said, wrote = refused
        lines += ["", "A limit under the grid itself: `vdb_hatch hatch %s --iso 60 --memory-limit "
                  "%s` exited %d after %.0f s at a peak of %.0f MiB, %s, with: \"%s\"" % (
                      name + ".nrrd", limit, code, seconds, peak,
                      "and left a stroke file" if wrote else "writing nothing",
                      said.replace(w + "/", ""))]
    lines += [
        "",
        "### Drawing at scale",
        "",
        "`vdb_hatch draw NAME.strokes --volume NAME.nrrd -o NAME.svg` with the default camera "
        "and limit, on the strokes of the first table. The reconstructed surface that hides the "
        "lines is computed only in the leaves the iso-surface can reach (docs/DRAWING.md): "
        "*surface leaves* is their share of the grid's, and *grid leaves kept* the share of the "
        "grid's leaves the drawing keeps once it knows them, those within the kernel's reach "
        "(the rest go back to the system before the surface is made). The contours are found one region of "
        "the mesh at a time, whose faces the whole mesh would have (*contour mesh faces*); "
        "*segments* is their zero set's, and *curves kept* those long enough to draw "
        "(`--min-contour`), the rest let go as each region is done.",
        "",
        "| volume | options | grid MiB | surface leaves | grid leaves kept | contour mesh faces | "
        "segments | curves kept | peak MiB | peak / grid | load s | surface s | strokes s | "
        "contours s | total s |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    grids = {name: r["volume_bytes"] for name, _, r, _ in rows}
    for name, options, r, said in drawn:
        if r is None:
            lines.append("| %s | %s | %.0f | refused: \"%s\" |  |  |  |  |  |  |  |  |  |  |  |" % (
                name, options or "(defaults)", grids[name] / MIB, said.replace(w + "/", "")))
            continue
        s = r["seconds"]
        lines.append("| %s | %s | %.0f | %.0f%% | %.0f%% | %.1fM | %.2fM | %d | %.0f | %.2fx | "
                     "%.2f | %.2f | %.2f | %.2f | %.2f |" % (
                         name, options or "(defaults)", grids[name] / MIB,
                         100.0 * r["surface_leaves"] / max(r["leaves"], 1),
                         100.0 * (r["leaves"] - r["trimmed_leaves"]) / max(r["leaves"], 1),
                         r["contour_mesh_faces"] / 1e6, r["contour_segments"] / 1e6,
                         r["contours_in"], r["peak_bytes"] / MIB,
                         r["peak_bytes"] / grids[name], s["load"], s["surface"], s["strokes"],
                         s["contours"], s["total"]))
    lines += [
        "",
        "### `vdb_hatch make torus`: cost follows the band",
        "",
        "Only the 8^3 blocks that a Lipschitz bound cannot place wholly off the band are sampled.",
        "",
        "| scene | major | minor | seconds (one run) |",
        "|---|---|---|---|",
    ]
    for name, major, minor, seconds in make:
        lines.append("| %s | %d | %d | %.2f |" % (name, major, minor, seconds))
    replace_section(args.results, "scale", "\n".join(lines))
    print("scale: wrote the scale section of %s" % args.results, file=sys.stderr)


if __name__ == "__main__":
    main()
