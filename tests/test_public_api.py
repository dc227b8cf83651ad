"""The top-level namespace: a sorted list of user-facing names, each importable, none a backend's."""

import importlib
import inspect

import mobman


def test_all_is_sorted_and_unique():
    assert mobman.__all__ == sorted(set(mobman.__all__))


def test_every_exported_name_exists_and_nothing_public_is_left_out():
    for name in mobman.__all__:
        assert hasattr(mobman, name), name
    imported = {n for n, v in vars(mobman).items() if not n.startswith("_") and not inspect.ismodule(v)}
    assert imported == set(mobman.__all__)


def test_no_backend_internals_are_exported():
    for name in mobman.__all__:
        module = getattr(getattr(mobman, name), "__module__", "") or ""
        assert not module.startswith("mobman.backends"), (name, module)


def test_subpackage_exports_resolve():
    for package in ("mobman.control", "mobman.sim"):
        mod = importlib.import_module(package)
        assert mod.__all__ == sorted(mod.__all__)
        for name in mod.__all__:
            assert hasattr(mod, name), (package, name)
