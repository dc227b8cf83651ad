"""Checks of an animation's inputs, before any MeshCat server starts.

Every one raises :class:`mobman.errors.InputError` (or, for the output path, :class:`mobman.errors.MobmanError`) naming
what is wrong.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from mobman._types import FloatArray
from mobman.core.model import MobileManipulator
from mobman.errors import InputError, MobmanError

_UNIT_PAIR_TOLERANCE = 1e-3  # [1] accepted |norm - 1| of a (cos, sin) pair in q before renormalising


def positive(name: str, value: Any) -> float:
    """``value`` as a finite float > 0."""
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise InputError(f"{name} must be a number, got {value!r}") from None
    if not math.isfinite(x) or x <= 0.0:
        raise InputError(f"{name} must be a finite number > 0, got {value!r}")
    return x


def _float_array(name: str, value: Any) -> FloatArray:
    try:
        return np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise InputError(f"{name} must be an array of numbers") from None


def _first_non_finite(name: str, arr: FloatArray) -> None:
    bad = np.argwhere(~np.isfinite(arr))
    if bad.size:
        where = ", ".join(str(int(i)) for i in bad[0])
        raise InputError(f"{name} must be finite; {name}[{where}] = {arr[tuple(bad[0])]}")


def check_times(times_s: Any) -> FloatArray:
    """(N,) finite, strictly increasing sample times [s], N >= 2."""
    times = _float_array("times_s", times_s)
    if times.ndim != 1:
        raise InputError(f"times_s must have shape (N,), got {times.shape}")
    if times.size == 0:
        raise InputError("the trajectory is empty: times_s has no samples")
    if times.size < 2:
        raise InputError("an animation needs at least two samples, times_s has one")
    _first_non_finite("times_s", times)
    steps = np.diff(times)
    if np.any(steps <= 0.0):
        i = int(np.argmax(steps <= 0.0))
        raise InputError(
            f"times_s must be strictly increasing; times_s[{i + 1}] = {times[i + 1]} follows times_s[{i}] = {times[i]}"
        )
    return times


def _unit_pair_columns(model: Any) -> list[int]:
    """First q index of every (cos, sin) pair in q: the planar root and continuous joints."""
    cols = []
    for jid in range(1, model.njoints):
        joint = model.joints[jid]
        if joint.shortname() == "JointModelPlanar":
            cols.append(joint.idx_q + 2)
        elif joint.nq == 2 and joint.nv == 1:
            cols.append(joint.idx_q)
    return cols


def check_trajectory(robot: MobileManipulator, times_s: Any, q_trajectory: Any) -> tuple[FloatArray, FloatArray]:
    """The checked times and a copy of the configurations with every (cos, sin) pair renormalised."""
    times = check_times(times_s)
    q = _float_array("q_trajectory", q_trajectory)
    if q.shape != (len(times), robot.nq):
        raise InputError(
            f"q_trajectory must have shape ({len(times)}, {robot.nq}) (one configuration of "
            f"{robot.name} per sample of times_s), got {q.shape}"
        )
    _first_non_finite("q_trajectory", q)
    for col in _unit_pair_columns(robot.model):
        norms = np.hypot(q[:, col], q[:, col + 1])
        off = np.abs(norms - 1.0) > _UNIT_PAIR_TOLERANCE
        if np.any(off):
            i = int(np.argmax(off))
            raise InputError(
                f"q_trajectory[{i}, {col}:{col + 2}] must be a (cos, sin) pair of norm 1, its norm is {norms[i]:.6g}"
            )
        q[:, col] /= norms
        q[:, col + 1] /= norms
    return times, q


def check_points(name: str, value: Any, rows: int | None) -> FloatArray:
    """(rows, 3) finite world points [m] (any number >= 2 when ``rows`` is None)."""
    pts = _float_array(name, value)
    if pts.ndim != 2 or pts.shape[1] != 3 or (rows is not None and pts.shape[0] != rows):
        want = f"({rows}, 3)" if rows is not None else "(M, 3)"
        raise InputError(f"{name} must have shape {want} (world points [m]), got {pts.shape}")
    if pts.shape[0] < 2:
        raise InputError(f"{name} needs at least two points to draw a line, got {pts.shape[0]}")
    _first_non_finite(name, pts)
    return pts


def check_traces(traces: Mapping[str, Any] | None, rows: int) -> dict[str, FloatArray]:
    """Scene node name -> (rows, 3) points, in the order of ``traces``."""
    if traces is None:
        return {}
    if not isinstance(traces, Mapping):
        raise InputError(f"traces must be a dict name -> (N, 3) points, got {type(traces).__name__}")
    out: dict[str, FloatArray] = {}
    for name, value in traces.items():
        if not isinstance(name, str) or not name.strip():
            raise InputError(f"trace names must be non-empty strings, got {name!r}")
        node = node_name(name)
        if node in out:
            raise InputError(f"two traces map to the same scene name {node!r}; rename one of them")
        out[node] = check_points(f"traces[{name!r}]", value, rows)
    return out


def check_output_path(out: Path) -> None:
    """``out`` can be written: not a directory, in a directory that exists and is writable."""
    if out.is_dir():
        raise MobmanError(f"cannot write the animation to {out}: it is a directory")
    parent = out.parent
    if not parent.is_dir():
        raise MobmanError(f"cannot write the animation to {out}: directory {parent} does not exist")
    if not os.access(parent, os.W_OK):
        raise MobmanError(f"cannot write the animation to {out}: directory {parent} is not writable")


def node_name(name: str) -> str:
    """A MeshCat path element: no '/', not empty."""
    return name.strip().replace("/", "_")
