#!/usr/bin/env python3
"""Hostile input (issue 18): counts the cases of docs/ROBUSTNESS.md's bad-input table and the
tests that hold each row of issue 18; replays the .vdb cases that cost gigabytes before (cut
files, flipped bytes) and records exit codes, seconds and peak memory; runs every fuzz target
of build-asan/ for a while and keeps a log of how long each has been fuzzed in all
(bench/fuzz_log.json). Writes the `hostile` section of docs/RESULTS.md.

Usage: python3 bench/run_hostile.py [--build build] [--fuzz-seconds 120] [--flips 200]
Fuzzing needs `bash scripts/fuzz.sh 1` first (it builds build-asan/); without it the fuzz
table shows the log only.
"""

import argparse
import collections
import datetime
import json
import os
import random
import re
import struct
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path.insert(0, HERE)
from run_curvature import replace_section  # noqa: E402

TARGETS = ["nrrd", "raw", "strokes", "cli", "vdb"]


def bad_input_rows(doc):
    """The rows of the bad-input table: (input text, exit, tests)."""
    text = open(doc).read()
    table = text.split("## Bad input", 1)[1].split("## Fuzzing", 1)[0]
    rows = []
    for line in table.splitlines():
        if not line.startswith("|") or line.startswith("|---") or line.startswith("| input"):
            continue
        cells = [c.strip() for c in line.strip().strip("|").split(" | ")]
        if len(cells) >= 3:
            rows.append(cells)
    return rows


def timed(cmd):
    """Runs @cmd under /usr/bin/time: (exit code, seconds, peak MB, stderr's last line)."""
    t0 = time.time()
    p = subprocess.run(["/usr/bin/time", "-f", "%M"] + cmd, capture_output=True, text=True,
                       errors="replace", timeout=600)
    seconds = time.time() - t0
    lines = [l for l in p.stderr.strip().splitlines() if not l.startswith("Command exited")]
    peak = int(lines[-1]) / 1024.0 if lines and lines[-1].isdigit() else float("nan")
    message = lines[-2] if len(lines) >= 2 else ""
    return p.returncode, seconds, peak, message


def strokes_only(data):
    """A stroke file's arrays: without the header (which records the volume's fingerprint,
    so it differs for any changed value) and the checksum over both (docs/FORMAT.md)."""
    header = struct.unpack_from("<I", data, 12)[0]
    return data[header:-4]


def vdb_cases(cli, work, flips):
    src = os.path.join(work, "sphere.vdb")
    subprocess.run([cli, "make", "sphere", "--radius", "20", "-o", src], check=True,
                   capture_output=True)
    data = open(src, "rb").read()
    out = os.path.join(work, "x.strokes")
    rows = []
    for n in (60, 100, 150, len(data) // 2):
        path = os.path.join(work, "cut%d.vdb" % n)
        open(path, "wb").write(data[:n])
        rc, s, mb, msg = timed([cli, "hatch", path, "--iso", "0", "-o", out])
        rows.append(("cut at %d bytes" % n, rc, s, mb, msg))
    rng = random.Random(18)
    codes = collections.Counter()
    worst_s, worst_mb, differ = 0.0, 0.0, 0
    ref = os.path.join(work, "ref.strokes")
    subprocess.run([cli, "hatch", src, "--iso", "0", "--quiet", "-o", ref], check=True)
    ref_bytes = strokes_only(open(ref, "rb").read())
    path = os.path.join(work, "flip.vdb")
    for _ in range(flips):
        b = bytearray(data)
        i = rng.randrange(len(b))
        b[i] ^= 1 << rng.randrange(8)
        open(path, "wb").write(bytes(b))
        if os.path.exists(out):
            os.remove(out)
        rc, s, mb, _ = timed([cli, "hatch", path, "--iso", "0", "--quiet", "-o", out])
        codes[rc] += 1
        worst_s, worst_mb = max(worst_s, s), max(worst_mb, mb)
        if rc == 0 and strokes_only(open(out, "rb").read()) != ref_bytes:
            differ += 1
    return rows, codes, worst_s, worst_mb, differ, len(data)


def fuzz(seconds, log_path):
    log = json.load(open(log_path)) if os.path.exists(log_path) else []
    fuzz_dir = os.path.join(ROOT, "build-asan", "fuzz")
    if seconds > 0 and os.path.isdir(fuzz_dir):
        for t in TARGETS:
            binary = os.path.join(fuzz_dir, "fuzz_" + t)
            if not os.path.exists(binary):
                continue
            work = os.path.join(ROOT, "build-asan", "corpus-" + t)
            os.makedirs(work, exist_ok=True)
            print("hostile: fuzzing %s for %d s" % (t, seconds), file=sys.stderr)
            env = dict(os.environ, ASAN_OPTIONS="detect_leaks=1:allocator_may_return_null=0")
            p = subprocess.run([binary, "-max_total_time=%d" % seconds, "-rss_limit_mb=2048",
                                "-timeout=10", "-print_final_stats=1",
                                "-artifact_prefix=%s/findings/%s-" % (
                                    os.path.join(ROOT, "build-asan"), t),
                                work, os.path.join(ROOT, "fuzz", "corpus", t)],
                               capture_output=True, text=True, errors="replace", env=env)
            m = re.search(r"Done (\d+) runs in (\d+) second", p.stderr)
            log.append({"date": datetime.date.today().isoformat(), "target": t,
                        "seconds": int(m.group(2)) if m else seconds,
                        "runs": int(m.group(1)) if m else 0,
                        "findings": 0 if p.returncode == 0 else 1})
        json.dump(log, open(log_path, "w"), indent=1)
    return log


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--build", default=os.path.join(ROOT, "build"))
    ap.add_argument("--fuzz-seconds", type=int, default=120)
    ap.add_argument("--flips", type=int, default=200)
    ap.add_argument("--results", default=os.path.join(ROOT, "docs", "RESULTS.md"))
    args = ap.parse_args()
    cli = os.path.join(args.build, "tools", "vdb_hatch")
    rows = bad_input_rows(os.path.join(ROOT, "docs", "ROBUSTNESS.md"))
    lines = ["## Hostile input (issue 18)", "",
             "Written by `python3 bench/run_hostile.py` on %s." % datetime.date.today(), "",
             "The bad-input table of docs/ROBUSTNESS.md has **%d cases**. The rows of issue "
             "18's table and the tests that hold them:" % len(rows), "",
             "| issue 18 row | tests |", "|---|---|"]
    for n in range(1, 17):
        tests = [r[2] for r in rows
                 if re.search(r"issue 18, rows? [0-9, and]*\b%d\b" % n, r[0])]
        lines.append("| %d | %s |" % (n, "; ".join(tests) if tests else "not held yet"))
    with tempfile.TemporaryDirectory() as work:
        cuts, codes, worst_s, worst_mb, differ, size = vdb_cases(cli, work, args.flips)
    lines += ["", "Damaged .vdb files through `vdb_hatch hatch` (a sphere of radius 20, %d "
              "bytes). Before the layout check a cut at 100 or 150 bytes took 4 to 21 GB and "
              "56 to 105 s in about half the runs:" % size, "",
              "| case | exit | seconds | peak MB | message |", "|---|---|---|---|---|"]
    for name, rc, s, mb, msg in cuts:
        lines.append("| %s | %d | %.2f | %.0f | %s |" % (name, rc, s, mb,
                                                        msg.replace("|", "/")[:110]))
    lines += ["", "%d random bit flips: exit codes %s; slowest %.2f s, largest peak %.0f MB; "
              "%d of the exit-0 runs gave other strokes than the intact file (the format has "
              "no checksum; docs/INPUT.md)." % (
                  sum(codes.values()),
                  ", ".join("%d: %d" % (k, v) for k, v in sorted(codes.items())),
                  worst_s, worst_mb, differ)]
    log = fuzz(args.fuzz_seconds, os.path.join(HERE, "fuzz_log.json"))
    total = collections.defaultdict(lambda: [0, 0, 0])
    for e in log:
        t = total[e["target"]]
        t[0] += e["seconds"]
        t[1] += e["runs"]
        t[2] += e["findings"]
    lines += ["", "Fuzzing with this script, summed over bench/fuzz_log.json (CI adds 30 s per "
              "target per run, not logged):", "",
              "| target | hours | runs | findings |", "|---|---|---|---|"]
    for t in TARGETS:
        s, r, f = total.get(t, [0, 0, 0])
        lines.append("| fuzz_%s | %.2f | %d | %d |" % (t, s / 3600.0, r, f))
    replace_section(args.results, "hostile", "\n".join(lines))
    print("hostile: wrote the hostile section of %s" % args.results, file=sys.stderr)


if __name__ == "__main__":
    main()
