"""Plain values of a run record: numbers, tuples and choices checked and stored as JSON can hold them."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from typing import Any, TypeVar

import numpy as np

from mobman.control.gains import Gains
from mobman.control.servo import ServoOptions
from mobman.control.velocity import VelocityGains
from mobman.control.whole_body import CoordinationGains
from mobman.errors import InputError
from mobman.sim.actuation import ActuationOptions

#: A caller's own entry (:attr:`RunLabel.extra`): a JSON scalar.
Scalar = str | int | float | bool | None


# --------------------------------------------------------------------------- plain values


def as_plain(value: Any) -> Any:
    """``value`` in plain Python: arrays, lists and tuples as (nested) tuples, NumPy scalars as bool, int or float.

    An int stays an int, so the JSON keeps its numbers as they were given.
    """
    if isinstance(value, np.ndarray):
        return as_plain(value.tolist())
    if isinstance(value, (list, tuple)):
        return tuple(as_plain(v) for v in value)
    if isinstance(value, np.bool_):
        return bool(value)
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, np.floating):
        return float(value)
    return value


def checked_number(name: str, value: Any) -> float:
    """A finite real number (an int or a float, not a bool), as it was given; :class:`InputError` otherwise."""
    value = as_plain(value)
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise InputError(f"{name} must be a finite number, got {value!r}")
    return value


def checked_numbers(name: str, value: Any, n: int | None = None) -> tuple[float, ...]:
    """A tuple of finite numbers (``n`` of them when given)."""
    items = as_plain(value)
    if not isinstance(items, tuple) or (n is not None and len(items) != n):
        raise InputError(f"{name} must be {n if n is not None else 'a sequence of'} numbers, got {value!r}")
    return tuple(checked_number(f"{name}[{i}]", x) for i, x in enumerate(items))


def checked_pair(name: str, value: Any) -> tuple[float, float]:
    """Two finite numbers (:func:`checked_numbers` with n = 2)."""
    a, b = checked_numbers(name, value, 2)
    return a, b


def checked_text(name: str, value: Any, *, optional: bool = False) -> Any:
    """``value``, checked to be a string (or None with ``optional``); :class:`InputError` naming ``name`` otherwise."""
    if value is None and optional:
        return None
    if not isinstance(value, str):
        raise InputError(f"{name} must be a string, got {value!r}")
    return value


def plain_gains(gains: Gains) -> Gains:
    """``gains`` with plain values (a vector or matrix as nested tuples), so that records compare equal."""
    return Gains(as_plain(gains.kp), as_plain(gains.kd))


def jsonable(value: Any) -> Any:
    """``value`` as JSON data: tuples as lists, non-finite floats as None (JSON null)."""
    if isinstance(value, Mapping):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple, np.ndarray)):
        return [jsonable(v) for v in value]
    value = as_plain(value)
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


T = TypeVar("T")


def checked_instance(name: str, value: Any, cls: type[T], *, optional: bool = False) -> Any:
    """``value``, checked to be a ``cls`` (or None with ``optional``)."""
    if not isinstance(value, cls) and not (optional and value is None):
        raise InputError(f"{name} must be a {cls.__name__}, got {value!r}")
    return value


def checked_choice(name: str, value: Any, choices: tuple[Any, ...]) -> None:
    """Refuse, with an :class:`InputError` naming ``name``, a ``value`` that is not one of ``choices``."""
    if value not in choices:
        raise InputError(f"{name} must be one of {choices}, got {value!r}")


def plain_actuation(actuation: ActuationOptions) -> ActuationOptions:
    """The interface as recorded: velocity-mode settings only in velocity mode, with their defaults filled in."""
    if actuation.mode != "velocity":
        return ActuationOptions(
            mode=actuation.mode, delay_periods=int(actuation.delay_periods), base_profile=actuation.base_profile,
            drives=actuation.drives,
        )  # fmt: skip
    return dataclasses.replace(
        actuation,
        delay_periods=int(actuation.delay_periods),
        velocity_gains=actuation.velocity_gains or VelocityGains(),
        servo=None if actuation.drives is not None else actuation.servo or ServoOptions(),
    )


def gains_data(gains: Gains | CoordinationGains) -> dict[str, Any]:
    """``gains`` as JSON data: the paper law's (kp, kd), or the end effector's, Pr's and the posture's gains."""
    if isinstance(gains, Gains):
        return gains.as_dict()
    return {
        "end_effector": gains.end_effector.as_dict(),
        "reference_point": gains.reference_point.as_dict(),
        "posture_kp": gains.posture_kp,
        "posture_kd": gains.posture_kd,
        "orientation": gains.orientation.as_dict(),
    }
