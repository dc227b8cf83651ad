"""The hand's orientation in a named run: free, a tool axis held level, or a whole orientation held fixed.

* ``"free"``: the end effector is a point (its position only); the wrist follows the posture term.
* ``"level"``: a tool axis of the hand frame is held vertical, pointing up (a cup carried level): an ``"axis"`` task
  (:class:`mobman.core.orientation.OrientationTask`, 2 rows) whose target is :class:`mobman.pose_paths.LevelAxis`.
  The rotation about the axis is free.
* ``"fixed"``: the whole orientation is held (a ``"full"`` task, 3 rows): the hand's start orientation turned by the
  smallest rotation that makes the tool axis vertical (:func:`mobman.pose_paths.level_rotation`), so a cup is also
  carried level, and not turned.
* ``"path"``: the path's own target orientations (a :class:`mobman.pose_paths.PosePath`, e.g. a path file with
  orientations), the whole rotation.

The tool axis is by default the hand-frame axis (+-x, +-y or +-z) that points closest to world up at the start
posture: for TIAGo's ``arm_tool_link`` at its preferred posture, -x (19.4 deg from vertical).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pinocchio as pin

from mobman._types import FloatArray
from mobman.core.model import MobileManipulator
from mobman.core.orientation import OrientationTask
from mobman.errors import InputError
from mobman.paths import PathSource
from mobman.pose_paths import FixedOrientation, LevelAxis, PosePath, level_rotation

#: The orientation choices of a named run (module docstring).
ORIENTATIONS = ("free", "level", "fixed", "path")


def hand_rotation(robot: MobileManipulator, coords: FloatArray) -> FloatArray:
    """The end-effector frame's rotation (world axes) at minimal coordinates ``coords``, (3, 3)."""
    data = robot.create_data()
    pin.framesForwardKinematics(robot.model, data, robot.configuration(coords))
    return np.array(data.oMf[robot.end_effector_frame_id].rotation)


def upmost_axis(rotation: FloatArray) -> tuple[float, float, float]:
    """The hand-frame axis (+-x, +-y or +-z) that points closest to world up for the hand's ``rotation``."""
    k = int(np.argmax(np.abs(rotation[2])))
    axis = np.zeros(3)
    axis[k] = 1.0 if rotation[2, k] >= 0.0 else -1.0
    return (float(axis[0]), float(axis[1]), float(axis[2]))


def orientation_task(
    choice: str, start_rotation: FloatArray, *, tool_axis: Sequence[float] | None = None
) -> OrientationTask | None:
    """The law's orientation task for ``choice`` (module docstring), None for "free".

    ``start_rotation``: the hand's rotation at the start; ``tool_axis``: a in the hand frame (default: the hand axis
    closest to up at the start, :func:`upmost_axis`).
    """
    if choice not in ORIENTATIONS:
        raise InputError(f"orientation must be one of {ORIENTATIONS}, got {choice!r}")
    if choice in ("free", "path") and tool_axis is not None:
        raise InputError(f"a tool axis applies to an orientation 'level' or 'fixed', not {choice!r}")
    if choice == "free":
        return None
    if choice == "path":
        return OrientationTask("full")
    axis = upmost_axis(start_rotation) if tool_axis is None else tuple(float(x) for x in tool_axis)
    return OrientationTask("axis" if choice == "level" else "full", axis)  # type: ignore[arg-type]  # checked there


def oriented_path(
    path: PathSource, choice: str, task: OrientationTask | None, start_rotation: FloatArray
) -> PathSource:
    """``path`` with the target orientation of ``choice`` for ``task`` (:func:`orientation_task`; module docstring).

    ``start_rotation``: the hand's rotation at the start. "free" returns ``path``; "path" checks it is a pose path.
    """
    if choice == "free" or task is None:
        return path
    if choice == "path":
        if not isinstance(path, PosePath):
            raise InputError("orientation 'path' takes the orientations of a pose path (mobman.pose_paths.PosePath)")
        return path
    if choice == "level":
        return PosePath(path, LevelAxis(np.array(task.tool_axis), near=start_rotation))
    return PosePath(path, FixedOrientation(level_rotation(task.tool_axis, near=start_rotation)))
