#!/usr/bin/env python3
"""vdbhatch from Python, notebook style: run it whole, or cell by cell (`# %%`) in Jupyter or
an editor that knows cells. Uses the bundled engine.nrrd and writes into out/python/.

    PYTHONPATH=build/python python3 examples/python_example.py
"""

# %% Load a CT scan and look at it
import os

import numpy as np

import vdbhatch

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
ENGINE = os.path.join(ROOT, "..", "shared", "data", "volumes", "engine.nrrd")
OUT = os.path.join(ROOT, "out", "python")
os.makedirs(OUT, exist_ok=True)
engine = vdbhatch.load(ENGINE)
print(engine, "voxel size", engine.voxel_size)

# %% Hatch the metal at iso 90: the CLI's defaults, tone hatching
strokes = vdbhatch.hatch(engine, 90.0)
lengths = np.diff(strokes.offsets)
print(strokes, "points per stroke: median", np.median(lengths), "max", lengths.max())
print("cross-hatches:", np.count_nonzero(strokes.kinds == 1))

# %% The strokes as arrays: the points of the longest stroke
i = int(np.argmax(lengths))
longest = strokes.points[strokes.offsets[i]:strokes.offsets[i + 1]]
print("longest stroke from", longest[0], "to", longest[-1])

# %% Curvature where the strokes start
starts = strokes.points[strokes.offsets[:-1]]
k = vdbhatch.probe(engine, starts[:1000])
print("median |k1| at stroke starts:", np.median(np.abs(k["k1"])))

# %% Files for other tools: the stroke file, ParaView, and a drawing from an aimed camera
strokes.write(os.path.join(OUT, "engine.strokes"))
strokes.export(os.path.join(OUT, "engine.vtp"))
counts = vdbhatch.draw(strokes, engine, os.path.join(OUT, "engine.svg"), azimuth=40,
                       elevation=25, size=(800, 600))
print("drawing:", counts)

# %% A volume made in NumPy: a blurred ellipsoid, indexed [x, y, z]
x, y, z = np.meshgrid(*(np.linspace(-1, 1, 64),) * 3, indexing="ij")
blob = np.clip(1.5 - (x / 0.9) ** 2 - (y / 0.6) ** 2 - (z / 0.4) ** 2, 0, None).astype(np.float32)
ellipsoid = vdbhatch.from_numpy(blob, spacing=(0.5, 0.5, 0.5))
drawn = vdbhatch.draw(vdbhatch.hatch(ellipsoid, 0.5), ellipsoid,
                      os.path.join(OUT, "ellipsoid.svg"), elevation=30)
print("ellipsoid:", drawn)
