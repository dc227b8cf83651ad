"""The wheel holds every subpackage and the package data: pyproject matches the source tree, a built wheel has them."""

import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

tomllib = pytest.importorskip("tomllib")  # Python 3.11+

ROOT = Path(__file__).resolve().parents[1]


def _setuptools_config() -> dict:
    return tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]


def test_every_subpackage_is_listed_for_the_wheel():
    listed = set(_setuptools_config()["packages"])
    on_disk = {".".join(init.parent.relative_to(ROOT).parts) for init in (ROOT / "mobman").rglob("__init__.py")}
    assert on_disk | {"mobman.urdf"} == listed


def test_the_py_typed_marker_is_package_data():
    # PEP 561: type checkers use the inline annotations of an installed package only when it ships py.typed
    marker = ROOT / "mobman" / "py.typed"
    assert marker.is_file() and marker.stat().st_size == 0
    assert "py.typed" in _setuptools_config()["package-data"]["mobman"]


@pytest.mark.slow
def test_the_built_wheel_holds_the_modules_and_the_package_data(tmp_path):
    # pip builds in an isolated environment, fetching the build backend pyproject asks for (about 20 s); the
    # sources are copied first, so that setuptools' build/ and egg-info stay out of the tree
    src = tmp_path / "src"
    for name in ("mobman", "urdf"):
        shutil.copytree(ROOT / name, src / name, ignore=shutil.ignore_patterns("__pycache__"))
    for name in ("pyproject.toml", "README.md"):
        shutil.copy2(ROOT / name, src / name)
    out = tmp_path / "dist"
    build = subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", "--quiet", "--wheel-dir", str(out), str(src)],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert build.returncode == 0, build.stderr[-2000:]
    (wheel,) = out.glob("mobman-*.whl")
    names = set(zipfile.ZipFile(wheel).namelist())
    modules = {str(p.relative_to(ROOT)) for p in (ROOT / "mobman").rglob("*.py")}
    modules |= {"mobman/urdf/" + p.name for p in (ROOT / "urdf").glob("*.py")}
    assert modules <= names
    assert "mobman/py.typed" in names
    assert {"mobman/urdf/paper_robot.urdf", "mobman/backends/native/kernels.cpp"} <= names
