"""The Python module `vdbhatch` against the CLI it wraps: probe gives the CLI's CSV values,
hatching a file, a NumPy array or a pyopenvdb grid gives the CLI's stroke file byte for byte,
draw refuses another volume's strokes, errors are exceptions with the CLI's messages, and the
GIL is free while the library works."""

import csv
import os
import subprocess
import sys
import threading

import numpy as np
import pytest

MODULE_DIR = os.environ.get("VDBHATCH_MODULE_DIR")
if not MODULE_DIR:
    pytest.skip("the module is not built here (VDBHATCH_BUILD_PYTHON=OFF)",
                allow_module_level=True)
sys.path.insert(0, MODULE_DIR)
import vdbhatch  # noqa: E402

pyopenvdb = pytest.importorskip("pyopenvdb")


def test_probe_equals_the_clis_csv(cli, torus_strokes, tmp_path):
    volume, _ = torus_strokes
    rng = np.random.default_rng(7)
    points = rng.uniform(-45, 45, size=(300, 3)) * np.array([1, 1, 0.3])
    points_file = tmp_path / "points.txt"
    np.savetxt(points_file, points, fmt="%.17g")
    out = tmp_path / "probe.csv"
    subprocess.run([cli, "probe", volume, "--points", str(points_file), "-o", str(out)],
                   check=True, stderr=subprocess.DEVNULL)
    rows = list(csv.DictReader(open(out)))
    got = vdbhatch.probe(vdbhatch.load(volume), points)
    assert len(rows) == len(points)
    column = lambda name: np.array([float(r[name]) for r in rows])  # noqa: E731
    np.testing.assert_array_equal(got["value"], column("value"))
    np.testing.assert_array_equal(got["k1"], column("k1"))
    np.testing.assert_array_equal(got["k2"], column("k2"))
    for i, axis in enumerate("xyz"):
        np.testing.assert_array_equal(got["gradient"][:, i], column("g" + axis))
        np.testing.assert_array_equal(got["e1"][:, i], column("e1" + axis))
        np.testing.assert_array_equal(got["e2"][:, i], column("e2" + axis))
    np.testing.assert_array_equal(got["flags"], column("flags").astype(np.uint32))
    assert np.count_nonzero(got["flags"] == 0) > 20  # some points lie on the surface


def test_hatching_a_file_and_a_pyopenvdb_grid_gives_the_clis_strokes(cli, torus_strokes,
                                                                     tmp_path):
    volume, strokes = torus_strokes
    from_file = vdbhatch.hatch(vdbhatch.load(volume), 0.0)
    grid = pyopenvdb.read(volume, "torus")
    from_grid = vdbhatch.hatch(grid, 0.0)
    a, b = tmp_path / "file.strokes", tmp_path / "grid.strokes"
    from_file.write(str(a))
    from_grid.write(str(b))
    cli_bytes = open(strokes, "rb").read()
    assert open(a, "rb").read() == cli_bytes
    assert open(b, "rb").read() == cli_bytes

    # The arrays: views of the set, stroke i from offsets[i] to offsets[i + 1].
    s = from_grid
    assert s.points.shape == (s.offsets[-1], 3) and s.points.dtype == np.float64
    assert s.normals.shape == s.points.shape and s.texcoords.shape == (len(s.points),)
    assert len(s.kinds) == len(s) == len(s.offsets) - 1 > 100
    assert set(np.unique(s.kinds)) == {0, 1}
    assert np.all(np.diff(s.offsets) >= 2)
    np.testing.assert_allclose(np.linalg.norm(s.normals, axis=1), 1.0, atol=1e-3)
    with pytest.raises(ValueError):
        s.points[0, 0] = 1.0  # read-only: the set's own memory


def test_options_and_numpy_volumes(tmp_path):
    # A box of 100 in zeros, indexed [x, y, z]: voxel (i, j, k) at origin + (i, j, k) * spacing.
    a = np.zeros((24, 20, 16), np.float32)
    a[4:20, 5:15, 3:13] = 100.0
    v = vdbhatch.from_numpy(a, spacing=(0.5, 0.5, 0.5), origin=(10.0, 0.0, 0.0))
    assert v.polarity == "density" and v.active_voxels == 16 * 10 * 10
    inside = vdbhatch.probe(v, np.array([[10.0 + 0.5 * 12, 0.5 * 10, 0.5 * 8]]))
    outside = vdbhatch.probe(v, np.array([[10.0 + 0.5 * 1, 0.5 * 10, 0.5 * 8]]))
    assert inside["value"][0] == pytest.approx(100.0, abs=1.0)
    assert outside["value"][0] == pytest.approx(0.0, abs=1.0)
    tone = vdbhatch.hatch(v, 50.0)
    curvature = vdbhatch.hatch(v, 50.0, hatching="curvature", cross=False, density=0.5)
    assert len(tone) > 0 and len(curvature) > 0
    assert set(np.unique(curvature.kinds)) == {0}
    x = tone.points[:, 0]
    assert x.min() > 10.0 + 0.5 * 2 and x.max() < 10.0 + 0.5 * 21


def test_draw_writes_the_drawing_and_refuses_other_volumes(torus_strokes, tmp_path):
    volume, _ = torus_strokes
    v = vdbhatch.load(volume)
    s = vdbhatch.hatch(v, 0.0)
    svg = tmp_path / "t.svg"
    counts = vdbhatch.draw(s, v, str(svg), azimuth=40, roll=15, size=(320, 240))
    assert counts["hatch_paths"] > 100 and counts["silhouette_paths"] >= 2
    text = svg.read_text()
    assert 'width="320" height="240"' in text
    other = vdbhatch.from_numpy(np.zeros((8, 8, 8), np.float32))
    with pytest.raises(vdbhatch.InputError, match="traced on another grid"):
        vdbhatch.draw(s, other, str(tmp_path / "x.svg"))
    assert not (tmp_path / "x.svg").exists()


def test_errors_are_exceptions_with_the_clis_messages(cli, torus_strokes, tmp_path):
    volume, _ = torus_strokes
    missing = str(tmp_path / "missing.vdb")
    r = subprocess.run([cli, "hatch", missing, "--iso", "0", "-o", str(tmp_path / "m.strokes")],
                       stderr=subprocess.PIPE, text=True)
    assert r.returncode == 3
    with pytest.raises(vdbhatch.InputError) as e:
        vdbhatch.load(missing)
    assert str(e.value) in r.stderr
    assert issubclass(vdbhatch.InputError, vdbhatch.Error)
    v = vdbhatch.load(volume)
    with pytest.raises(vdbhatch.UsageError, match="--iso must be a finite number"):
        vdbhatch.hatch(v, float("nan"))
    with pytest.raises(vdbhatch.UsageError, match="density"):
        vdbhatch.hatch(v, 0.0, density=-1)
    with pytest.raises(vdbhatch.UsageError, match="--zoom must be positive"):
        vdbhatch.draw(vdbhatch.hatch(v, 0.0), v, str(tmp_path / "z.svg"), zoom=0)
    with pytest.raises(TypeError, match="unexpected option 'bogus'"):
        vdbhatch.hatch(v, 0.0, bogus=1)
    with pytest.raises(TypeError, match="pyopenvdb.FloatGrid"):
        vdbhatch.hatch("not a volume", 0.0)
    with pytest.raises(vdbhatch.UsageError, match="N x 3"):
        vdbhatch.probe(v, np.zeros((4, 2)))


def test_the_gil_is_free_while_hatching(torus_strokes):
    v = vdbhatch.load(torus_strokes[0])
    done, ticks = threading.Event(), [0]

    def work():
        for _ in range(3):
            vdbhatch.hatch(v, 0.0)
        done.set()

    t = threading.Thread(target=work)
    t.start()
    while not done.is_set():
        ticks[0] += 1  # runs only while the hatching thread has let the GIL go
    t.join()
    assert ticks[0] > 1000


def test_ridges_and_valleys_as_the_cli_finds_them(cli, tmp_path):
    """hatch(lines=...) adds the ridge lines `vdb_hatch hatch --lines` stores (issue 14): the
    rounded box's 12 edges, the same strokes as the CLI's file."""
    volume, strokes = str(tmp_path / "box.vdb"), str(tmp_path / "box.strokes")
    subprocess.run([cli, "make", "rounded-box", "--half-width", "5", "-o", volume], check=True,
                   stderr=subprocess.DEVNULL)
    subprocess.run([cli, "hatch", volume, "--iso", "0", "--lines", "ridges,valleys", "-o",
                    strokes, "--quiet"], check=True)
    s = vdbhatch.hatch(vdbhatch.load(volume), 0.0, lines="ridges,valleys")
    assert int((s.kinds == 3).sum()) == 12 and int((s.kinds == 4).sum()) == 0
    mine = str(tmp_path / "mine.strokes")
    s.write(mine)
    assert open(mine, "rb").read() == open(strokes, "rb").read()
    with pytest.raises(vdbhatch.UsageError, match="--lines"):
        vdbhatch.hatch(vdbhatch.load(volume), 0.0, lines="bumps")
