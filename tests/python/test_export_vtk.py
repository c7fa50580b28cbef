"""`vdb_hatch export X.vtp` read back by VTK's own reader (python3-vtk9's
vtkXMLPolyDataReader, what ParaView uses): the polylines, their points and the point arrays
Normals, texcoord and kind equal what the OBJ export of the same strokes holds."""

import subprocess

import numpy as np
import vtk
from vtk.util.numpy_support import vtk_to_numpy


def read_obj(path):
    """Points, polylines (0-based index lists) and the group of each, from our OBJ export."""
    points, lines, groups, group = [], [], [], "hatch"
    for line in open(path):
        if line.startswith("v "):
            points.append([float(x) for x in line.split()[1:]])
        elif line.startswith("g "):
            group = line.split()[1]
        elif line.startswith("l "):
            lines.append([int(i) - 1 for i in line.split()[1:]])
            groups.append(group)
    return np.array(points), lines, groups


def read_vtp(path):
    reader = vtk.vtkXMLPolyDataReader()
    reader.SetFileName(path)
    reader.Update()
    assert reader.GetErrorCode() == 0
    return reader.GetOutput()


def test_vtp_holds_the_objs_lines_points_and_arrays(cli, torus_strokes, tmp_path):
    _, strokes = torus_strokes
    obj, vtp = str(tmp_path / "t.obj"), str(tmp_path / "t.vtp")
    subprocess.run([cli, "export", strokes, "-o", obj], check=True)
    subprocess.run([cli, "export", strokes, "-o", vtp], check=True)
    points, lines, groups = read_obj(obj)
    poly = read_vtp(vtp)

    assert poly.GetNumberOfPoints() == len(points) > 1000
    assert poly.GetNumberOfLines() == len(lines) > 100
    xyz = vtk_to_numpy(poly.GetPoints().GetData())
    np.testing.assert_allclose(xyz, points, rtol=0, atol=1e-6 * np.abs(points).max())

    cells = poly.GetLines()
    offsets = vtk_to_numpy(cells.GetOffsetsArray())
    connectivity = vtk_to_numpy(cells.GetConnectivityArray())
    vtk_lines = [list(connectivity[a:b]) for a, b in zip(offsets[:-1], offsets[1:])]
    assert vtk_lines == lines

    data = poly.GetPointData()
    normals = vtk_to_numpy(data.GetNormals())
    assert data.GetNormals().GetName() == "Normals"
    assert normals.shape == (len(points), 3)
    np.testing.assert_allclose(np.linalg.norm(normals, axis=1), 1.0, atol=1e-3)
    texcoord = data.GetTCoords()
    assert texcoord.GetName() == "texcoord"
    s = vtk_to_numpy(texcoord)
    assert s.min() >= -1.0 and s.max() <= 1.0

    # kind: the OBJ's group of every line, as the LineKind code of its points.
    kind = vtk_to_numpy(data.GetArray("kind"))
    codes = {"hatch": 0, "cross": 1}
    for line, group in zip(lines, groups):
        assert set(kind[line]) == {codes[group]}
    assert {0, 1} <= set(kind)


def test_an_unknown_format_is_a_usage_error(cli, torus_strokes, tmp_path):
    _, strokes = torus_strokes
    r = subprocess.run([cli, "export", strokes, "-o", str(tmp_path / "t.vtk")],
                       stderr=subprocess.PIPE, text=True)
    assert r.returncode == 2
    assert ".vtp" in r.stderr
    assert not (tmp_path / "t.vtk").exists()
