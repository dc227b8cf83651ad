"""The axes of a sweep configuration: each parameter's values, checked and normalized.

A grid axis is a number (fixed), a list of values or an inclusive ``{"start", "stop", "step"}``
range; a random axis is a number (fixed) or a uniform ``{"low", "high"}`` range (high excluded). Values
are in the parameter's unit and of its kind (:class:`mobman.studies.sweep.schema.Parameter`): integer
parameters (seeds) take integers, and their random ranges draw integers.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from mobman.errors import InputError
from mobman.studies.sweep.schema import Parameter


def number(where: str, value: Any) -> float:
    """``value`` as a finite float (``-0.0`` becomes ``0.0``); ``where`` names it in the error."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise InputError(f"{where} must be a number, got {value!r}")
    x = float(value)
    if not math.isfinite(x):
        raise InputError(f"{where} must be finite, got {value!r}")
    return x + 0.0  # turns -0.0 into 0.0, so that equal points hash equally


def _check_parameter_value(param: Parameter, value: float, where: str) -> float | int:
    """``value`` checked against the kind of ``param``; an ``int`` for an integer parameter."""
    if param.kind == "positive" and not value > 0.0:
        raise InputError(f"{where} must be > 0, got {value!r}")
    if param.kind == "nonnegative" and not value >= 0.0:
        raise InputError(f"{where} must be >= 0, got {value!r}")
    if param.kind == "relative" and not -0.5 < value < 0.5:
        raise InputError(f"{where} is a relative error and must lie in (-0.5, 0.5), got {value!r}")
    if param.kind == "integer":
        if value != math.floor(value) or value < 0.0:
            raise InputError(f"{where} must be an integer >= 0, got {value!r}")
        return int(value)
    return value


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


def grid_axis(param: Parameter, spec: Any) -> tuple[float, ...]:
    """The values of the grid axis of ``param`` given as ``spec`` (number, list or start/stop/step range)."""
    name = param.name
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
    return tuple(_check_parameter_value(param, v, f"parameters.{name} value") for v in values)


def random_axis(param: Parameter, spec: Any) -> tuple[float, ...]:
    """``(low, high)`` of the random axis of ``param``, or ``(value,)`` when ``spec`` is a number (fixed)."""
    name = param.name
    if isinstance(spec, Mapping):
        keys = set(spec)
        if keys != {"low", "high"}:
            raise InputError(f"parameters.{name}: a random range needs exactly the keys low, high; got {sorted(keys)}")
        low = number(f"parameters.{name}.low", spec["low"])
        high = number(f"parameters.{name}.high", spec["high"])
        if not low < high:
            raise InputError(f"parameters.{name}: low must be < high, got low={low!r}, high={high!r}")
        _check_range(param, low, high)
        return (int(low), int(high)) if param.kind == "integer" else (low, high)
    if isinstance(spec, (list, tuple)):
        raise InputError(
            f'parameters.{name}: random sampling takes a number (fixed) or {{"low": ..., "high": ...}}, not a list'
        )
    return (_check_parameter_value(param, number(f"parameters.{name}", spec), f"parameters.{name}"),)


def _check_range(param: Parameter, low: float, high: float) -> None:
    """Refuse a random range ``[low, high)`` [unit of ``param``] outside the values of its kind."""
    name = param.name
    if param.kind in ("positive", "nonnegative") and low < 0.0:
        bounds = "(0, inf)" if param.kind == "positive" else "[0, inf)"
        raise InputError(f"parameters.{name}: the range must lie in {bounds}, got low={low!r}")
    if param.kind == "relative" and not (-0.5 < low and high <= 0.5):
        raise InputError(f"parameters.{name}: the range must lie in (-0.5, 0.5), got [{low!r}, {high!r})")
    if param.kind == "integer":
        _check_parameter_value(param, low, f"parameters.{name}.low")
        _check_parameter_value(param, high, f"parameters.{name}.high")
