"""The notebooks in notebooks/ run top to bottom on the installed mobman and show what they promise.

Each notebook is executed in a temporary copy of notebooks/ (the stored files are not touched) by the
same code as ``python tools/run_notebooks.py``: a fresh ipykernel of this Python, working directory
= the copy. The stored notebooks are checked too: they must hold the outputs of a complete run, and no
output may show a path of the machine that ran it.
"""

from __future__ import annotations

import importlib.util
import shutil
from pathlib import Path
from types import ModuleType
from typing import Any

import nbformat
import pytest

ROOT = Path(__file__).resolve().parents[1]
NOTEBOOK_DIR = ROOT / "notebooks"
NOTEBOOKS = sorted(p.name for p in NOTEBOOK_DIR.glob("[0-9][0-9]_*.ipynb"))

#: What each notebook must display at least: image/png outputs, and (01) one inline MeshCat animation.
MIN_IMAGES = {
    "01_reproduce_the_paper.ipynb": 7,  # Figs. 3-8 of the paper and the tracking-error plot
    "02_model_from_urdf.ipynb": 1,
    "03_whole_body_coordination.ipynb": 4,
    "04_bring_your_own_robot.ipynb": 2,
    "05_limits_and_the_arms_role.ipynb": 2,  # plot_coordination on the circle, the wiggle under limits
    "06_obstacles.ipynb": 1,  # plot_avoidance
}
#: Markdown tables the notebook must display (text/markdown outputs).
MIN_TABLES = {"03_whole_body_coordination.ipynb": 2, "05_limits_and_the_arms_role.ipynb": 3, "06_obstacles.ipynb": 1}
ANIMATION_NOTEBOOK = "01_reproduce_the_paper.ipynb"
#: Upper bound on a notebook file with its outputs [bytes]: one embedded animation (~1.3 MB) plus figures.
MAX_NOTEBOOK_BYTES = 3_000_000


def _runner() -> ModuleType:
    spec = importlib.util.spec_from_file_location("run_notebooks", ROOT / "tools" / "run_notebooks.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _outputs(nb: Any) -> list[Any]:
    return [out for cell in nb.cells if cell.cell_type == "code" for out in cell.outputs]


def _count(nb: Any, mime: str) -> int:
    return sum(1 for out in _outputs(nb) if mime in out.get("data", {}))


def _check_complete_run(nb: Any, name: str, *, allow_stderr: bool = False) -> None:
    code = [cell for cell in nb.cells if cell.cell_type == "code"]
    assert code, f"{name} has no code cells"
    errors = [out for out in _outputs(nb) if out.output_type == "error"]
    assert not errors, f"{name}: a cell raised {errors[0].ename}: {errors[0].evalue}"
    counts = [cell.execution_count for cell in code]
    assert counts == list(range(1, len(code) + 1)), f"{name}: cells not run once, top to bottom: {counts}"
    stderr = [out.text for out in _outputs(nb) if out.output_type == "stream" and out.name == "stderr"]
    assert allow_stderr or not stderr, f"{name} shows output on stderr (a warning?): {stderr[0][:300]}"
    assert _count(nb, "image/png") >= MIN_IMAGES.get(name, 0), f"{name}: too few figures"
    assert _count(nb, "text/markdown") >= MIN_TABLES.get(name, 0), f"{name}: tables missing"
    if name == ANIMATION_NOTEBOOK:
        pages = [out.data["text/html"] for out in _outputs(nb) if "text/html" in out.get("data", {})]
        assert len(pages) == 1, f"{name} should embed exactly one animation, found {len(pages)} HTML outputs"
        assert "<iframe" in pages[0] and "meshcat" in pages[0].lower()


def test_every_notebook_is_listed_with_its_expectations() -> None:
    assert NOTEBOOKS == sorted(MIN_IMAGES), f"notebooks on disk {NOTEBOOKS} vs expected {sorted(MIN_IMAGES)}"


@pytest.mark.parametrize("name", NOTEBOOKS)
def test_stored_notebook_holds_the_outputs_of_a_complete_run(name: str) -> None:
    path = NOTEBOOK_DIR / name
    nb = nbformat.read(path, as_version=4)
    nbformat.validate(nb)
    _check_complete_run(nb, name)
    assert path.stat().st_size < MAX_NOTEBOOK_BYTES, f"{name} is {path.stat().st_size / 1e6:.1f} MB"
    timings = [cell.metadata.get("execution") for cell in nb.cells if cell.metadata.get("execution")]
    assert not timings, f"{name} stores execution timestamps; regenerate it with tools/run_notebooks.py"


@pytest.mark.parametrize("name", NOTEBOOKS)
def test_stored_outputs_show_no_path_of_the_machine_that_ran_them(name: str) -> None:
    """No interpreter, temporary directory or home of the machine that ran the notebook in its outputs."""
    leaks = _runner().machine_paths(nbformat.read(NOTEBOOK_DIR / name, as_version=4))
    assert not leaks, f"{name} shows machine paths: {leaks[:3]}"


@pytest.mark.parametrize(
    ("output", "leaks"),
    [
        (nbformat.v4.new_output("stream", name="stdout", text="robot: TIAGo  (/root/.pyenv/x/tiago.urdf)\n"), True),
        (nbformat.v4.new_output("execute_result", data={"text/plain": "PosixPath('/tmp/mobman_x/a.png')"}), True),
        (nbformat.v4.new_output("stream", name="stdout", text="lib/python3.11/site-packages/pinocchio\n"), True),
        (nbformat.v4.new_output("error", ename="E", evalue="", traceback=["File /home/me/nb.py, line 1"]), True),
        (nbformat.v4.new_output("stream", name="stdout", text="robot: TIAGo  (tiago.urdf), 0.3 m/s / 2 s\n"), False),
        (nbformat.v4.new_output("display_data", data={"image/png": "iVBORw0K/tmp/root/AAA"}), False),
    ],
)
def test_machine_paths_are_found_in_every_kind_of_text_output(output: Any, leaks: bool) -> None:
    nb = nbformat.v4.new_notebook(cells=[nbformat.v4.new_code_cell("x", outputs=[output])])
    assert bool(_runner().machine_paths(nb)) is leaks


@pytest.mark.parametrize("name", NOTEBOOKS)
def test_notebook_runs_top_to_bottom_without_error(name: str, tmp_path: Path) -> None:
    copy = tmp_path / "notebooks"
    shutil.copytree(NOTEBOOK_DIR, copy)
    before = sorted(p.name for p in NOTEBOOK_DIR.iterdir())
    nb = _runner().execute(copy / name, cwd=copy)
    # stderr is allowed here: a fresh machine may print one-off notices (e.g. matplotlib's font cache)
    _check_complete_run(nb, name, allow_stderr=True)
    assert sorted(p.name for p in NOTEBOOK_DIR.iterdir()) == before, "the run wrote into notebooks/"
    assert not _runner().machine_paths(nb), f"{name}: a cell prints a path of this machine"
