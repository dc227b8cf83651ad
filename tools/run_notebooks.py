"""Execute the notebooks in notebooks/ and store their outputs in place.

    python tools/run_notebooks.py                                   # all notebooks, in order
    python tools/run_notebooks.py notebooks/02_model_from_urdf.ipynb  # some of them

Each notebook runs top to bottom in a fresh IPython kernel of the Python that runs this script
(ipykernel must be installed in it; no kernel needs to be registered with Jupyter), with
notebooks/ as its working directory. The outputs are written back into the .ipynb file; cell
timing metadata is not recorded, so a rerun changes only what the code prints or draws.
A notebook whose cell fails, or whose outputs show a path of this machine (an interpreter, a temporary
directory: :func:`machine_paths`), is left unchanged on disk, and the script exits with status 1.
"""

from __future__ import annotations

import argparse
import importlib.util
import re
import sys
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
NOTEBOOK_DIR = ROOT / "notebooks"
#: Longest time one cell may run [s].
CELL_TIMEOUT_S = 600
#: What marks a path of the machine that ran a notebook (an interpreter, a temporary directory, a home): an
#: absolute path under a system root (not inside a longer path or a base64 run), or a Python install.
MACHINE_PATH = re.compile(
    r"(?<![\w+/.~-])/(?:root|home|tmp|work|usr|opt|var|private|Users|mnt|srv)/"
    r"|\b[A-Za-z]:\\(?:Users|Windows|Program)"
    r"|site-packages|dist-packages|\.pyenv|\.venv|\bconda/envs"
)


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


def _output_texts(out: Any) -> list[str]:
    """The text an output shows: printed streams, tracebacks, and every non-image representation."""
    texts = [out.get("text", ""), out.get("evalue", ""), *out.get("traceback", [])]
    for mime, value in out.get("data", {}).items():
        if mime.startswith("image/"):  # base64: no text to leak, and any run of characters can occur in it
            continue
        texts.append("".join(value) if isinstance(value, list) else str(value))
    return texts


def machine_paths(nb: Any) -> list[str]:
    """The stored outputs of ``nb`` that show a path of this machine (:data:`MACHINE_PATH`), each as
    ``cell N: ...`` with the match in its context; empty when there are none."""
    found = []
    for number, cell in enumerate(nb.cells):
        for out in cell.get("outputs", []) if cell.cell_type == "code" else []:
            for text in _output_texts(out):
                for match in MACHINE_PATH.finditer(text):
                    start, end = max(0, match.start() - 40), min(len(text), match.end() + 40)
                    found.append(f"cell {number}: ...{text[start:end]}...")
    return found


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
        leaks = machine_paths(nb)
        if leaks:
            failed.append(path.name)
            print(f"FAILED {path.name}: its outputs show paths of this machine (file left unchanged):")
            print("\n".join(f"  {leak}" for leak in leaks))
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
