#!/usr/bin/env python3
"""Python against the CLI (issue 16): hatching engine.nrrd at iso 90 with the defaults, as a
whole process each way (`vdb_hatch hatch ... -o F` against a Python script that imports the
module, loads, hatches and writes F), and inside the process (load + hatch + write timed in
Python against the CLI's own report of the same stages). Median of several runs, both in the
same session. Writes the `python` section of docs/RESULTS.md.

Usage: python3 bench/run_python.py [--build build] [--repeat 5]
"""

import argparse
import datetime
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path.insert(0, HERE)
from run_curvature import replace_section  # noqa: E402

ENGINE = os.path.join(ROOT, "..", "shared", "data", "volumes", "engine.nrrd")
SCRIPT = """
import sys, time, json
t0 = time.perf_counter()
import vdbhatch
t1 = time.perf_counter()
s = vdbhatch.hatch(vdbhatch.load(sys.argv[1]), 90.0)
s.write(sys.argv[2])
t2 = time.perf_counter()
print(json.dumps({"import": t1 - t0, "work": t2 - t1, "strokes": len(s)}))
"""


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--build", default=os.path.join(ROOT, "build"))
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--results", default=os.path.join(ROOT, "docs", "RESULTS.md"))
    args = ap.parse_args()
    cli = os.path.join(args.build, "tools", "vdb_hatch")
    env = dict(os.environ, PYTHONPATH=os.path.join(args.build, "python"))
    cli_wall, cli_work, py_wall, py_work, py_import = [], [], [], [], []
    with tempfile.TemporaryDirectory() as work:
        a, b, report = (os.path.join(work, n) for n in ("cli.strokes", "py.strokes", "r.json"))
        for _ in range(args.repeat):
            t = time.perf_counter()
            subprocess.run([cli, "hatch", ENGINE, "--iso", "90", "-o", a, "--quiet",
                            "--report", report], check=True)
            cli_wall.append(time.perf_counter() - t)
            cli_work.append(json.load(open(report))["seconds"]["total"])
            t = time.perf_counter()
            out = subprocess.run([sys.executable, "-c", SCRIPT, ENGINE, b], check=True,
                                 stdout=subprocess.PIPE, text=True, env=env).stdout
            py_wall.append(time.perf_counter() - t)
            r = json.loads(out)
            py_work.append(r["work"])
            py_import.append(r["import"])
        same = open(a, "rb").read() == open(b, "rb").read()
    med = statistics.median
    lines = ["## Python (issue 16)", "",
             "Written by `python3 bench/run_python.py` on %s: hatching engine.nrrd at iso 90 "
             "with the defaults, median of %d runs each, the CLI and the module alternating in "
             "the same session. The stroke files are %s." % (
                 datetime.date.today(), args.repeat,
                 "the same, byte for byte" if same else "**not the same**"), "",
             "| | CLI | Python | Python / CLI |", "|---|---|---|---|",
             "| whole process, s | %.3f | %.3f | %.3f |" % (
                 med(cli_wall), med(py_wall), med(py_wall) / med(cli_wall)),
             "| load + hatch + write, s | %.3f | %.3f | %.3f |" % (
                 med(cli_work), med(py_work), med(py_work) / med(cli_work)),
             "", "The whole Python process includes starting the interpreter and importing "
             "the module (%.3f s, median), which the CLI does not pay." % med(py_import)]
    replace_section(args.results, "python", "\n".join(lines))
    print("python: wrote the python section of %s" % args.results, file=sys.stderr)


if __name__ == "__main__":
    main()
