"""A user's own end-effector path from a file: waypoints, with their times or a speed, through :class:`SplinePath`.

Two formats, told apart by the file's ending:

* **CSV** (``.csv``): a header naming the columns, ``t`` (optional, [s]), ``x``, ``y`` and optionally ``z`` [m], then
  one waypoint per row::

      t,x,y
      0,0,0
      2,0.5,0.5
      4,0,1

* **JSON** (``.json``): ``{"waypoints": [[x, y(, z)], ...], "times_s": [...], "speed_m_s": 0.3, "frame": "start"}``,
  with ``times_s`` or ``speed_m_s`` (or neither: the command's speed), and ``frame`` optional.

The waypoints are offsets from the end effector's start (``frame`` "start", the default, and always in a CSV file): the
path starts where the hand is, and a first waypoint away from the origin gets the origin put before it. With
``frame`` "world" they are world-frame points, and the hand starts off the path when the first one is not where it
is. A waypoint without ``z`` keeps the start's height. Without times, the waypoints are reached at the given speed
along the straight lines between them (the spline, at rest at both ends, is faster between waypoints and slower near
them). Every error names the file and, where it can, the line or the entry.
"""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike

from mobman._validation import finite_float, read_text
from mobman.errors import InputError
from mobman.paths import SplinePath

#: The frames a path file's waypoints may be given in.
FRAMES = ("start", "world")


def waypoint_path(
    start_m: ArrayLike,
    waypoints_m: ArrayLike,
    *,
    times_s: ArrayLike | None = None,
    speed_m_s: float | None = None,
    frame: str = "start",
) -> SplinePath:
    """The spline through ``waypoints_m`` (K, 2 or 3) [m], from the end effector's start ``start_m`` (module docstring).

    ``times_s`` (K,) [s] when the waypoints have times, else ``speed_m_s`` [m/s] gives them.
    """
    start = np.asarray(start_m, dtype=float)
    points = np.asarray(waypoints_m, dtype=float)
    if points.ndim != 2 or points.shape[1] not in (2, 3) or len(points) < 1:
        raise InputError(f"the waypoints must be (x, y) or (x, y, z) rows, got an array of shape {points.shape}")
    if not np.all(np.isfinite(points)):
        raise InputError("the waypoints must be finite numbers [m]")
    if frame not in FRAMES:
        raise InputError(f"frame must be one of {FRAMES}, got {frame!r}")
    if points.shape[1] == 2 and start.size == 3:  # the start's height, kept
        height = 0.0 if frame == "start" else float(start[2])
        points = np.column_stack([points, np.full(len(points), height)])
    if points.shape[1] == 3 and start.size == 2:
        raise InputError("the waypoints have a height (z) but the end effector's path is planar: give x and y only")
    times = None if times_s is None else np.asarray(times_s, dtype=float)
    if frame == "start":
        if np.any(points[0] != 0.0):  # the path starts where the hand is
            points = np.vstack([np.zeros(points.shape[1]), points])
            if times is not None:
                if times[0] <= 0.0:
                    raise InputError("a first waypoint away from the start needs a time > 0: the hand is at the start "
                                     "at t = 0")  # fmt: skip
                times = np.concatenate([[0.0], times])
        points = points + start
    if times is None:
        speed = finite_float("speed_m_s", 0.3 if speed_m_s is None else speed_m_s, positive=True)
        steps = np.linalg.norm(np.diff(points, axis=0), axis=1)
        if np.any(steps <= 0.0):
            raise InputError("two waypoints in a row are the same point: give times, or drop one")
        times = np.concatenate([[0.0], np.cumsum(steps) / speed])
    elif speed_m_s is not None:
        raise InputError("give the waypoints' times or a speed, not both")
    if len(points) < 2:
        raise InputError("a path needs at least two waypoints (with the start)")
    return SplinePath(times, points)


def load_path_file(file: str | Path, start_m: ArrayLike, *, speed_m_s: float | None = None) -> SplinePath:
    """The path of a CSV or JSON path file (module docstring) from the end effector's start ``start_m`` [m].

    ``speed_m_s`` [m/s]: the speed when the file gives neither times nor a speed.

    Raises:
        InputError: the file cannot be read, or what it holds is not a path (naming the line or the entry).
    """
    path = Path(file)
    text = read_text(path, "path file")
    try:
        if path.suffix.lower() == ".csv":
            columns, rows = _csv(text)
            times = rows[:, columns.index("t")] if "t" in columns else None
            xyz = [c for c in ("x", "y", "z") if c in columns]
            points = rows[:, [columns.index(c) for c in xyz]]
            return waypoint_path(start_m, points, times_s=times, speed_m_s=None if times is not None else speed_m_s)
        if path.suffix.lower() == ".json":
            return _json(text, start_m, speed_m_s)
    except InputError as exc:
        raise InputError(f"path file {path}: {exc}") from None
    raise InputError(f"path file {path}: give a .csv or a .json file")


def _csv(text: str) -> tuple[list[str], np.ndarray]:
    """The header's column names and the rows as floats, checked."""
    lines = [row for row in csv.reader(io.StringIO(text)) if row and any(cell.strip() for cell in row)]
    if len(lines) < 2:
        raise InputError("a CSV path needs a header (t,x,y or x,y[,z]) and at least one waypoint")
    columns = [c.strip().lower() for c in lines[0]]
    unknown = [c for c in columns if c not in ("t", "x", "y", "z")]
    if unknown or "x" not in columns or "y" not in columns or len(set(columns)) != len(columns):
        raise InputError(f"the header must name the columns t (optional), x, y and z (optional), got {lines[0]}")
    rows = []
    for number, row in enumerate(lines[1:], start=2):
        if len(row) != len(columns):
            raise InputError(f"line {number} has {len(row)} values, the header {len(columns)}")
        try:
            values = [float(cell) for cell in row]
        except ValueError:
            raise InputError(f"line {number}: {row} is not all numbers") from None
        if not all(np.isfinite(values)):
            raise InputError(f"line {number}: {row} is not all finite")
        rows.append(values)
    return columns, np.array(rows)


def _json(text: str, start_m: ArrayLike, speed_m_s: float | None) -> SplinePath:
    """The path of a JSON path file's object."""
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise InputError(f"not JSON (line {exc.lineno}, column {exc.colno}: {exc.msg})") from None
    if not isinstance(data, dict) or "waypoints" not in data:
        raise InputError('a JSON path is an object with "waypoints" (and "times_s" or "speed_m_s", "frame")')
    unknown = sorted(set(data) - {"waypoints", "times_s", "speed_m_s", "frame"})
    if unknown:
        raise InputError(f"unknown entries {unknown}; the entries are waypoints, times_s, speed_m_s, frame")
    points = data["waypoints"]
    if not isinstance(points, list) or not all(
        isinstance(p, list) and all(isinstance(c, (int, float)) and not isinstance(c, bool) for c in p) for p in points
    ):
        raise InputError('"waypoints" must be a list of [x, y] or [x, y, z] number lists')
    if len({len(p) for p in points}) > 1:
        raise InputError('"waypoints" mixes points of different sizes')
    times = data.get("times_s")
    if times is not None and (
        not isinstance(times, list)
        or len(times) != len(points)
        or not all(isinstance(c, (int, float)) and not isinstance(c, bool) for c in times)
    ):
        raise InputError('"times_s" must be a list of numbers, one per waypoint')
    if times is not None and np.any(np.diff(times) <= 0):
        raise InputError('"times_s" must be strictly increasing')
    speed = data.get("speed_m_s", speed_m_s if times is None else None)
    if times is not None and "speed_m_s" in data:
        raise InputError('give "times_s" or "speed_m_s", not both')
    frame = data.get("frame", "start")
    return waypoint_path(start_m, np.array(points, dtype=float), times_s=times, speed_m_s=speed, frame=frame)
