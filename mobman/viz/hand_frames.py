"""The hand's frame and its target in an animation: two small animated triads, and the tool axis of an axis task.

Under MeshCat's ``/meshcat`` root::

    frames/hand_frame               animated: the hand's logged pose (position and rotation)
    frames/hand_frame/triad         its x, y, z axes: red, green, blue lines
    frames/hand_frame/tool_axis     the tool axis a (axis task): a magenta rod
    frames/target_frame             animated: the target pose (target position, target rotation R_d)
    frames/target_frame/triad       its x, y, z axes, dashed
    frames/target_frame/tool_axis   R_d a, a fainter magenta rod

The two frame nodes get one position and one quaternion track each, with the robot's key times, in the page's one
animation; the triads and rods are fixed in their frame node. They are drawn over the robot (no depth test), so that
they stay in sight inside the hand's meshes.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import meshcat.geometry as mg
import numpy as np
import pinocchio as pin

from mobman._types import FloatArray, IntArray
from mobman.core.orientation import OrientationTask, is_rotation, tangent_basis
from mobman.errors import InputError
from mobman.viz.checks import check_points
from mobman.viz.scene import LegendEntry, Scene
from mobman.viz.tracks import pose_matrix

FRAMES_NODE = "frames"
HAND_FRAME_NODE = "hand_frame"
TARGET_FRAME_NODE = "target_frame"
TRIAD_NODE = "triad"
TOOL_AXIS_NODE = "tool_axis"
#: Colours (0xRRGGBB) of a triad's x, y and z axes.
AXIS_COLOURS = (0xFF0000, 0x00FF00, 0x0000FF)
#: Length [m] of a triad's axes.
TRIAD_LENGTH_M = 0.08
#: Dashes along each axis of the target's triad.
TARGET_DASHES = 4
#: Colour (0xRRGGBB) of the hand's tool axis, and of its target (paler, and drawn 60 % opaque).
TOOL_AXIS_COLOUR = 0xFF00FF
TARGET_TOOL_AXIS_COLOUR = 0xFF99FF
TARGET_TOOL_AXIS_OPACITY = 0.6
#: Length and radius [m] of the tool axis's rod.
TOOL_AXIS_LENGTH_M = 0.12
TOOL_AXIS_RADIUS_M = 0.004
HAND_FRAME_LABEL = "hand frame (x, y, z)"
TARGET_FRAME_LABEL = "target frame at the target position (x, y, z; dashed)"
TOOL_AXIS_LABEL = "tool axis of the hand"
TARGET_TOOL_AXIS_LABEL = "target of the tool axis"
# Drawn over everything else: three.js draws transparent objects after the opaque ones, and these neither test nor write
# depth, so the frames stay in sight inside the gripper's meshes.
_ON_TOP = {"transparent": True, "depthTest": False, "depthWrite": False}


@dataclass(frozen=True)
class HandFrames:
    """The hand's pose and its target pose, one row per sample of the animated trajectory.

    Attributes:
        positions_m: the hand frame's origin [m, world], (N, 3).
        rotations: the hand frame's rotation (its axes in world axes, as columns), (N, 3, 3).
        target_positions_m: the target position [m, world], (N, 3).
        target_rotations: the target rotation R_d, (N, 3, 3).
        tool_axis: the tool axis a in the hand frame (unit), (3,), drawn in both frames (as R a and R_d a);
            None draws the triads alone.
    """

    positions_m: Any
    rotations: Any
    target_positions_m: Any
    target_rotations: Any
    tool_axis: Any = None


def run_hand_frames(log: Mapping[str, Any], task: OrientationTask | None) -> HandFrames | None:
    """The hand frames of a run's ``log``, with the tool axis of an ``"axis"`` ``task``.

    None when the log lacks the hand's or the target's pose (a run without an orientation task).
    """
    names = ("ee", "ee_rotation", "ee_des", "ee_rotation_des")
    if any(name not in log for name in names) or log["ee"].shape[1:] != (3,) or log["ee_des"].shape[1:] != (3,):
        return None
    axis = task.tool_axis if task is not None and task.kind == "axis" else None
    return HandFrames(log["ee"], log["ee_rotation"], log["ee_des"], log["ee_rotation_des"], axis)


def check_hand_frames(frames: Any, rows: int) -> HandFrames | None:
    """``frames`` (None, or a :class:`HandFrames` of ``rows`` samples) with float arrays, checked."""
    if frames is None:
        return None
    if not isinstance(frames, HandFrames):
        raise InputError(f"hand_frames must be a HandFrames or None, got {type(frames).__name__}")
    axis = None
    if frames.tool_axis is not None:
        axis = _float_array("hand_frames.tool_axis", frames.tool_axis)
        norm = float(np.linalg.norm(axis)) if axis.shape == (3,) and np.all(np.isfinite(axis)) else 0.0
        if norm < 1e-9:
            raise InputError(f"hand_frames.tool_axis must be a finite nonzero (3,) vector, got {frames.tool_axis!r}")
        axis = axis / norm
    return HandFrames(
        check_points("hand_frames.positions_m", frames.positions_m, rows),
        _rotations("hand_frames.rotations", frames.rotations, rows),
        check_points("hand_frames.target_positions_m", frames.target_positions_m, rows),
        _rotations("hand_frames.target_rotations", frames.target_rotations, rows),
        axis,
    )


def _float_array(name: str, value: Any) -> FloatArray:
    try:
        return np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise InputError(f"{name} must be an array of numbers") from None


def _rotations(name: str, value: Any, rows: int) -> FloatArray:
    """(rows, 3, 3) rotation matrices (:func:`mobman.core.orientation.is_rotation`: finite, orthonormal, det +1)."""
    r = _float_array(name, value)
    if r.shape != (rows, 3, 3):
        raise InputError(f"{name} must have shape ({rows}, 3, 3) (one rotation per sample), got {r.shape}")
    bad = ~is_rotation(r)
    if np.any(bad):
        i = int(np.argmax(bad))
        raise InputError(f"{name}[{i}] must be a rotation matrix (orthonormal, determinant +1), got {r[i].tolist()}")
    return r


def add_hand_frames(scene: Scene, frames: HandFrames, times: FloatArray, indices: IntArray) -> None:
    """Add the hand's and the target's animated frames (checked ``frames``) at the samples ``indices`` of ``times``."""
    key_times = times[indices] - times[0]
    axis = None if frames.tool_axis is None else np.asarray(frames.tool_axis, dtype=float)
    poses = (
        (HAND_FRAME_NODE, frames.positions_m, frames.rotations, False),
        (TARGET_FRAME_NODE, frames.target_positions_m, frames.target_rotations, True),
    )
    for node, positions, rotations, target in poses:
        path = f"{FRAMES_NODE}/{node}"
        keys, quats = positions[indices], _quaternions(rotations[indices])
        scene.tracks[path] = (key_times, keys, quats)
        scene.transforms.append((path, pose_matrix(keys[0], quats[0])))
        scene.objects.append((f"{path}/{TRIAD_NODE}", _triad(dashed=target)))
        if axis is not None:
            scene.objects.append((f"{path}/{TOOL_AXIS_NODE}", _tool_axis_rod(target)))
            scene.transforms.append((f"{path}/{TOOL_AXIS_NODE}", tool_axis_placement(axis)))
    red, green, blue = AXIS_COLOURS
    scene.legend.append(LegendEntry(HAND_FRAME_LABEL, red, more_colours=(green, blue)))
    scene.legend.append(LegendEntry(TARGET_FRAME_LABEL, red, more_colours=(green, blue), style="dashed"))
    if axis is not None:
        scene.legend.append(LegendEntry(TOOL_AXIS_LABEL, TOOL_AXIS_COLOUR, style="rod"))
        scene.legend.append(LegendEntry(TARGET_TOOL_AXIS_LABEL, TARGET_TOOL_AXIS_COLOUR, style="rod"))


def _quaternions(rotations: FloatArray) -> FloatArray:
    """Unit quaternions (K, 4) (x, y, z, w: three.js order) of ``rotations`` (K, 3, 3), with no sign flips."""
    quats = np.array([pin.Quaternion(r).normalized().coeffs() for r in rotations])
    for k in range(1, len(quats)):
        if float(np.dot(quats[k], quats[k - 1])) < 0.0:
            quats[k] = -quats[k]
    return quats


def _triad(dashed: bool) -> Any:
    """Line segments along the x, y and z axes, :data:`TRIAD_LENGTH_M` long, in :data:`AXIS_COLOURS`.

    A dashed triad has :data:`TARGET_DASHES` dashes per axis, the gaps as long as the dashes.
    """
    pieces = 2 * TARGET_DASHES - 1 if dashed else 1
    starts = np.arange(0, pieces, 2) / pieces
    points, colours = [], []
    for axis, colour in enumerate(AXIS_COLOURS):
        rgb = [((colour >> shift) & 0xFF) / 255.0 for shift in (16, 8, 0)]
        for s in starts:
            for f in (s, s + 1.0 / pieces):
                point = np.zeros(3)
                point[axis] = TRIAD_LENGTH_M * f
                points.append(point)
                colours.append(rgb)
    # two points per segment
    geometry = mg.PointsGeometry(np.array(points, dtype=np.float32).T, color=np.array(colours, dtype=np.float32).T)
    return mg.LineSegments(geometry, mg.LineBasicMaterial(vertexColors=True, **_ON_TOP))


def _tool_axis_rod(target: bool) -> Any:
    """The tool axis's rod (a cylinder along MeshCat's y axis, centred): solid, or fainter for the target."""
    colour, opacity = (TARGET_TOOL_AXIS_COLOUR, TARGET_TOOL_AXIS_OPACITY) if target else (TOOL_AXIS_COLOUR, 1.0)
    material = mg.MeshLambertMaterial(color=colour, opacity=opacity, **_ON_TOP)
    return mg.Mesh(mg.Cylinder(TOOL_AXIS_LENGTH_M, TOOL_AXIS_RADIUS_M), material)


def tool_axis_placement(axis: FloatArray) -> FloatArray:
    """The rod's transform in its frame: MeshCat's cylinder axis (y) onto the unit ``axis``, from the frame's origin."""
    u1, u2 = tangent_basis(axis)  # (u1, axis, -u2) is right-handed
    matrix = np.eye(4)
    matrix[:3, :3] = np.column_stack([u1, axis, -u2])
    matrix[:3, 3] = 0.5 * TOOL_AXIS_LENGTH_M * axis
    return matrix
