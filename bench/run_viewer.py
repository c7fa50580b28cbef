#!/usr/bin/env python3
"""Viewer benchmark (issue 6): frames per second of `vdb_hatch_view` headless at 600x600 with
50K+ strokes and the iso-surface, per mode, and the time from an iso-value change to new
strokes on the GPU (re-seeding and re-tracing from the hierarchy built once). Writes the
`viewer` section of docs/RESULTS.md.

Usage: python3 bench/run_viewer.py [--build build] [--frames 9]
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

ENGINE = os.path.join(ROOT, "..", "shared", "data", "volumes", "engine.nrrd")
MODES = ("phong", "toon", "silhouette", "white", "dvr", "none")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--build", default=os.path.join(ROOT, "build"))
    ap.add_argument("--frames", type=int, default=9)
    ap.add_argument("--repeat", type=int, default=3,
                    help="runs per mode, the modes taken in turn, so a drifting machine "
                         "slows them alike")
    ap.add_argument("--density", default="0.2", help="seed density giving 50K+ strokes on engine")
    ap.add_argument("--results", default=os.path.join(ROOT, "docs", "RESULTS.md"))
    args = ap.parse_args()
    view = os.path.join(args.build, "viewer", "vdb_hatch_view")
    if not os.path.exists(ENGINE):
        print("bench: %s missing" % ENGINE, file=sys.stderr)
        return 1
    runs_by_mode = {mode: [] for mode in MODES}
    for r in range(args.repeat):
        for mode in MODES:
            print("bench: %s (run %d of %d) ..." % (mode, r + 1, args.repeat), file=sys.stderr)
            # Curvature hatching at this density: 50K+ strokes, the load the frame rate is for.
            cmd = [view, ENGINE, "--iso", "90", "--hatching", "curvature", "--density",
                   args.density, "--max-strokes", "70000", "--mode", mode,
                   "--size", "600x600", "--zoom", "1.4", "--bench", str(args.frames), "--quiet"]
            if mode == "phong":
                cmd += ["--bench-iso", "100"]  # the re-trace of these strokes, reported below
            out = subprocess.run(cmd, check=True, stdout=subprocess.PIPE, text=True).stdout
            runs_by_mode[mode].append(json.loads(out.strip().splitlines()[-1]))
    # Per mode, the run of median frame time.
    rows = []
    for mode in MODES:
        runs_of_mode = sorted(runs_by_mode[mode], key=lambda r: r["median_seconds"])
        rows.append(runs_of_mode[len(runs_of_mode) // 2])
    # The re-trace with the defaults (tone hatching), as a user starts: the median of 5 runs.
    runs = []
    for _ in range(5):
        out = subprocess.run([view, ENGINE, "--iso", "90", "--mode", "phong", "--size", "600x600",
                              "--zoom", "1.4", "--bench", "1", "--bench-iso", "100", "--quiet"],
                             check=True, stdout=subprocess.PIPE, text=True).stdout
        runs.append(json.loads(out.strip().splitlines()[-1]))
    runs.sort(key=lambda r: r["retrace_seconds"])
    d0 = runs[len(runs) // 2]
    spread = (runs[0]["retrace_seconds"], runs[-1]["retrace_seconds"])
    r0 = rows[0]
    lines = ["## Viewer (issue 6)\n",
             "Written by `python3 bench/run_viewer.py` on %s (%s, %d cores): `vdb_hatch_view "
             "engine.nrrd --iso 90 --hatching curvature --density %s --max-strokes 70000 --size "
             "600x600 --zoom 1.4 --bench %d`, headless through %s. "
             "Each frame is timed to `glFinish` while the camera orbits a full turn; shown is "
             "the median frame of the median of %d runs per mode, the modes taken in turn. Strokes are traced at start-up (cross-hatches included); `drawn` counts "
             "those left after cone-of-normals culling in the last frame.\n" % (
                 datetime.date.today().isoformat(), platform.machine(), os.cpu_count(),
                 args.density, args.frames, r0["renderer"], args.repeat),
             "| mode | strokes | drawn | ms per frame (median) | fps |",
             "|---|---|---|---|---|"]
    for r in rows:
        lines.append("| %s | %d | %d | %.1f | %.2f |" % (r["mode"], r["strokes"], r["drawn_last"],
                                                      1000 * r["median_seconds"], r["fps"]))
    by_mode = {r["mode"]: r for r in rows}
    dvr, phong = by_mode["dvr"], by_mode["phong"]
    lines.append("\nDVR against Phong in this run (issue 15 asks 4 fps and at least 0.7x): %.2f fps, "
                 "%.2fx Phong's frame rate. DVR's textures: %s." % (
                     dvr["fps"], phong["median_seconds"] / dvr["median_seconds"],
                     dvr["brick"].replace("; ", ", ")))
    stages = d0.get("retrace_stages", {})
    lines.append("\nVolume brick: %s. Re-trace after an iso change (90 to 100), from the request "
                 "to the new strokes on the GPU, as the window does it: the statistics hierarchy "
                 "built once at start-up, the field cache kept from the trace at 90 (its blocks "
                 "depend on neither iso nor light), then seeding, the field's coherence pass, "
                 "tracing and the upload: %.3f s (median of 5 runs, %.3f..%.3f) for %d strokes "
                 "with the defaults (seeding %.3f, field %.3f, tracing %.3f s; target 0.5 s), "
                 "%.3f s for %d strokes with the options above." % (
                     r0["brick"], d0["retrace_seconds"], spread[0], spread[1],
                     d0["retraced_strokes"],
                     stages.get("seeding", -1), stages.get("field", -1),
                     stages.get("tracing", -1), r0["retrace_seconds"], r0["retraced_strokes"]))
    replace_section(args.results, "viewer", "\n".join(lines))
    print("bench: wrote the viewer section of %s" % args.results, file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
