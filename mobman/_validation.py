"""Small checks shared by the parameter dataclasses and the public functions."""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from mobman.errors import InputError


def finite_float(name: str, value: Any, *, positive: bool = False, nonnegative: bool = False) -> float:
    """Return ``value`` as a float, or raise :class:`InputError` naming ``name``.

    The error names ``name`` as an option (:meth:`mobman.errors.MobmanError.spelled`): the command line writes it as
    the flag the user typed.
    """
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise _refused(name, f"must be a number, got {value!r}") from None
    except OverflowError:  # an integer beyond any float
        raise _refused(name, f"must be finite, got an integer of {len(str(value))} digits") from None
    if not math.isfinite(x):
        raise _refused(name, f"must be finite, got {x}")
    if positive and not x > 0.0:
        raise _refused(name, f"must be > 0, got {x}")
    if nonnegative and not x >= 0.0:
        raise _refused(name, f"must be >= 0, got {x}")
    return x


def _refused(name: str, problem: str) -> InputError:
    """``name problem``, with ``name`` an option the command line spells as its flag."""
    return InputError("{" + name + "} " + problem, options={name: None})


def finite_array(name: str, value: Any, shape: Sequence[int | None] | None = None) -> NDArray[np.float64]:
    """Return ``value`` as a float array of the given shape (``None`` = any length).

    Raises :class:`InputError` for non-numeric, non-finite or wrongly shaped input.
    """
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise InputError(f"{name} must be an array of numbers, got {value!r}") from None
    except OverflowError:  # an integer beyond any float
        raise InputError(f"{name} must be finite, got an integer beyond any float") from None
    if shape is not None:
        if arr.ndim != len(shape) or any(s is not None and s != n for s, n in zip(shape, arr.shape)):
            parts = ["any" if s is None else str(s) for s in shape]
            want = "(" + ", ".join(parts) + ("," if len(parts) == 1 else "") + ")"
            raise InputError(f"{name} must have shape {want}, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise InputError(f"{name} must be finite, got {arr}")
    return arr


def read_text(path: str | Path, what: str) -> str:
    """The UTF-8 text of the file ``path``, ``what`` naming it in errors ("world file").

    Raises:
        InputError: ``path`` does not exist, is a directory, cannot be read (permissions, I/O), or is not UTF-8 text;
            each said as such, with the file's name.
    """
    p = Path(path)
    if p.is_dir():
        raise InputError(f"{what} {str(p)!r} is a directory, not a file")
    if not p.exists():
        raise InputError(f"{what} {str(p)!r} does not exist")
    try:
        data = p.read_bytes()
    except OSError as exc:
        raise InputError(f"{what} {str(p)!r} cannot be read: {exc.strerror or exc}") from None
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise InputError(f"{what} {str(p)!r} is not UTF-8 text (byte {data[exc.start]:#04x} at offset {exc.start})"
                         ) from None  # fmt: skip
