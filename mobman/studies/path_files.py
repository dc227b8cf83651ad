"""A user's own end-effector path from a file: waypoints, with their times or a speed, through :class:`SplinePath`.

Two formats, told apart by the file's ending:

* **CSV** (``.csv``): a header naming the columns, ``t`` (optional, [s]), ``x``, ``y`` and optionally ``z`` [m], and
  optionally ``rx``, ``ry``, ``rz`` (all three or none, [rad]), then one waypoint per row::

      t,x,y
      0,0,0
      2,0.5,0.5
      4,0,1

* **JSON** (``.json``): ``{"waypoints": [[x, y(, z)], ...], "times_s": [...], "speed_m_s": 0.3, "frame": "start",
  "orientations": [[rx, ry, rz], ...]}``, with ``times_s`` or ``speed_m_s`` (or neither: the command's speed), and
  ``frame`` and ``orientations`` optional.

The waypoints are offsets from the end effector's start (``frame`` "start", the default, and always in a CSV file): the
path starts where the hand is, and a first waypoint away from the origin gets the origin put before it. With
``frame`` "world" they are world-frame points, and the hand starts off the path when the first one is not where it
is. A waypoint without ``z`` keeps the start's height. Without times, the waypoints are reached at the given speed
along the straight lines between them (the spline, at rest at both ends, is faster between waypoints and slower near
them). Every error names the file and, where it can, the line or the entry.

Orientations (``rx, ry, rz`` columns, ``"orientations"``): one per waypoint of the file, each the hand's target
orientation at that waypoint's time as a rotation vector r [rad] (the unit axis times the angle, world axes). Like
the waypoints they are turns from the hand's start (``frame`` "start", and always in a CSV file): R_d = exp([r]x)
R_0, with R_0 the hand's rotation at the start (``start_rotation``), so r = 0 holds the start orientation; with
``frame`` "world" they are the hand's orientations in the world, R_d = exp([r]x). They make the path a
:class:`mobman.pose_paths.PosePath`: the spline, and :class:`mobman.pose_paths.SlerpOrientation` through the
orientations at the spline's times of their waypoints (the hand holds the first one from the start, where the origin
was put before the waypoints). Consecutive orientations must be less than 180 degrees apart.
"""

from __future__ import annotations

import csv
import io
import json
import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from mobman._validation import finite_float, read_text
from mobman.errors import InputError
from mobman.paths import SplinePath
from mobman.pose_paths import MAX_KEYFRAME_ANGLE_RAD, PosePath, SlerpOrientation, checked_rotation

#: The frames a path file's waypoints may be given in.
FRAMES = ("start", "world")
#: A CSV path file's columns: time [s], position [m], orientation as a rotation vector [rad].
CSV_COLUMNS = ("t", "x", "y", "z", "rx", "ry", "rz")
ROTATION_COLUMNS = ("rx", "ry", "rz")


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


def oriented_path(
    spline: SplinePath,
    rotation_vectors_rad: ArrayLike,
    *,
    names: Sequence[str] | None = None,
    start_rotation: ArrayLike | None = None,
) -> PosePath:
    """``spline`` with the hand's target orientations at the times of its last K waypoints, joined by SLERP.

    ``rotation_vectors_rad`` (K, 3) [rad]: rotation vectors r in world axes, R_d = exp([r]x) R_0 with R_0 =
    ``start_rotation`` (default the identity: r is then the orientation itself), one per waypoint the user gave (the
    spline may have the origin put before them; the first orientation is then held from the start). ``names``: how an
    error names each orientation (default ``orientations[k]``).
    """
    vectors = np.asarray(rotation_vectors_rad, dtype=float)
    count = len(spline.times_s)
    if vectors.ndim != 2 or vectors.shape[1] != 3 or not 1 <= len(vectors) <= count:
        raise InputError(f"the orientations must be 1 to {count} [rx, ry, rz] rows, got an array of shape "
                         f"{vectors.shape}")  # fmt: skip
    if not np.all(np.isfinite(vectors)):
        raise InputError("the orientations must be finite numbers [rad]")
    labels = list(names) if names is not None else [f"orientations[{k}]" for k in range(len(vectors))]
    start = np.eye(3) if start_rotation is None else checked_rotation("the hand's start rotation", start_rotation)
    rotations = [np.asarray(pin.exp3(r), dtype=float) @ start for r in vectors]
    times = spline.times_s[count - len(vectors) :]
    for k in range(len(rotations) - 1):
        angle = float(np.linalg.norm(pin.log3(rotations[k].T @ rotations[k + 1])))
        if angle > MAX_KEYFRAME_ANGLE_RAD:
            raise InputError(f"{labels[k]} and {labels[k + 1]} are 180 degrees apart: the turn between them is "
                             "ambiguous; add a waypoint between them")  # fmt: skip
    return PosePath(spline, SlerpOrientation(times, rotations))


def load_path_file(
    file: str | Path,
    start_m: ArrayLike,
    *,
    speed_m_s: float | None = None,
    start_rotation: ArrayLike | None = None,
) -> SplinePath | PosePath:
    """The path of a CSV or JSON path file (module docstring) from the end effector's start ``start_m`` [m].

    ``speed_m_s`` [m/s]: the speed when the file gives neither times nor a speed. A file with orientations gives a
    :class:`mobman.pose_paths.PosePath` (:func:`oriented_path`), one without a :class:`SplinePath`; its orientations
    are turns from ``start_rotation``, the hand's rotation at the start (default the identity), unless the JSON's
    frame is "world".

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
            spline = waypoint_path(start_m, points, times_s=times, speed_m_s=None if times is not None else speed_m_s)
            if "rx" not in columns:
                return spline
            vectors = rows[:, [columns.index(c) for c in ROTATION_COLUMNS]]
            names = [f"line {k + 2}" for k in range(len(vectors))]
            return oriented_path(spline, vectors, names=names, start_rotation=start_rotation)
        if path.suffix.lower() == ".json":
            return _json(text, start_m, speed_m_s, start_rotation)
    except InputError as exc:
        raise InputError(f"path file {path}: {exc}") from None
    raise InputError(f"path file {path}: give a .csv or a .json file")


def _csv(text: str) -> tuple[list[str], np.ndarray]:
    """The header's column names and the rows as floats, checked."""
    lines = [row for row in csv.reader(io.StringIO(text)) if row and any(cell.strip() for cell in row)]
    if len(lines) < 2:
        raise InputError("a CSV path needs a header (t,x,y or x,y[,z]) and at least one waypoint")
    columns = [c.strip().lower() for c in lines[0]]
    unknown = [c for c in columns if c not in CSV_COLUMNS]
    if unknown or "x" not in columns or "y" not in columns or len(set(columns)) != len(columns):
        raise InputError(f"the header must name the columns t (optional), x, y, z (optional) and rx, ry, rz "
                         f"(optional), got {lines[0]}")  # fmt: skip
    rotation = [c for c in ROTATION_COLUMNS if c in columns]
    if rotation and len(rotation) != len(ROTATION_COLUMNS):
        raise InputError(f"the header names {', '.join(rotation)} of the orientation columns: give all of rx, ry, rz "
                         "or none")  # fmt: skip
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


def _json(
    text: str, start_m: ArrayLike, speed_m_s: float | None, start_rotation: ArrayLike | None
) -> SplinePath | PosePath:
    """The path of a JSON path file's object."""
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise InputError(f"not JSON (line {exc.lineno}, column {exc.colno}: {exc.msg})") from None
    if not isinstance(data, dict) or "waypoints" not in data:
        raise InputError('a JSON path is an object with "waypoints" (and "times_s" or "speed_m_s", "frame", '
                         '"orientations")')  # fmt: skip
    unknown = sorted(set(data) - {"waypoints", "times_s", "speed_m_s", "frame", "orientations"})
    if unknown:
        raise InputError(f"unknown entries {unknown}; the entries are waypoints, times_s, speed_m_s, frame, "
                         "orientations")  # fmt: skip
    points = data["waypoints"]
    if not isinstance(points, list) or not all(
        isinstance(p, list) and all(isinstance(c, (int, float)) and not isinstance(c, bool) for c in p) for p in points
    ):
        raise InputError('"waypoints" must be a list of [x, y] or [x, y, z] number lists')
    if len({len(p) for p in points}) > 1:
        raise InputError('"waypoints" mixes points of different sizes')
    if not all(_fits_a_float(c) for p in points for c in p):
        raise InputError('"waypoints" must be finite numbers [m]')
    times = data.get("times_s")
    if times is not None and (
        not isinstance(times, list)
        or len(times) != len(points)
        or not all(isinstance(c, (int, float)) and not isinstance(c, bool) for c in times)
    ):
        raise InputError('"times_s" must be a list of numbers, one per waypoint')
    if times is not None and not all(_fits_a_float(c) for c in times):
        raise InputError('"times_s" must be finite numbers [s]')
    if times is not None and np.any(np.diff(times) <= 0):
        raise InputError('"times_s" must be strictly increasing')
    speed = data.get("speed_m_s", speed_m_s if times is None else None)
    if times is not None and "speed_m_s" in data:
        raise InputError('give "times_s" or "speed_m_s", not both')
    vectors = _json_orientations(data.get("orientations"), len(points))
    frame = data.get("frame", "start")
    spline = waypoint_path(start_m, np.array(points, dtype=float), times_s=times, speed_m_s=speed, frame=frame)
    if vectors is None:
        return spline
    names = [f'"orientations"[{k}]' for k in range(len(vectors))]
    return oriented_path(spline, vectors, names=names, start_rotation=start_rotation if frame == "start" else None)


def _json_orientations(entry: object, count: int) -> np.ndarray | None:
    """A JSON path's ``"orientations"`` as (count, 3) rotation vectors [rad], checked; None when it has none."""
    if entry is None:
        return None
    if not isinstance(entry, list) or len(entry) != count:
        got = f"{len(entry)} entries" if isinstance(entry, list) else f"a {type(entry).__name__}"
        raise InputError(f'"orientations" must be a list of one [rx, ry, rz] per waypoint ({count}), got {got}')
    for k, r in enumerate(entry):
        if not (isinstance(r, list) and len(r) == 3
                and all(isinstance(c, (int, float)) and not isinstance(c, bool) for c in r)):  # fmt: skip
            raise InputError(f'"orientations"[{k}] must be a rotation vector [rx, ry, rz] of numbers [rad], got {r!r}')
        if not all(_fits_a_float(c) for c in r):
            raise InputError(f'"orientations"[{k}] must be finite, got {r!r}')
    return np.array(entry, dtype=float)


def _fits_a_float(c: float) -> bool:
    """Whether the JSON number ``c`` is a finite float (an integer literal may be beyond any float)."""
    return math.isfinite(c) if isinstance(c, float) else abs(c) < 2**1023
