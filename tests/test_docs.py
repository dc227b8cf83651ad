"""The documentation names only things that exist.

Every backticked dotted name that starts with ``mobman.`` in the Markdown documentation must
resolve: the longest prefix that imports as a module is imported, and the rest is looked up with
``getattr`` (a field declared by annotation only, e.g. of a frozen dataclass, also counts). Every
backticked path under ``mobman/``, ``tests/``, ``benchmarks/``, ``docs/`` or ``notebooks/`` with
the suffix ``.py``, ``.md`` or ``.ipynb`` must exist, relative to the repository root.

Backticks mean inline code spans and fenced code blocks alike; both are read.
"""

from __future__ import annotations

import importlib
import inspect
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

DOCS = sorted(
    p
    for p in [
        ROOT / "README.md",
        ROOT / "benchmarks" / "README.md",
        ROOT / "notebooks" / "README.md",
        *(ROOT / "docs").glob("*.md"),
    ]
    if p.is_file()
)

_FENCE = re.compile(r"^(```|~~~)[^\n]*\n(.*?)^\1[ \t]*$", re.MULTILINE | re.DOTALL)
_SPAN = re.compile(r"(`+)(.+?)\1", re.DOTALL)
_NAME = re.compile(r"(?<![\w.])mobman(?:\.[A-Za-z_]\w*)+")
_PATH = re.compile(r"(?<![\w./-])(?:mobman|tests|benchmarks|docs|notebooks)/[\w./-]*?\.(?:py|md|ipynb)(?![\w/])")


def code_spans(text: str) -> list[str]:
    """The contents of the fenced code blocks and of the inline code spans of Markdown ``text``."""
    blocks = [m.group(2) for m in _FENCE.finditer(text)]
    rest = _FENCE.sub("", text)
    return blocks + [m.group(2) for m in _SPAN.finditer(rest)]


def _references(pattern: re.Pattern[str]) -> list[tuple[str, str]]:
    """(document, match) for every match of ``pattern`` in a code span of the documents, once each."""
    found: dict[tuple[str, str], None] = {}
    for doc in DOCS:
        rel = doc.relative_to(ROOT).as_posix()
        for span in code_spans(doc.read_text(encoding="utf-8")):
            for match in pattern.findall(span):
                found[(rel, match)] = None
    return list(found)


NAMES = _references(_NAME)
PATHS = _references(_PATH)


def resolve(dotted: str) -> object:
    """The object ``dotted`` names: the longest importable module prefix, then attributes."""
    parts = dotted.split(".")
    for n in range(len(parts), 0, -1):
        module_name = ".".join(parts[:n])
        try:
            obj: object = importlib.import_module(module_name)
        except ModuleNotFoundError as exc:
            # only "this prefix is not a module" moves on to a shorter prefix; a module that exists
            # but fails to import is an error
            if exc.name is not None and module_name.startswith(exc.name) and exc.name.startswith("mobman"):
                continue
            raise
        break
    else:
        raise AssertionError(f"no prefix of {dotted} is an importable module")
    for k, attr in enumerate(parts[n:], start=n):
        if hasattr(obj, attr):
            obj = getattr(obj, attr)
        elif inspect.isclass(obj) and any(attr in getattr(c, "__annotations__", {}) for c in obj.__mro__):
            return obj  # a declared field without a class-level value; nothing can follow it
        else:
            where = ".".join(parts[:k])
            raise AssertionError(f"{dotted}: {where} has no attribute {attr!r}")
    return obj


def test_documents_are_found():
    names = {p.relative_to(ROOT).as_posix() for p in DOCS}
    assert "README.md" in names
    assert any(n.startswith("docs/") for n in names)
    assert NAMES and PATHS


def test_code_spans():
    text = "a `mobman.core` b ``x `y` z``\n```python\nimport mobman.sim\n```\n`tests/test_x.py`"
    assert code_spans(text) == ["import mobman.sim\n", "mobman.core", "x `y` z", "tests/test_x.py"]
    assert _NAME.findall("mobman.viz.animation.export_html(robot, t)") == ["mobman.viz.animation.export_html"]
    assert _NAME.findall("mobman reproduce --out results/") == []
    assert _PATH.findall("python -m pytest tests/test_docs.py -q") == ["tests/test_docs.py"]
    assert _PATH.findall("mobman/viz/") == []


def test_resolve():
    from mobman.core.dynamics import ReducedDynamics, ReducedTerms

    assert resolve("mobman.core.dynamics.ReducedDynamics.terms") is ReducedDynamics.terms
    assert resolve("mobman.core.dynamics.ReducedTerms.H") is ReducedTerms
    with pytest.raises(AssertionError, match="has no attribute"):
        resolve("mobman.core.dynamics.no_such_name")
    with pytest.raises(AssertionError, match="has no attribute"):
        resolve("mobman.no_such_module.name")


@pytest.mark.parametrize(("doc", "name"), NAMES, ids=[f"{d}:{n}" for d, n in NAMES])
def test_dotted_name_resolves(doc, name):
    try:
        resolve(name)
    except AssertionError as exc:
        pytest.fail(f"{doc} names `{name}`, which does not resolve: {exc}")


@pytest.mark.parametrize(("doc", "path"), PATHS, ids=[f"{d}:{p}" for d, p in PATHS])
def test_path_exists(doc, path):
    assert (ROOT / path).exists(), f"{doc} names `{path}`, which does not exist"


def test_the_readme_example_is_the_example_file():
    """The README's API example is `examples/api_example.py`, line for line (the README shows what it printed)."""
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    blocks = re.findall(r"^```python\n(.*?)^```", readme, re.MULTILINE | re.DOTALL)
    assert blocks, "README.md has no Python example"
    assert blocks[0] == (ROOT / "examples" / "api_example.py").read_text(encoding="utf-8")
