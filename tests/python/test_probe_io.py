"""vdb_hatch probe's binary tables against NumPy and Teem's own readers: points written by
numpy.save in any dtype and memory order, or as teem-gprobe's 3 x N NRRD, give the text
points' results; the .npy output loads with numpy.load and the NRRD output with teem-unu,
holding exactly the CSV's values."""

import csv
import shutil
import subprocess

import numpy as np
import pytest


def probe(cli, volume, points, out):
    subprocess.run([cli, "probe", volume, "--kernel", "bspline", "--points", str(points),
                    "-o", str(out)], check=True, stderr=subprocess.DEVNULL)


@pytest.fixture(scope="module")
def points(tmp_path_factory):
    rng = np.random.default_rng(11)
    return rng.uniform(-45, 45, size=(500, 3)) * np.array([1, 1, 0.3])


@pytest.fixture(scope="module")
def csv_table(cli, torus_strokes, points, tmp_path_factory):
    """The CSV's values, as an N x 16 array, from the points as text."""
    volume, _ = torus_strokes
    work = tmp_path_factory.mktemp("probe_io")
    text = work / "points.txt"
    np.savetxt(text, points, fmt="%.17g")
    out = work / "probe.csv"
    probe(cli, volume, text, out)
    with open(out) as f:
        rows = list(csv.reader(f))
    assert len(rows) == len(points) + 1
    return np.array([[float(v) for v in row] for row in rows[1:]])


@pytest.mark.parametrize("dtype,order", [("<f8", "C"), (">f8", "C"), ("<f8", "F"),
                                         ("<f4", "C")])
def test_npy_points_in_npy_table_out(cli, torus_strokes, points, csv_table, tmp_path, dtype,
                                     order):
    volume, _ = torus_strokes
    stored = np.array(points, dtype=dtype, order=order)
    np.save(tmp_path / "points.npy", stored)
    probe(cli, volume, tmp_path / "points.npy", tmp_path / "out.npy")
    table = np.load(tmp_path / "out.npy")
    assert table.dtype == np.float64 and table.shape == (len(points), 16)
    if dtype == "<f4":  # the points themselves are rounded to float32
        np.testing.assert_array_equal(table[:, :3], stored.astype(np.float64))
    else:
        np.testing.assert_array_equal(table, csv_table)


def test_nrrd_points_in_nrrd_table_out(cli, torus_strokes, points, csv_table, tmp_path):
    volume, _ = torus_strokes
    with open(tmp_path / "points.nrrd", "wb") as f:  # as teem-gprobe's -pi reads them
        f.write(b"NRRD0004\ntype: double\ndimension: 2\nsizes: 3 %d\nendian: little\n"
                b"encoding: raw\n\n" % len(points))
        f.write(points.astype("<f8").tobytes())
    probe(cli, volume, tmp_path / "points.nrrd", tmp_path / "out.nrrd")
    data = open(tmp_path / "out.nrrd", "rb").read()
    header, payload = data.split(b"\n\n", 1)
    assert b"sizes: 16 %d" % len(points) in header
    table = np.frombuffer(payload, dtype="<f8").reshape(len(points), 16)
    np.testing.assert_array_equal(table, csv_table)

    unu = shutil.which("teem-unu")
    if unu is None:
        pytest.skip("teem-unu (teem-apps) is not installed")
    # Teem reads it too: column 7 (k1), as text of Teem's precision (float's, about 7 digits).
    k1 = subprocess.run([unu, "slice", "-i", str(tmp_path / "out.nrrd"), "-a", "0", "-p", "7"],
                        check=True, capture_output=True).stdout
    text = subprocess.run([unu, "save", "-f", "text"], input=k1, check=True,
                          capture_output=True).stdout.split()
    np.testing.assert_allclose(np.array([float(v) for v in text]), csv_table[:, 7], rtol=1e-6,
                               atol=1e-12)
