"""The description of an animation's scene: the MeshCat objects, their fixed transforms, the
animated joint tracks and the camera, before anything is sent to MeshCat.

How the scene is organised (paths under MeshCat's ``/meshcat`` root)::

    robot/<joint>                     animated: the joint frame's world pose
    robot/<joint>/<link>              fixed: the link frame in the joint frame
    robot/<joint>/<link>/<geometry>   fixed: the geometry in the link frame
    robot/root_joint/platform_outline the footprint rectangle (moves with the platform)
    paths/desired_path                the desired end-effector path
    paths/traces/<name>               one line per trace
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import meshcat.geometry as mg
import numpy as np
import pinocchio as pin

from mobman._types import FloatArray, IntArray
from mobman.core.model import MobileManipulator
from mobman.errors import ModelError
from mobman.viz.checks import node_name
from mobman.viz.geometry import platform_footprint_m
from mobman.viz.meshes import meshcat_object, rgb_int
from mobman.viz.tracks import joint_poses, pose_matrix

#: Colour (0xRRGGBB) of the desired end-effector path.
DESIRED_PATH_COLOUR = 0x32CD32
#: Colours (0xRRGGBB) given to the traces, in the order of the ``traces`` dict (no blues: the
#: viewer's background is a blue gradient).
TRACE_COLOURS = (0xFF7F0E, 0xFF3030, 0xFFFFFF, 0xE377C2, 0x17BECF, 0xBCBD22, 0x9467BD, 0x8C564B, 0x7F7F7F)
#: Colour (0xRRGGBB) of the platform footprint outline.
OUTLINE_COLOUR = 0xFFD700
#: Lines (desired path, traces) keep at most about this many points (evenly strided, last point kept).
MAX_LINE_POINTS = 2000

ROBOT_NODE = "robot"
PATHS_NODE = "paths"
DESIRED_PATH_NODE = "desired_path"
TRACES_NODE = "traces"
OUTLINE_NODE = "platform_outline"

_OUTLINE_HEIGHT_M = 0.005  # [m] above the ground, so the outline is not hidden in the grid


@dataclass
class Scene:
    """Everything sent to MeshCat. Paths are relative to ``/meshcat``."""

    objects: list[tuple[str, Any]] = field(default_factory=list)
    transforms: list[tuple[str, FloatArray]] = field(default_factory=list)
    # animated path -> (key times [s of simulated time from the first sample], positions (K,3), quaternions (K,4) xyzw)
    tracks: dict[str, tuple[FloatArray, FloatArray, FloatArray]] = field(default_factory=dict)
    speed: float = 1.0
    duration_s: float = 0.0
    frame_count: int = 0
    camera_target: FloatArray = field(default_factory=lambda: np.zeros(3))
    camera_position: FloatArray = field(default_factory=lambda: np.array([3.0, -3.0, 2.0]))


def trace_colours(count: int) -> list[int]:
    """``count`` distinct colours (0xRRGGBB) for traces: :data:`TRACE_COLOURS`, then evenly spaced hues."""
    if count <= len(TRACE_COLOURS):
        return list(TRACE_COLOURS[:count])
    colours = []
    for k in range(count):
        h = (k / count) * 6.0
        x = 1.0 - abs(h % 2.0 - 1.0)
        r, g, b = [(1, x, 0), (x, 1, 0), (0, 1, x), (0, x, 1), (x, 0, 1), (1, 0, x)][int(h) % 6]
        colours.append(rgb_int(0.15 + 0.7 * r, 0.15 + 0.7 * g, 0.15 + 0.7 * b))
    return colours


def build_scene(
    robot: MobileManipulator,
    geom_model: Any,
    times: FloatArray,
    q: FloatArray,
    indices: IntArray,
    speed: float,
    desired: FloatArray | None,
    traces: dict[str, FloatArray],
    platform_outline: bool,
) -> Scene:
    """The scene of ``robot`` (its visual geometry ``geom_model``) moving through the samples ``indices``
    of ``q``, with the optional desired path, traces and platform outline."""
    scene = Scene(speed=speed, duration_s=float(times[indices[-1]] - times[0]), frame_count=len(indices))
    joint_names = [node_name(n) for n in robot.model.names]
    animated = _add_robot(scene, robot, geom_model, joint_names)
    footprint = platform_footprint_m(robot, geom_model)
    if platform_outline:
        _add_outline(scene, footprint, joint_names[1])
    drawn = _add_lines(scene, desired, traces)
    positions = _add_tracks(scene, robot.model, times, q, indices, animated, joint_names)
    scene.camera_target, scene.camera_position = _camera(positions.reshape(-1, 3), drawn, footprint)
    return scene


def _add_robot(scene: Scene, robot: MobileManipulator, geom_model: Any, joint_names: list[str]) -> list[int]:
    """Add every drawable geometry (under its joint and link nodes); returns the ids of the joints to
    animate, in increasing order."""
    model = robot.model
    link_names: dict[tuple[int, int], str] = {}
    animated = {1}  # the root joint always moves (and carries the outline)
    for go in geom_model.geometryObjects:
        jid = int(go.parentJoint)
        if not 0 <= jid < model.njoints:
            raise ModelError(f"visual geometry '{go.name}' hangs on joint {jid}, which {robot.name}'s model lacks")
        converted = meshcat_object(go)
        if converted is None:
            continue
        obj, intrinsic = converted
        frame = model.frames[go.parentFrame] if 0 <= go.parentFrame < len(model.frames) else None
        if frame is not None and frame.parentJoint == jid:
            link, joint_to_link = node_name(frame.name), frame.placement
        else:  # no matching body frame: the geometry hangs directly on its joint
            link, joint_to_link = "geometry", pin.SE3.Identity()
        base = f"{ROBOT_NODE}/{joint_names[jid]}"
        if (jid, go.parentFrame) not in link_names:
            link_names[(jid, go.parentFrame)] = link
            scene.transforms.append((f"{base}/{link}", _homogeneous(joint_to_link)))
        node = f"{base}/{link}/{node_name(go.name)}"
        scene.objects.append((node, obj))
        scene.transforms.append((node, _homogeneous(joint_to_link.inverse() * go.placement) @ intrinsic))
        if jid != 0:
            animated.add(jid)
    return sorted(animated)


def _add_outline(scene: Scene, footprint: tuple[float, float, float, float], root_name: str) -> None:
    """The footprint rectangle, slightly above the ground, on the root joint's node."""
    x0, x1, y0, y1 = footprint
    rect = np.array(
        [
            [x0, y0, _OUTLINE_HEIGHT_M],
            [x1, y0, _OUTLINE_HEIGHT_M],
            [x1, y1, _OUTLINE_HEIGHT_M],
            [x0, y1, _OUTLINE_HEIGHT_M],
        ]
    )
    scene.objects.append((f"{ROBOT_NODE}/{root_name}/{OUTLINE_NODE}", _line(rect, OUTLINE_COLOUR, loop=True)))


def _add_lines(scene: Scene, desired: FloatArray | None, traces: dict[str, FloatArray]) -> list[FloatArray]:
    """The desired path and the traces, each a line; returns the points drawn."""
    drawn: list[FloatArray] = []
    if desired is not None:
        pts = _line_points(desired)
        drawn.append(pts)
        scene.objects.append((f"{PATHS_NODE}/{DESIRED_PATH_NODE}", _line(pts, DESIRED_PATH_COLOUR)))
    for (name, points), colour in zip(traces.items(), trace_colours(len(traces)), strict=True):
        pts = _line_points(points)
        drawn.append(pts)
        scene.objects.append((f"{PATHS_NODE}/{TRACES_NODE}/{name}", _line(pts, colour)))
    return drawn


def _add_tracks(
    scene: Scene,
    model: Any,
    times: FloatArray,
    q: FloatArray,
    indices: IntArray,
    joints: list[int],
    joint_names: list[str],
) -> FloatArray:
    """One track per joint of ``joints``, and its first pose as the node's transform; returns the joint
    positions (J, K, 3) [m]."""
    positions, quats = joint_poses(model, q, indices, joints)
    key_times = times[indices] - times[0]
    for n, jid in enumerate(joints):
        path = f"{ROBOT_NODE}/{joint_names[jid]}"
        scene.tracks[path] = (key_times, positions[n], quats[n])
        scene.transforms.append((path, pose_matrix(positions[n, 0], quats[n, 0])))
    return positions


def _line_points(points: FloatArray) -> FloatArray:
    """At most about :data:`MAX_LINE_POINTS` of ``points`` (evenly strided, first and last kept)."""
    stride = max(1, math.ceil(len(points) / MAX_LINE_POINTS))
    idx = np.arange(0, len(points), stride)
    if idx[-1] != len(points) - 1:
        idx = np.append(idx, len(points) - 1)
    return points[idx]


def _line(points: FloatArray, colour: int, loop: bool = False) -> Any:
    geometry = mg.PointsGeometry(np.ascontiguousarray(points.T, dtype=np.float32))
    cls = mg.LineLoop if loop else mg.Line
    return cls(geometry, mg.LineBasicMaterial(color=colour))


def _homogeneous(placement: Any) -> FloatArray:
    return np.asarray(placement.homogeneous, dtype=float)


def _camera(
    joint_points: FloatArray, lines: list[FloatArray], footprint: tuple[float, float, float, float]
) -> tuple[FloatArray, FloatArray]:
    """Camera target and position [m, world] that frame the whole motion, seen from behind-right, above."""
    pts = np.vstack([joint_points, *lines]) if lines else joint_points
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    reach = 0.5 * math.hypot(footprint[1] - footprint[0], footprint[3] - footprint[2])
    extent = max(float(hi[0] - lo[0]), float(hi[1] - lo[1]), float(hi[2] - lo[2])) + 2.0 * reach
    target = np.array([0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1]), 0.5 * (max(lo[2], 0.0) + max(hi[2], 0.0))])
    direction = np.array([-0.45, -1.0, 0.75])
    distance = max(0.8 * extent, 2.0)
    return target, target + distance * direction / np.linalg.norm(direction)
