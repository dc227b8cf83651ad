"""Execute the notebooks in notebooks/ and store their outputs in place.

    python tools/run_notebooks.py                                   # all notebooks, in order
    python tools/run_notebooks.py notebooks/02_model_from_urdf.ipynb  # some of them

Each notebook runs top to bottom in a fresh IPython kernel of the Python that runs this script
(ipykernel must be installed in it; no kernel needs to be registered with Jupyter), with
notebooks/ as its working directory. The outputs are written back into the .ipynb file; cell
timing metadata is not recorded, so a rerun changes only what the code prints or draws.
A notebook whose cell fails is left unchanged on disk, and the script exits with status 1.
"""

from __future__ import annotations

import argparse
import importlib.util
import sys
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
NOTEBOOK_DIR = ROOT / "notebooks"
#: Longest time one cell may run [s].
CELL_TIMEOUT_S = 600


def notebook_paths(directory: Path = NOTEBOOK_DIR) -> list[Path]:
    """The numbered notebooks (``NN_name.ipynb``) of ``directory``, in order."""
    return sorted(directory.glob("[0-9][0-9]_*.ipynb"))


def _require_kernel() -> None:
    missing = [m for m in ("nbclient", "nbformat", "ipykernel") if importlib.util.find_spec(m) is None]
    if missing:
        raise SystemExit(
            f"cannot execute notebooks: {', '.join(missing)} not installed in {sys.executable}; "
            "run: python -m pip install nbclient nbformat ipykernel"
        )


def _kernel_manager() -> Any:
    """A kernel manager that starts ipykernel with this very interpreter (ignores registered kernelspecs)."""
    from jupyter_client.kernelspec import KernelSpecManager
    from jupyter_client.manager import AsyncKernelManager

    specs = KernelSpecManager(kernel_dirs=[], ensure_native_kernel=True)
    return AsyncKernelManager(kernel_name="python3", kernel_spec_manager=specs)


def clean(nb: Any) -> None:
    """Drop what changes on every run without changing the content, in a NotebookNode.

    Cell timings and widget state go; consecutive stream outputs of one cell (stdout, stderr) are
    merged, since how the kernel splits printed text into messages depends on timing.
    """
    for cell in nb.cells:
        cell.metadata.pop("execution", None)
        cell.metadata.pop("ExecuteTime", None)
        if cell.cell_type != "code":
            continue
        merged: list[Any] = []
        for out in cell.outputs:
            last = merged[-1] if merged else None
            if (
                last is not None
                and out.output_type == "stream"
                and last.output_type == "stream"
                and out.name == last.name
            ):
                last.text += out.text
            else:
                merged.append(out)
        cell.outputs = merged
    nb.metadata.pop("widgets", None)


def execute(path: Path, *, cwd: Path | None = None, timeout_s: int = CELL_TIMEOUT_S) -> Any:
    """Run the notebook at ``path`` in a fresh kernel with working directory ``cwd`` (default: its folder).

    Returns the executed notebook (a ``nbformat.NotebookNode``); raises
    ``nbclient.exceptions.CellExecutionError`` naming the failing cell.
    """
    import nbformat
    from nbclient import NotebookClient

    nb = nbformat.read(path, as_version=4)
    client = NotebookClient(
        nb,
        km=_kernel_manager(),
        timeout=timeout_s,
        record_timing=False,
        resources={"metadata": {"path": str(cwd or path.parent)}},
    )
    client.execute()
    clean(nb)
    return nb


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("notebooks", nargs="*", type=Path, help="notebooks to run (default: all in notebooks/)")
    args = parser.parse_args(argv)
    _require_kernel()
    import nbformat
    from nbclient.exceptions import CellExecutionError

    paths = [p.resolve() for p in args.notebooks] or notebook_paths()
    if not paths:
        print(f"no notebooks found in {NOTEBOOK_DIR}", file=sys.stderr)
        return 1
    failed = []
    start = time.perf_counter()
    for path in paths:
        t0 = time.perf_counter()
        try:
            nb = execute(path, cwd=NOTEBOOK_DIR)
        except CellExecutionError as exc:
            failed.append(path.name)
            print(f"FAILED {path.name} after {time.perf_counter() - t0:.1f} s (file left unchanged):\n{exc}")
            continue
        nbformat.write(nb, path)
        size_mb = path.stat().st_size / 1e6
        print(f"{path.name}: {time.perf_counter() - t0:.1f} s, {size_mb:.2f} MB", flush=True)
    print(f"total: {time.perf_counter() - start:.1f} s for {len(paths)} notebook(s)")
    if failed:
        print(f"failed: {', '.join(failed)}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
