"""The inventory of the second dialect: every function a compiled module exports is named in docs/architecture.md
with its Python twin and the parity test that pins it.

The compiled modules (``_kernels`` and ``_distances``, built by ``mobman native build``) are listed by
introspection: each class they export (its constructor counts as a function) and each method of it; enums,
constants and read-only properties are not functions. The table of section 5 of docs/architecture.md whose header
is ``| compiled export | Python twin | parity test |`` must have a row for each, and each row must name an export
that exists, a Python twin (a backticked ``mobman.`` name; tests/test_docs.py checks that it resolves) and a test
``tests/<file>.py::<test>`` that exists. A new kernel without its row fails here, and so does a row whose export or
test is gone.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from mobman.backends.native import library
from tests.conftest import load_native_or_skip

ROOT = Path(__file__).resolve().parents[1]
ARCHITECTURE = ROOT / "docs" / "architecture.md"
HEADER = "| compiled export | Python twin | parity test |"


@pytest.fixture(scope="module")
def modules():
    """The compiled modules by their names in ``PYBIND11_MODULE``; skipped when not built (failed in CI, where
    ``MOBMAN_REQUIRE_NATIVE=1``)."""
    return {ext.module: load_native_or_skip(ext, "the compiled modules") for ext in library.EXTENSIONS}


def exported_functions(name: str, module) -> set[str]:
    """``name.Class`` for each class with a constructor and ``name.Class.method`` for each method of ``module``."""
    names = set()
    for cls_name, cls in vars(module).items():
        if cls_name.startswith("_") or not isinstance(cls, type) or hasattr(cls, "__members__"):  # enums
            continue
        names.add(f"{name}.{cls_name}")
        for attr, value in vars(cls).items():
            if attr.startswith("_") or isinstance(value, property) or not callable(value):
                continue
            names.add(f"{name}.{cls_name}.{attr}")
    return names


def inventory() -> list[tuple[set[str], list[str], list[str]]]:
    """The rows of the table: (exports, Python twins, tests) named in each."""
    text = ARCHITECTURE.read_text()
    assert HEADER in text, f"docs/architecture.md has no table headed {HEADER!r}"
    rows = []
    for line in text[text.index(HEADER) :].splitlines()[2:]:
        if not line.startswith("|"):
            break
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        assert len(cells) == 3, f"a row of the inventory must have three cells: {line}"
        exports = set(re.findall(r"`(_\w+(?:\.\w+)+)`", cells[0]))
        twins = re.findall(r"`(mobman(?:\.\w+)+)`", cells[1])
        tests = re.findall(r"`(tests/\w+\.py::\w+)`", cells[2])
        rows.append((exports, twins, tests))
    return rows


def test_every_compiled_function_has_its_twin_and_its_parity_test(modules):
    exported = set().union(*(exported_functions(name, m) for name, m in modules.items()))
    assert len(exported) > 10  # the introspection sees the modules' classes and methods
    rows = inventory()
    named = set().union(*(exports for exports, _, _ in rows))
    missing, stale = sorted(exported - named), sorted(named - exported)
    assert not missing, f"compiled exports docs/architecture.md does not list: {missing}"
    assert not stale, f"docs/architecture.md lists exports the compiled modules do not have: {stale}"
    for exports, twins, tests in rows:
        assert twins, f"no Python twin named for {sorted(exports)}"
        assert tests, f"no parity test named for {sorted(exports)}"
        for test in tests:
            path, name = test.split("::")
            source = (ROOT / path).read_text()
            assert re.search(rf"^def {name}\(", source, re.MULTILINE), f"{test} does not exist"


def test_the_introspection_tells_functions_from_constants(modules):
    kernels = modules["_kernels"]
    names = exported_functions("_kernels", kernels)
    assert "_kernels.Robot.whole_body" in names and "_kernels.Robot" in names
    assert not any(n.startswith(("_kernels.SolveStatus", "_kernels.StepStatus")) for n in names)  # enums
    assert "_kernels.Robot.nv" not in names  # a read-only property


# --------------------------------------------------------------------------- the reference code carries no accelerator

#: The packages of the reference implementation: the compiled one is picked when a run is built
#: (mobman.backends.native.laws.compiled_law), never by a branch in these.
REFERENCE_PACKAGES = ("core", "control", "sim")


def test_the_reference_code_takes_no_native_argument_and_has_no_native_branch():
    pattern = re.compile(r"\bnative\s*=|\bnative\s+is\s+(not\s+)?None|native:\s")
    found = [
        f"{path.relative_to(ROOT)}:{n}: {line.strip()}"
        for package in REFERENCE_PACKAGES
        for path in sorted((ROOT / "mobman" / package).rglob("*.py"))
        for n, line in enumerate(path.read_text(encoding="utf-8").splitlines(), start=1)
        if pattern.search(line) and not line.lstrip().startswith("#")
    ]
    assert not found, "choose the implementation when the run is built, not in the reference code:\n" + "\n".join(found)


def test_no_module_is_over_500_lines():
    long = {
        str(path.relative_to(ROOT)): n
        for path in sorted((ROOT / "mobman").rglob("*.py"))
        if (n := len(path.read_text(encoding="utf-8").splitlines())) > 500
    }
    assert not long, f"split these by concept: {long}"
