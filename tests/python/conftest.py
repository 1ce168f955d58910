"""Shared fixtures: the `bulge` binary the module was built with, and a demo project."""
import os
import pathlib
import subprocess

import pytest


@pytest.fixture(scope="session")
def bulge():
    """Runs the real `bulge` command; returns the CompletedProcess."""
    binary = os.environ["BULGE"]

    def run(*args, cwd=None, check=False):
        return subprocess.run([binary, *map(str, args)], cwd=cwd, capture_output=True, text=True,
                              check=check, stdin=subprocess.DEVNULL)

    return run


@pytest.fixture(scope="session")
def demo_project(tmp_path_factory, bulge):
    """`bulge demo DIR`: a project with wire/arm.gltf (biceps bulge on the arm) and its catalogue."""
    root = tmp_path_factory.mktemp("demo") / "project"
    result = bulge("demo", root)
    assert result.returncode == 0, result.stderr
    return root


def read_obj(path):
    """The `v` lines of an OBJ file as a list of (x, y, z)."""
    vertices = []
    for line in pathlib.Path(path).read_text().splitlines():
        if line.startswith("v "):
            vertices.append(tuple(float(v) for v in line.split()[1:4]))
    return vertices
