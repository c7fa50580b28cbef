"""Shared fixtures for the Python-side tests (run by ctest as the test `Python`, through
pytest): where the built programs are, and a torus stroke file made with them."""

import os
import subprocess

import pytest


@pytest.fixture(scope="session")
def cli():
    """The vdb_hatch of the build under test (ctest passes its path)."""
    path = os.environ.get("VDBHATCH_CLI")
    assert path and os.path.exists(path), "set VDBHATCH_CLI to the built vdb_hatch"
    return path


@pytest.fixture(scope="session")
def torus_strokes(cli, tmp_path_factory):
    """A level-set torus and the strokes hatched on it: (volume path, stroke file path)."""
    work = tmp_path_factory.mktemp("torus")
    volume, strokes = str(work / "torus.vdb"), str(work / "torus.strokes")
    subprocess.run([cli, "make", "torus", "-o", volume], check=True, stderr=subprocess.DEVNULL)
    subprocess.run([cli, "hatch", volume, "--iso", "0", "-o", strokes, "--quiet"], check=True)
    return volume, strokes
