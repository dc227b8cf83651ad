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


def oriented_path(
    path: PathSource,
    choice: str,
    robot: MobileManipulator,
    start_coords: FloatArray,
    *,
    tool_axis: Sequence[float] | None = None,
) -> tuple[PathSource, OrientationTask | None]:
    """(the path with its target orientation, the law's orientation task) for ``choice`` (module docstring).

    ``start_coords``: the robot's start in minimal coordinates; ``tool_axis``: a in the hand frame (default: the hand
    axis closest to up at the start, :func:`upmost_axis`). ``"free"`` returns ``path`` and None.
    """
    if choice not in ORIENTATIONS:
        raise InputError(f"orientation must be one of {ORIENTATIONS}, got {choice!r}")
    if choice in ("free", "path") and tool_axis is not None:
        raise InputError(f"a tool axis applies to an orientation 'level' or 'fixed', not {choice!r}")
    if choice == "free":
        return path, None
    if choice == "path":
        if not isinstance(path, PosePath):
            raise InputError("orientation 'path' takes the orientations of a pose path (mobman.pose_paths.PosePath)")
        return path, OrientationTask("full")
    start = hand_rotation(robot, start_coords)
    axis = upmost_axis(start) if tool_axis is None else tuple(float(x) for x in tool_axis)
    if choice == "level":
        task = OrientationTask("axis", axis)  # type: ignore[arg-type]  # checked: three floats
        return PosePath(path, LevelAxis(np.array(task.tool_axis), near=start)), task
    task = OrientationTask("full", axis)  # type: ignore[arg-type]
    return PosePath(path, FixedOrientation(level_rotation(task.tool_axis, near=start))), task
