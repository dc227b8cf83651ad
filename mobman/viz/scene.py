"""The description of an animation's scene, before anything is sent to MeshCat.

The MeshCat objects, their fixed transforms, the animated joint tracks, the camera's track and the legend.

How the scene is organised (paths under MeshCat's ``/meshcat`` root)::

    robot/<joint>                     animated: the joint frame's world pose
    robot/<joint>/<link>              fixed: the link frame in the joint frame
    robot/<joint>/<link>/<geometry>   fixed: the geometry in the link frame
    robot/root_joint/platform_outline the footprint rectangle (moves with the platform)
    paths/desired_path                the desired end-effector path
    paths/traces/<name>               one line per trace
    obstacles/obstacle_<i>            fixed: obstacle i of the world, a grey cylinder or box of its height
    clock                             animated: its x is the simulated time shown [s]

    frames/hand_frame, target_frame   animated: the hand's pose and its target, with an orientation task
                                      (:mod:`mobman.viz.hand_frames`)

    camera_target                     animated: the point the camera looks at (the page's script aims
                                      the viewer's orbit controls at it)

The camera (MeshCat's ``/Cameras/default/rotated/<object>``) is animated too: it follows the
robot, from the side its arm is on, far enough away that the whole robot stays in view (see
:func:`camera_track`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any, Literal

import meshcat.geometry as mg
import numpy as np
import pinocchio as pin

from mobman._types import FloatArray, IntArray
from mobman.core.model import MobileManipulator
from mobman.description.obstacles import CylinderObstacle, Obstacle
from mobman.errors import ModelError
from mobman.viz.checks import node_name
from mobman.viz.geometry import geometry_boxes, platform_footprint_m
from mobman.viz.meshes import meshcat_object, rgb_int
from mobman.viz.tracks import frame_positions, joint_poses, pose_matrix, rotation_matrices

#: Colour (0xRRGGBB) of the desired end-effector path.
DESIRED_PATH_COLOUR = 0x32CD32
#: Colours (0xRRGGBB) given to the traces, in the order of the ``traces`` dict (no blues: the
#: viewer's background is a blue gradient).
TRACE_COLOURS = (0xFF7F0E, 0xFF3030, 0xFFFFFF, 0xE377C2, 0x17BECF, 0xBCBD22, 0x9467BD, 0x8C564B, 0x7F7F7F)
#: Colour (0xRRGGBB) of the platform footprint outline.
OUTLINE_COLOUR = 0xFFD700
#: Lines (desired path, traces) keep at most about this many points (evenly strided, last point kept).
MAX_LINE_POINTS = 2000

#: What the lines of the run traces mean, by trace name (other names are shown as they are).
TRACE_LABELS = {
    "pr": "Pr, the platform's reference point",
    "ee": "end effector",
    "pc": "Pc, the platform's mass centre",
    "end_effector": "end effector",
    "reference_point": "reference point",
}
#: Legend labels of the desired path and of the platform outline.
DESIRED_PATH_LABEL = "desired end-effector path"
OUTLINE_LABEL = "platform footprint (moves with the platform)"

#: Vertical field of view [deg] of MeshCat's default camera (a three.js PerspectiveCamera(75, ...)).
CAMERA_FOV_DEG = 75.0
#: Elevation [deg] of the camera above the horizontal plane through the point it looks at.
CAMERA_ELEVATION_DEG = 35.0
#: Angle [deg] from the direction platform -> end effector to the camera's azimuth, towards the arm's side.
CAMERA_ARM_SIDE_DEG = 50.0
#: Time constant [s of simulated time] of the smoothing of the camera's aim and azimuth (run forward and
#: backward, so the camera neither lags nor leads the robot).
CAMERA_SMOOTHING_S = 1.0
#: Camera distance over the shortest one that keeps the whole robot in view at every frame [1]: the rest of
#: the view shows the lines around it.
CAMERA_MARGIN = 1.6

ROBOT_NODE = "robot"
PATHS_NODE = "paths"
DESIRED_PATH_NODE = "desired_path"
TRACES_NODE = "traces"
OUTLINE_NODE = "platform_outline"
CLOCK_NODE = "clock"
OBSTACLES_NODE = "obstacles"
#: Colour (0xRRGGBB) of the obstacles, and their legend label.
OBSTACLE_COLOUR = 0x808080
OBSTACLE_LABEL = "obstacle"
CAMERA_TARGET_NODE = "camera_target"

#: MeshCat's cylinders stand along their y axis: this turns y onto z.
_CYLINDER_UP = np.array([[1.0, 0.0, 0.0, 0.0], [0.0, 0.0, -1.0, 0.0], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0]])
_OUTLINE_HEIGHT_M = 0.005  # [m] above the ground, so the outline is not hidden in the grid
_MAX_BOX_FRAMES = 200  # frames sampled for the extent of the robot
_SHORT_REACH_M = 0.01  # [m] end effector this close to the platform's axis: the camera uses the heading
_SIDE_DEAD_BAND_M = 1e-3  # [m] mean lateral offset of the end effector below which it counts as centred


@dataclass(frozen=True)
class LegendEntry:
    """One line of the legend: what a drawn line is, in the colour (0xRRGGBB) it is drawn in.

    ``more_colours`` are the colours of the drawing's further parts, in order (a triad's y and z axes after its x
    axis in ``colour``); ``style`` is how it is drawn: a thin ``"line"``, a ``"dashed"`` line or a thick ``"rod"``.
    """

    label: str
    colour: int
    loop: bool = False  # a closed outline rather than a path
    more_colours: tuple[int, ...] = ()
    style: Literal["line", "dashed", "rod"] = "line"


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
    # key times [s of simulated time from the first sample] of the tracks, the camera's and the clock's
    key_times: FloatArray = field(default_factory=lambda: np.zeros(1))
    # where the camera looks and where it is [m, world], one row per key time
    camera_targets: FloatArray = field(default_factory=lambda: np.zeros((1, 3)))
    camera_positions: FloatArray = field(default_factory=lambda: np.array([[3.0, -3.0, 2.0]]))
    legend: list[LegendEntry] = field(default_factory=list)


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
    obstacles: Sequence[Obstacle] = (),
) -> Scene:
    """The scene of ``robot`` (its visual geometry ``geom_model``) moving through the samples ``indices`` of ``q``.

    It has the optional desired path, traces, platform outline and obstacles.
    """
    scene = Scene(speed=speed, duration_s=float(times[indices[-1]] - times[0]), frame_count=len(indices))
    joint_names = [node_name(n) for n in robot.model.names]
    animated = _add_robot(scene, robot, geom_model, joint_names)
    footprint = platform_footprint_m(robot, geom_model)
    if platform_outline:
        _add_outline(scene, footprint, joint_names[1])
    _add_lines(scene, desired, traces)
    _add_obstacles(scene, obstacles)
    positions, quats = _add_tracks(scene, robot.model, times, q, indices, animated, joint_names)
    scene.key_times = times[indices] - times[0]
    sample, corners = _robot_corners(geometry_boxes(geom_model), animated, positions, quats)
    ee = frame_positions(robot.model, q, indices, robot.end_effector_frame_id)
    scene.camera_targets, scene.camera_positions = camera_track(
        scene.key_times, positions[0], quats[0], ee, sample, corners
    )
    return scene


def _add_robot(scene: Scene, robot: MobileManipulator, geom_model: Any, joint_names: list[str]) -> list[int]:
    """Add every drawable geometry (under its joint and link nodes).

    Returns the ids of the joints to animate, in increasing order.
    """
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
    scene.legend.append(LegendEntry(OUTLINE_LABEL, OUTLINE_COLOUR, loop=True))


def _add_obstacles(scene: Scene, obstacles: Sequence[Obstacle]) -> None:
    """Each obstacle as a grey solid standing on the floor, up to its height, with one legend entry."""
    for i, o in enumerate(obstacles):
        material = mg.MeshLambertMaterial(color=OBSTACLE_COLOUR, opacity=0.8, transparent=True)
        pose = np.eye(4)
        pose[:3, 3] = (*o.center_m, 0.5 * o.height_m)
        if isinstance(o, CylinderObstacle):
            obj = mg.Mesh(mg.Cylinder(o.height_m, o.radius_m), material)
            pose = pose @ _CYLINDER_UP
        else:
            obj = mg.Mesh(mg.Box([*o.size_m, o.height_m]), material)
            pose[:3, :3] = pin.rpy.rpyToMatrix(0.0, 0.0, o.yaw_rad)
        path = f"{OBSTACLES_NODE}/obstacle_{i}"
        scene.objects.append((path, obj))
        scene.transforms.append((path, pose))
    if obstacles:
        scene.legend.append(LegendEntry(OBSTACLE_LABEL, OBSTACLE_COLOUR))


def _add_lines(scene: Scene, desired: FloatArray | None, traces: dict[str, FloatArray]) -> None:
    """The desired path and the traces, each a line with its legend entry (the same colour value)."""
    lines = [] if desired is None else [(f"{PATHS_NODE}/{DESIRED_PATH_NODE}", desired, DESIRED_PATH_COLOUR)]
    lines += [
        (f"{PATHS_NODE}/{TRACES_NODE}/{name}", points, colour)
        for (name, points), colour in zip(traces.items(), trace_colours(len(traces)), strict=True)
    ]
    labels = [DESIRED_PATH_LABEL] if desired is not None else []
    labels += [f"{TRACE_LABELS.get(name, name)} (trace)" for name in traces]
    for (path, points, colour), label in zip(lines, labels, strict=True):
        scene.objects.append((path, _line(_line_points(points), colour)))
        scene.legend.append(LegendEntry(label, colour))


def _add_tracks(
    scene: Scene,
    model: Any,
    times: FloatArray,
    q: FloatArray,
    indices: IntArray,
    joints: list[int],
    joint_names: list[str],
) -> tuple[FloatArray, FloatArray]:
    """One track per joint of ``joints``, and its first pose as the node's transform.

    Returns the joint positions (J, K, 3) [m] and orientations (J, K, 4) (x, y, z, w).
    """
    positions, quats = joint_poses(model, q, indices, joints)
    key_times = times[indices] - times[0]
    for n, jid in enumerate(joints):
        path = f"{ROBOT_NODE}/{joint_names[jid]}"
        scene.tracks[path] = (key_times, positions[n], quats[n])
        scene.transforms.append((path, pose_matrix(positions[n, 0], quats[n, 0])))
    return positions, quats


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


def _robot_corners(
    boxes: list[tuple[int, FloatArray]], animated: list[int], positions: FloatArray, quats: FloatArray
) -> tuple[IntArray, FloatArray]:
    """Up to :data:`_MAX_BOX_FRAMES` frame indices (S,) and, at each, world corners (S, C, 3) [m].

    The corners are those of the geometries' bounding boxes (``boxes``, in their joint frames) and the joint origins,
    from the poses ``positions`` (J, K, 3) and ``quats`` (J, K, 4) of the joints ``animated``.
    """
    frames = positions.shape[1]
    sample = np.unique(np.linspace(0, frames - 1, min(frames, _MAX_BOX_FRAMES)).round().astype(np.int64))
    row = {jid: n for n, jid in enumerate(animated)}
    corners = [positions[:, sample].transpose(1, 0, 2)]
    for jid, box in boxes:
        if jid == 0:
            corners.append(np.broadcast_to(box, (len(sample), *box.shape)))
        elif jid in row:
            n = row[jid]
            rotations = rotation_matrices(quats[n, sample])
            corners.append(np.einsum("sij,cj->sci", rotations, box) + positions[n, sample, None, :])
    return sample, np.concatenate(corners, axis=1)


def camera_track(
    key_times: FloatArray,
    root_positions: FloatArray,
    root_quats: FloatArray,
    ee: FloatArray,
    sample: IntArray,
    corners: FloatArray,
) -> tuple[FloatArray, FloatArray]:
    """Where the camera looks (K, 3) and where it is (K, 3) [m, world] at the K ``key_times`` [s].

    It follows the robot: it looks at the midpoint of the platform origin (``root_positions`` (K, 3),
    ``root_quats`` (K, 4) x, y, z, w) and the end effector ``ee`` (K, 3), at the robot's mid-height,
    from :data:`CAMERA_ELEVATION_DEG` above the horizon. Its azimuth is the direction from the platform
    to the end effector, turned :data:`CAMERA_ARM_SIDE_DEG` towards the side the end effector is on:
    the arm is seen from its own side, not from behind the robot. Aim and azimuth are smoothed over
    :data:`CAMERA_SMOOTHING_S`. Its distance is :data:`CAMERA_MARGIN` times the shortest at which
    all of the robot's ``corners`` (S, C, 3) [m] at the frames ``sample`` (S,) stay in MeshCat's field
    of view (:data:`CAMERA_FOV_DEG`, for any window at least as wide as it is high), at every frame.
    """
    azimuth = _arm_side_azimuth(key_times, root_positions[:, :2], _yaw(root_quats), ee[:, :2])
    elevation = math.radians(CAMERA_ELEVATION_DEG)
    direction = np.column_stack(
        [
            math.cos(elevation) * np.cos(azimuth),
            math.cos(elevation) * np.sin(azimuth),
            np.full(len(azimuth), math.sin(elevation)),
        ]
    )
    middle = 0.5 * (root_positions[:, :2] + ee[:, :2])
    targets = np.column_stack(
        [
            _smooth(key_times, middle[:, 0], CAMERA_SMOOTHING_S),
            _smooth(key_times, middle[:, 1], CAMERA_SMOOTHING_S),
            np.full(len(key_times), 0.5 * (min(float(corners[..., 2].min()), 0.0) + float(corners[..., 2].max()))),
        ]
    )
    distance = CAMERA_MARGIN * _framing_distance(corners - targets[sample, None, :], direction[sample])
    return targets, targets + distance * direction


def _yaw(quats: FloatArray) -> FloatArray:
    """Heading [rad] about the world z axis of the orientations ``quats`` (K, 4) (x, y, z, w)."""
    x, y, z, w = quats.T
    return np.arctan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def _arm_side_azimuth(key_times: FloatArray, root_xy: FloatArray, yaw: FloatArray, ee_xy: FloatArray) -> FloatArray:
    """Camera azimuths [rad] (K,): platform -> end effector, turned towards the end effector's side, smoothed."""
    heading = np.column_stack([np.cos(yaw), np.sin(yaw)])
    reach = ee_xy - root_xy
    short = np.linalg.norm(reach, axis=1) < _SHORT_REACH_M
    reach[short] = heading[short]
    lateral = heading[:, 0] * reach[:, 1] - heading[:, 1] * reach[:, 0]  # > 0: left of the heading
    side = 1.0 if float(np.mean(lateral)) > _SIDE_DEAD_BAND_M else -1.0  # the right unless clearly on the left
    raw = np.unwrap(np.arctan2(reach[:, 1], reach[:, 0])) + side * math.radians(CAMERA_ARM_SIDE_DEG)
    return _smooth(key_times, raw, CAMERA_SMOOTHING_S)


def _smooth(times: FloatArray, values: FloatArray, tau_s: float) -> FloatArray:
    """``values`` at ``times`` [s] through a first-order low-pass filter of time constant ``tau_s`` [s], both ways.

    The filter runs forward and then backward (no phase lag), over the series extended 5 ``tau_s`` at each end along its
    end slopes (so a motion at constant rate passes unchanged, at the ends too).
    """
    step = max(float(np.median(np.diff(times))), tau_s / 50.0)
    pad = step * np.arange(math.ceil(5.0 * tau_s / step), 0, -1)  # [s] before the first sample, decreasing
    head, tail = times <= times[0] + tau_s, times >= times[-1] - tau_s
    head[:2], tail[-2:] = True, True
    slope_start = np.polyfit(times[head], values[head], 1)[0]
    slope_end = np.polyfit(times[tail], values[tail], 1)[0]
    t = np.concatenate([times[0] - pad, times, times[-1] + pad[::-1]])
    out = np.concatenate([values[0] - slope_start * pad, values, values[-1] + slope_end * pad[::-1]])
    gains = 1.0 - np.exp(-np.diff(t) / tau_s)
    for k in range(1, len(out)):
        out[k] = out[k - 1] + gains[k - 1] * (out[k] - out[k - 1])
    for k in range(len(out) - 2, -1, -1):
        out[k] = out[k + 1] + gains[k] * (out[k] - out[k + 1])
    return out[len(pad) : len(pad) + len(times)]


def _framing_distance(corners: FloatArray, directions: FloatArray) -> float:
    """The shortest distance [m] from the target at which every corner stays in the field of view.

    At each frame s, every corner (S, C, 3) [m, relative to that frame's target] must be inside the field of view seen
    from ``directions[s]`` (S, 3) (unit, target -> camera, not vertical), in a window at least as wide as it is high.
    """
    tan_half = math.tan(0.5 * math.radians(CAMERA_FOV_DEG))
    right = np.cross(-directions, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right, axis=1, keepdims=True)
    up = np.cross(right, -directions)
    along = np.einsum("scj,sj->sc", corners, directions)
    across = np.maximum(np.abs(np.einsum("scj,sj->sc", corners, right)), np.abs(np.einsum("scj,sj->sc", corners, up)))
    return max(float(np.max(along + across / tan_half)), 0.1)
