"""The axes of a sweep configuration: each parameter's values, checked and normalized.

A grid axis is a number (fixed), a list of values or an inclusive ``{"start", "stop", "step"}``
range; a random axis is a number (fixed) or a uniform ``{"low", "high"}`` range. Values are in the
parameter's unit (see :mod:`mobman.studies.sweep`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from mobman.errors import InputError

#: Parameters that must be > 0: speed [m/s] and gains [1/s^2], [1/s].
POSITIVE = frozenset({"speed_m_s", "kp", "kd"})


def number(where: str, value: Any) -> float:
    """``value`` as a finite float (``-0.0`` becomes ``0.0``); ``where`` names it in the error."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise InputError(f"{where} must be a number, got {value!r}")
    x = float(value)
    if not math.isfinite(x):
        raise InputError(f"{where} must be finite, got {value!r}")
    return x + 0.0  # turns -0.0 into 0.0, so that equal points hash equally


def _check_parameter_value(name: str, value: float, where: str) -> None:
    if name in POSITIVE and not value > 0.0:
        raise InputError(f"{where} must be > 0, got {value!r}")


def _inclusive_range(name: str, spec: Mapping[str, Any]) -> tuple[float, ...]:
    start = number(f"parameters.{name}.start", spec["start"])
    stop = number(f"parameters.{name}.stop", spec["stop"])
    step = number(f"parameters.{name}.step", spec["step"])
    if step == 0.0 or (stop - start) * step < 0.0:
        raise InputError(f"parameters.{name}: step {step!r} does not lead from start {start!r} to stop {stop!r}")
    n = int(math.floor((stop - start) / step + 1e-9)) + 1
    if n > 100_000:
        raise InputError(f"parameters.{name}: {n} values from start/stop/step; that is too many for one axis")
    return tuple(round(start + k * step, 12) + 0.0 for k in range(n))


def grid_axis(name: str, spec: Any) -> tuple[float, ...]:
    """The values of the grid axis ``name`` given as ``spec`` (number, list or start/stop/step range)."""
    if isinstance(spec, Mapping):
        keys = set(spec)
        if keys != {"start", "stop", "step"}:
            raise InputError(
                f"parameters.{name}: a grid range needs exactly the keys start, stop, step; got {sorted(keys)}"
            )
        values = _inclusive_range(name, spec)
    elif isinstance(spec, (list, tuple)):
        if not spec:
            raise InputError(f"parameters.{name}: the list of values is empty")
        values = tuple(number(f"parameters.{name}[{i}]", v) for i, v in enumerate(spec))
    else:
        values = (number(f"parameters.{name}", spec),)
    if len(set(values)) != len(values):
        raise InputError(f"parameters.{name}: values repeat: {list(values)}")
    for v in values:
        _check_parameter_value(name, v, f"parameters.{name} value")
    return values


def random_axis(name: str, spec: Any) -> tuple[float, ...]:
    """``(low, high)`` of the random axis ``name``, or ``(value,)`` when ``spec`` is a number (fixed)."""
    if isinstance(spec, Mapping):
        keys = set(spec)
        if keys != {"low", "high"}:
            raise InputError(f"parameters.{name}: a random range needs exactly the keys low, high; got {sorted(keys)}")
        low = number(f"parameters.{name}.low", spec["low"])
        high = number(f"parameters.{name}.high", spec["high"])
        if not low < high:
            raise InputError(f"parameters.{name}: low must be < high, got low={low!r}, high={high!r}")
        if name in POSITIVE and low < 0.0:
            raise InputError(f"parameters.{name}: the range must lie in (0, inf), got low={low!r}")
        return (low, high)
    if isinstance(spec, (list, tuple)):
        raise InputError(
            f'parameters.{name}: random sampling takes a number (fixed) or {{"low": ..., "high": ...}}, not a list'
        )
    value = number(f"parameters.{name}", spec)
    _check_parameter_value(name, value, f"parameters.{name}")
    return (value,)
