"""MeshCat animations of a mobile manipulator's motion, exported as self-contained HTML.

The page shows the robot's visual geometry (URDF primitives and STL, Collada or
OBJ meshes, in their URDF colours), MeshCat's ground grid, and optionally the
end effector's desired path, any number of logged point traces and the
platform's footprint outline. It is one file: the MeshCat viewer's JavaScript
and every mesh are embedded, nothing is fetched when it is opened.

How the scene is organised (paths under MeshCat's ``/meshcat`` root)::

    robot/<joint>                     animated: the joint frame's world pose
    robot/<joint>/<link>              fixed: the link frame in the joint frame
    robot/<joint>/<link>/<geometry>   fixed: the geometry in the link frame
    robot/root_joint/platform_outline the footprint rectangle (moves with the platform)
    paths/desired_path                the desired end-effector path
    paths/traces/<name>               one line per trace

Every geometry is sent once; the animation carries one position and one
orientation track per moving joint (Pinocchio's ``data.oMi`` after
``forwardKinematics``), so a node's world pose is exactly Pinocchio's
``oMg`` of its geometry (``updateGeometryPlacements``) composed with MeshCat's
shape convention (cylinders along y, not z).

The HTML comes from MeshCat's own machinery: a temporary MeshCat server is
started, the scene and a :class:`meshcat.animation.Animation` are sent to it,
:meth:`meshcat.Visualizer.static_html` returns the page, and the server
process is killed again, also when anything fails.

Missing mesh files are an error (:class:`mobman.errors.ModelError` naming the
file), never silently replaced.
"""

from __future__ import annotations

import base64
import contextlib
import html
import io
import math
import os
import uuid
import warnings
import xml.etree.ElementTree as ET
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import coal
import meshcat
import meshcat.geometry as mg
import numpy as np
import pinocchio as pin
import umsgpack
import zmq
from meshcat.animation import Animation, AnimationClip, AnimationTrack

from mobman._types import FloatArray, IntArray
from mobman.core.model import MobileManipulator
from mobman.errors import InputError, MobmanError, ModelError

__all__ = [
    "DEFAULT_FPS",
    "DESIRED_PATH_COLOUR",
    "MAX_LINE_POINTS",
    "OUTLINE_COLOUR",
    "TRACE_COLOURS",
    "animation_html",
    "export_html",
    "frame_indices",
    "notebook_display",
    "trace_colours",
]

#: Animation frames per second of simulated time.
DEFAULT_FPS = 30.0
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
_SERVER_TIMEOUT_MS = 120_000  # [ms] longest wait for one answer of the MeshCat server
_UNIT_PAIR_TOLERANCE = 1e-3  # [1] accepted |norm - 1| of a (cos, sin) pair in q before renormalising
# MeshCat (three.js) cylinders and cones have their axis along y; URDF/coal ones along z.
_Y_AXIS_TO_Z = np.array([[1.0, 0.0, 0.0, 0.0], [0.0, 0.0, -1.0, 0.0], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0]])
_MESH_FORMATS = {".stl": "stl", ".dae": "dae", ".obj": "obj"}
_IMAGE_MIME = {
    ".png": "image/png",
    ".jpg": "image/jpeg",
    ".jpeg": "image/jpeg",
    ".bmp": "image/bmp",
    ".gif": "image/gif",
    ".tga": "image/x-tga",
}


# --------------------------------------------------------------------------- public API
def export_html(
    robot: MobileManipulator,
    times_s: Any,
    q_trajectory: Any,
    path: str | os.PathLike[str],
    *,
    fps: float = DEFAULT_FPS,
    desired_path: Any = None,
    traces: Mapping[str, Any] | None = None,
    platform_outline: bool = True,
    speed: float = 1.0,
) -> Path:
    """Write the animation of ``q_trajectory`` to a self-contained HTML file.

    Args:
        robot: the mobile manipulator whose visual geometry is drawn.
        times_s: (N,) strictly increasing sample times [s], N >= 2 (e.g. a 1 kHz log).
        q_trajectory: (N, robot.nq) Pinocchio configurations, one per sample.
        path: the HTML file to write (its directory must exist; an existing file is replaced).
        fps: animation frames per second of simulated time [1/s]; the samples
            nearest to ``t0 + k / fps`` are shown, and always the last one.
        desired_path: optional (M, 3) world points [m], drawn as one line.
        traces: optional name -> (N, 3) world points [m] aligned with ``times_s``,
            one line each, each in its own colour (see :func:`trace_colours`).
        platform_outline: draw the platform footprint as a rectangle that moves
            with the platform.
        speed: playback speed [1]: 1 is real time, 2 twice as fast.

    Returns:
        The path of the written file.

    Raises:
        InputError: invalid trajectory, points, ``fps`` or ``speed``.
        ModelError: a mesh file of the robot cannot be read (the message names it).
        MobmanError: the file cannot be written (the message names it), or the
            MeshCat server failed.
    """
    out = Path(path).expanduser()
    _check_output_path(out)
    text = animation_html(
        robot,
        times_s,
        q_trajectory,
        fps=fps,
        desired_path=desired_path,
        traces=traces,
        platform_outline=platform_outline,
        speed=speed,
    )
    try:
        out.write_text(text, encoding="utf-8")
    except OSError as exc:
        raise MobmanError(f"cannot write the animation to {out}: {exc.strerror or exc}") from None
    return out


def animation_html(
    robot: MobileManipulator,
    times_s: Any,
    q_trajectory: Any,
    *,
    fps: float = DEFAULT_FPS,
    desired_path: Any = None,
    traces: Mapping[str, Any] | None = None,
    platform_outline: bool = True,
    speed: float = 1.0,
) -> str:
    """The self-contained HTML page of the animation, as text. Arguments as in :func:`export_html`."""
    times, q = _check_trajectory(robot, times_s, q_trajectory)
    fps_value = _positive("fps", fps)
    speed_value = _positive("speed", speed)
    desired = None if desired_path is None else _check_points("desired_path", desired_path, None)
    trace_points = _check_traces(traces, len(times))
    indices = frame_indices(times, fps_value)
    geom_model = robot.visual_model()
    scene = _build_scene(robot, geom_model, times, q, indices, speed_value, desired, trace_points, platform_outline)
    page = _render_static_html(scene)
    return _decorate(page, robot.name, scene)


def notebook_display(
    robot: MobileManipulator, times_s: Any, q_trajectory: Any, *, height_px: int = 480, **kwargs: Any
) -> Any:
    """An ``IPython.display.HTML`` showing the animation in an ``<iframe srcdoc=...>`` (no server needed).

    ``height_px`` is the frame's height [px]; the other keyword arguments are
    those of :func:`animation_html`.
    """
    from IPython.display import HTML  # meshcat depends on IPython

    if not isinstance(height_px, int) or isinstance(height_px, bool) or height_px <= 0:
        raise InputError(f"height_px must be a positive integer, got {height_px!r}")
    page = animation_html(robot, times_s, q_trajectory, **kwargs)
    srcdoc = html.escape(page, quote=True)
    return HTML(
        f'<div style="height: {height_px}px; width: 100%; overflow: hidden; resize: both">'
        f'<iframe srcdoc="{srcdoc}" style="width: 100%; height: 100%; border: none"></iframe></div>'
    )


def frame_indices(times_s: Any, fps: float = DEFAULT_FPS) -> IntArray:
    """Indices of the samples shown as animation frames.

    For k = 0, 1, ... the sample nearest to ``times_s[0] + k / fps`` [s] is
    taken (each sample at most once), and the last sample is always included,
    so the animation ends where the trajectory ends. A 10 s log at 1 kHz
    gives 301 frames at the default 30 fps.
    """
    times = _check_times(times_s)
    rate = _positive("fps", fps)
    count = int(math.floor(min((times[-1] - times[0]) * rate, 1e12) + 1e-9)) + 1
    if count > 4 * len(times):  # frames far denser than the samples: every sample is a frame
        return np.arange(len(times), dtype=np.int64)
    targets = times[0] + np.arange(count) / rate
    right = np.clip(np.searchsorted(times, targets), 1, len(times) - 1)
    left = right - 1
    nearest = np.where(targets - times[left] <= times[right] - targets, left, right)
    chosen = np.unique(nearest)
    if chosen[-1] != len(times) - 1:
        chosen = np.append(chosen, len(times) - 1)
    return chosen.astype(np.int64)


def trace_colours(count: int) -> list[int]:
    """``count`` distinct colours (0xRRGGBB) for traces: :data:`TRACE_COLOURS`, then evenly spaced hues."""
    if count <= len(TRACE_COLOURS):
        return list(TRACE_COLOURS[:count])
    colours = []
    for k in range(count):
        h = (k / count) * 6.0
        x = 1.0 - abs(h % 2.0 - 1.0)
        r, g, b = [(1, x, 0), (x, 1, 0), (0, 1, x), (0, x, 1), (x, 0, 1), (1, 0, x)][int(h) % 6]
        colours.append(_rgb_int(0.15 + 0.7 * r, 0.15 + 0.7 * g, 0.15 + 0.7 * b))
    return colours


# --------------------------------------------------------------------------- input checks
def _positive(name: str, value: Any) -> float:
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


def _check_times(times_s: Any) -> FloatArray:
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


def _check_trajectory(robot: MobileManipulator, times_s: Any, q_trajectory: Any) -> tuple[FloatArray, FloatArray]:
    times = _check_times(times_s)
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


def _check_points(name: str, value: Any, rows: int | None) -> FloatArray:
    pts = _float_array(name, value)
    if pts.ndim != 2 or pts.shape[1] != 3 or (rows is not None and pts.shape[0] != rows):
        want = f"({rows}, 3)" if rows is not None else "(M, 3)"
        raise InputError(f"{name} must have shape {want} (world points [m]), got {pts.shape}")
    if pts.shape[0] < 2:
        raise InputError(f"{name} needs at least two points to draw a line, got {pts.shape[0]}")
    _first_non_finite(name, pts)
    return pts


def _check_traces(traces: Mapping[str, Any] | None, rows: int) -> dict[str, FloatArray]:
    if traces is None:
        return {}
    if not isinstance(traces, Mapping):
        raise InputError(f"traces must be a dict name -> (N, 3) points, got {type(traces).__name__}")
    out: dict[str, FloatArray] = {}
    for name, value in traces.items():
        if not isinstance(name, str) or not name.strip():
            raise InputError(f"trace names must be non-empty strings, got {name!r}")
        node = _node_name(name)
        if node in out:
            raise InputError(f"two traces map to the same scene name {node!r}; rename one of them")
        out[node] = _check_points(f"traces[{name!r}]", value, rows)
    return out


def _check_output_path(out: Path) -> None:
    if out.is_dir():
        raise MobmanError(f"cannot write the animation to {out}: it is a directory")
    parent = out.parent
    if not parent.is_dir():
        raise MobmanError(f"cannot write the animation to {out}: directory {parent} does not exist")
    if not os.access(parent, os.W_OK):
        raise MobmanError(f"cannot write the animation to {out}: directory {parent} is not writable")


def _node_name(name: str) -> str:
    """A MeshCat path element: no '/', not empty."""
    return name.strip().replace("/", "_")


# --------------------------------------------------------------------------- scene description
@dataclass
class _Scene:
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


class _MeshFileGeometry(mg.Geometry):
    """A mesh file sent verbatim; the viewer parses it with three.js's STL, OBJ or Collada loader."""

    def __init__(self, mesh_format: str, data: Any) -> None:
        super().__init__()
        self.mesh_format = mesh_format
        self.data = data

    def lower(self, object_data: Any) -> dict[str, Any]:
        return {"uuid": self.uuid, "type": "_meshfile_geometry", "format": self.mesh_format, "data": self.data}


class _ColladaObject(mg.Object):
    """A Collada file shown with its own materials (and embedded textures)."""

    def __init__(self, text: str, resources: dict[str, str]) -> None:
        mg.SceneElement.__init__(self)
        self.text = text
        self.resources = resources

    def lower(self) -> dict[str, Any]:
        return {
            "metadata": {"version": 4.5, "type": "Object"},
            "geometries": [],
            "materials": [],
            "object": {
                "uuid": self.uuid,
                "type": "_meshfile_object",
                "format": "dae",
                "data": self.text,
                "resources": self.resources,
                "matrix": np.eye(4).flatten().tolist(),
            },
        }


def _rgb_int(r: float, g: float, b: float) -> int:
    def channel(c: float) -> int:
        return int(round(min(max(float(c), 0.0), 1.0) * 255.0))

    return (channel(r) << 16) | (channel(g) << 8) | channel(b)


def _material(geometry_object: Any) -> Any:
    rgba = np.asarray(geometry_object.meshColor, dtype=float)
    opacity = float(min(max(rgba[3], 0.0), 1.0))
    return mg.MeshPhongMaterial(color=_rgb_int(*rgba[:3]), opacity=opacity, transparent=opacity < 1.0)


def _read_mesh(path: str, binary: bool, what: str) -> Any:
    try:
        if binary:
            return Path(path).read_bytes()
        return Path(path).read_text(encoding="utf-8", errors="replace")
    except OSError as exc:
        raise ModelError(
            f"mesh file {path} of visual geometry '{what}' cannot be read: {exc.strerror or exc}"
        ) from None


def _collada_resources(path: str, text: str, what: str) -> dict[str, str]:
    """Texture images referenced by a Collada file, as data URIs keyed by the file's own reference."""
    try:
        root = ET.fromstring(text)
    except ET.ParseError as exc:
        raise ModelError(f"Collada mesh {path} of visual geometry '{what}' is not well-formed XML: {exc}") from None
    resources: dict[str, str] = {}
    for element in root.iter():
        if not element.tag.endswith("library_images"):
            continue
        for init in element.iter():
            if not init.tag.endswith("init_from") or not (init.text or "").strip():
                continue
            ref = (init.text or "").strip()
            image = Path(ref.removeprefix("file://"))
            if not image.is_absolute():
                image = Path(path).parent / image
            try:
                data = image.read_bytes()
            except OSError:
                warnings.warn(
                    f"texture {ref} of Collada mesh {path} (visual geometry '{what}') cannot be read; "
                    "the mesh is drawn without it",
                    stacklevel=4,
                )
                continue
            mime = _IMAGE_MIME.get(image.suffix.lower(), "application/octet-stream")
            resources[ref] = f"data:{mime};base64,{base64.b64encode(data).decode('ascii')}"
    return resources


def _capsule_mesh(radius: float, half_length: float, around: int = 32, cap: int = 8) -> tuple[FloatArray, IntArray]:
    """Vertices (V, 3) [m] and faces (F, 3) of a capsule along z: cylinder of half-length ``half_length`` plus caps."""
    profile = [(0.0, half_length + radius)]
    for i in range(1, cap + 1):
        a = 0.5 * math.pi * i / cap
        profile.append((radius * math.sin(a), half_length + radius * math.cos(a)))
    for i in range(cap):
        a = 0.5 * math.pi + 0.5 * math.pi * i / cap
        profile.append((radius * math.sin(a), -half_length + radius * math.cos(a)))
    profile.append((0.0, -half_length - radius))
    theta = 2.0 * math.pi * np.arange(around) / around
    rings = profile[1:-1]
    vertices = [np.array([0.0, 0.0, profile[0][1]])]
    for rho, z in rings:
        vertices.extend(np.column_stack([rho * np.cos(theta), rho * np.sin(theta), np.full(around, z)]))
    vertices.append(np.array([0.0, 0.0, profile[-1][1]]))
    top, bottom = 0, 1 + len(rings) * around

    def ring(k: int, j: int) -> int:
        return 1 + k * around + (j % around)

    faces = []
    for j in range(around):
        faces.append((top, ring(0, j), ring(0, j + 1)))
        faces.append((bottom, ring(len(rings) - 1, j + 1), ring(len(rings) - 1, j)))
        for k in range(len(rings) - 1):
            a, b, c, d = ring(k, j), ring(k, j + 1), ring(k + 1, j), ring(k + 1, j + 1)
            faces.extend([(a, c, d), (a, d, b)])
    return np.array(vertices, dtype=float), np.array(faces, dtype=np.int64)


def _bvh_mesh(shape: Any) -> tuple[FloatArray, IntArray]:
    vertices = np.asarray(shape.vertices(), dtype=float).reshape(-1, 3)
    faces = np.empty((shape.num_tris, 3), dtype=np.int64)
    for i in range(shape.num_tris):
        t = shape.tri_indices(i)
        faces[i] = (t[0], t[1], t[2])
    return vertices, faces


def _meshcat_object(geometry_object: Any) -> tuple[Any, FloatArray] | None:
    """(MeshCat object, intrinsic 4x4 transform in the geometry frame) for a Pinocchio geometry, or None."""
    shape = geometry_object.geometry
    name = geometry_object.name
    material = _material(geometry_object)
    eye = np.eye(4)
    if isinstance(shape, coal.Box):
        return mg.Mesh(mg.Box([float(2.0 * h) for h in shape.halfSide]), material), eye
    if isinstance(shape, coal.Sphere):
        return mg.Mesh(mg.Sphere(float(shape.radius)), material), eye
    if isinstance(shape, coal.Cylinder):
        return mg.Mesh(mg.Cylinder(float(2.0 * shape.halfLength), float(shape.radius)), material), _Y_AXIS_TO_Z
    if isinstance(shape, coal.Cone):
        cone = mg.Cylinder(float(2.0 * shape.halfLength), radiusTop=0.0, radiusBottom=float(shape.radius))
        return mg.Mesh(cone, material), _Y_AXIS_TO_Z
    if isinstance(shape, coal.Capsule):
        vertices, faces = _capsule_mesh(float(shape.radius), float(shape.halfLength))
        return mg.Mesh(mg.TriangularMeshGeometry(vertices, faces), material), eye
    if isinstance(shape, coal.Ellipsoid):
        return mg.Mesh(mg.Sphere(1.0), material), np.diag([*np.asarray(shape.radii, dtype=float), 1.0])
    mesh_path = str(geometry_object.meshPath or "")
    mesh_format = _MESH_FORMATS.get(Path(mesh_path).suffix.lower()) if mesh_path else None
    if mesh_format is not None:
        if not Path(mesh_path).is_file():
            raise ModelError(f"mesh file {mesh_path} of visual geometry '{name}' does not exist")
        scale = np.diag([*np.asarray(geometry_object.meshScale, dtype=float), 1.0])
        if mesh_format == "stl":
            data = umsgpack.Ext(mg.threejs_type(np.dtype(np.uint8))[1], _read_mesh(mesh_path, True, name))
            return mg.Mesh(_MeshFileGeometry("stl", data), material), scale
        text = _read_mesh(mesh_path, False, name)
        if mesh_format == "dae" and not geometry_object.overrideMaterial:
            return _ColladaObject(text, _collada_resources(mesh_path, text, name)), scale
        return mg.Mesh(_MeshFileGeometry(mesh_format, text), material), scale
    if isinstance(shape, coal.BVHModelBase) and shape.num_tris > 0:
        # other formats (e.g. PLY) as loaded by Pinocchio: mesh scale already applied to the vertices
        vertices, faces = _bvh_mesh(shape)
        return mg.Mesh(mg.TriangularMeshGeometry(vertices, faces), material), eye
    warnings.warn(
        f"visual geometry '{name}' ({type(shape).__name__}) cannot be drawn by MeshCat and is left out "
        "of the animation",
        stacklevel=3,
    )
    return None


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


def _build_scene(
    robot: MobileManipulator,
    geom_model: Any,
    times: FloatArray,
    q: FloatArray,
    indices: IntArray,
    speed: float,
    desired: FloatArray | None,
    traces: dict[str, FloatArray],
    platform_outline: bool,
) -> _Scene:
    model = robot.model
    scene = _Scene(speed=speed, duration_s=float(times[indices[-1]] - times[0]), frame_count=len(indices))
    joint_names = [_node_name(n) for n in model.names]
    link_names: dict[tuple[int, int], str] = {}

    animated = {1}  # the root joint always moves (and carries the outline)
    for go in geom_model.geometryObjects:
        jid = int(go.parentJoint)
        if not 0 <= jid < model.njoints:
            raise ModelError(f"visual geometry '{go.name}' hangs on joint {jid}, which {robot.name}'s model lacks")
        converted = _meshcat_object(go)
        if converted is None:
            continue
        obj, intrinsic = converted
        frame = model.frames[go.parentFrame] if 0 <= go.parentFrame < len(model.frames) else None
        if frame is not None and frame.parentJoint == jid:
            link, joint_to_link = _node_name(frame.name), frame.placement
        else:  # no matching body frame: the geometry hangs directly on its joint
            link, joint_to_link = "geometry", pin.SE3.Identity()
        base = f"{ROBOT_NODE}/{joint_names[jid]}"
        if (jid, go.parentFrame) not in link_names:
            link_names[(jid, go.parentFrame)] = link
            scene.transforms.append((f"{base}/{link}", _homogeneous(joint_to_link)))
        node = f"{base}/{link}/{_node_name(go.name)}"
        scene.objects.append((node, obj))
        scene.transforms.append((node, _homogeneous(joint_to_link.inverse() * go.placement) @ intrinsic))
        if jid != 0:
            animated.add(jid)

    if platform_outline:
        x0, x1, y0, y1 = robot.platform_footprint_m(geom_model)
        rect = np.array(
            [
                [x0, y0, _OUTLINE_HEIGHT_M],
                [x1, y0, _OUTLINE_HEIGHT_M],
                [x1, y1, _OUTLINE_HEIGHT_M],
                [x0, y1, _OUTLINE_HEIGHT_M],
            ]
        )
        scene.objects.append((f"{ROBOT_NODE}/{joint_names[1]}/{OUTLINE_NODE}", _line(rect, OUTLINE_COLOUR, loop=True)))

    drawn: list[FloatArray] = []
    if desired is not None:
        pts = _line_points(desired)
        drawn.append(pts)
        scene.objects.append((f"{PATHS_NODE}/{DESIRED_PATH_NODE}", _line(pts, DESIRED_PATH_COLOUR)))
    for (name, points), colour in zip(traces.items(), trace_colours(len(traces)), strict=True):
        pts = _line_points(points)
        drawn.append(pts)
        scene.objects.append((f"{PATHS_NODE}/{TRACES_NODE}/{name}", _line(pts, colour)))

    # joint world poses at the shown samples
    data = model.createData()
    joints = sorted(animated)
    positions = np.empty((len(joints), len(indices), 3))
    quats = np.empty((len(joints), len(indices), 4))
    for k, i in enumerate(indices):
        pin.forwardKinematics(model, data, q[i])
        for n, jid in enumerate(joints):
            placement = data.oMi[jid]
            positions[n, k] = placement.translation
            quat = pin.Quaternion(placement.rotation).coeffs()  # (x, y, z, w), three.js order
            if k > 0 and float(np.dot(quat, quats[n, k - 1])) < 0.0:
                quat = -quat  # keep consecutive keys on the same hemisphere
            quats[n, k] = quat
    key_times = times[indices] - times[0]
    for n, jid in enumerate(joints):
        path = f"{ROBOT_NODE}/{joint_names[jid]}"
        scene.tracks[path] = (key_times, positions[n], quats[n])
        first = np.eye(4)
        first[:3, :3] = pin.Quaternion(quats[n, 0, 3], *quats[n, 0, :3]).toRotationMatrix()
        first[:3, 3] = positions[n, 0]
        scene.transforms.append((path, first))

    scene.camera_target, scene.camera_position = _camera(
        positions.reshape(-1, 3), drawn, robot.platform_footprint_m(geom_model)
    )
    return scene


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


# --------------------------------------------------------------------------- MeshCat server
def _stop_server(vis: Any) -> None:
    """Close the client socket and kill and reap the server process of ``vis``."""
    window = getattr(vis, "window", None)
    socket = getattr(window, "zmq_socket", None)
    if socket is not None:
        with contextlib.suppress(zmq.ZMQError):
            socket.close(linger=0)
    proc = getattr(window, "server_proc", None)
    if proc is None:
        return
    with contextlib.suppress(ProcessLookupError):
        if proc.poll() is None:
            proc.kill()
    proc.wait(timeout=30)
    for stream in (proc.stdout, proc.stderr):
        if stream is not None:
            stream.close()


@contextlib.contextmanager
def _meshcat_server() -> Iterator[Any]:
    """A ``meshcat.Visualizer`` on a server subprocess that is always killed on exit."""
    try:
        with contextlib.redirect_stdout(io.StringIO()):  # Visualizer() prints its URL
            vis = meshcat.Visualizer()
    except (RuntimeError, OSError, zmq.ZMQError) as exc:
        raise MobmanError(f"cannot start the MeshCat server: {exc}") from exc
    try:
        vis.window.zmq_socket.setsockopt(zmq.RCVTIMEO, _SERVER_TIMEOUT_MS)
        vis.window.zmq_socket.setsockopt(zmq.SNDTIMEO, _SERVER_TIMEOUT_MS)
        yield vis
    finally:
        _stop_server(vis)


def _name_elements(path: str, obj: Any) -> None:
    """Give an object, its geometry and its material ids derived from the scene path (MeshCat draws
    them from the clock), so the same run exports byte-identical pages."""
    for part, element in (
        ("object", obj),
        ("geometry", getattr(obj, "geometry", None)),
        ("material", getattr(obj, "material", None)),
    ):
        if element is not None:
            element.uuid = str(uuid.uuid5(uuid.NAMESPACE_URL, f"mobman:{path}:{part}"))


def _send_scene(vis: Any, scene: _Scene) -> None:
    for path, obj in scene.objects:
        _name_elements(path, obj)
        vis[path].set_object(obj)
    for path, matrix in scene.transforms:
        vis[path].set_transform(matrix)
    animation = Animation(default_framerate=scene.speed)
    for path, (key_times, positions, quats) in scene.tracks.items():
        frames = key_times.tolist()
        clip = AnimationClip(fps=scene.speed)  # key times are simulated seconds: played at ``speed``
        clip.tracks["position"] = AnimationTrack("position", "vector3", list(frames), positions.tolist())
        clip.tracks["quaternion"] = AnimationTrack("quaternion", "quaternion", list(frames), quats.tolist())
        animation.clips[vis[path].path] = clip
    vis.set_animation(animation, play=True, repetitions=1)  # plays once when the page opens


def _render_static_html(scene: _Scene) -> str:
    with _meshcat_server() as vis:
        try:
            _send_scene(vis, scene)
            page: str = vis.static_html()
        except zmq.ZMQError as exc:
            raise MobmanError(f"the MeshCat server did not answer: {exc}") from exc
    return page


def _three(p: FloatArray) -> str:
    """A world point (z up) in the viewer's three.js coordinates (y up), as JavaScript arguments."""
    return f"{p[0]:.6g}, {p[2]:.6g}, {-p[1]:.6g}"


def _decorate(page: str, robot_name: str, scene: _Scene) -> str:
    """Title, camera framing the motion, and a caption saying how to play."""
    title = html.escape(f"{robot_name}: mobman animation")
    page = page.replace("<title>MeshCat</title>", f"<title>{title}</title>", 1)
    distance = float(np.linalg.norm(scene.camera_position - scene.camera_target))
    caption = html.escape(
        f"{robot_name}: {scene.duration_s:.3g} s, {scene.frame_count} frames, "
        f"played once at {scene.speed:g}x real time on opening; replay or scrub: Open Controls > Animations > default."
    )
    extra = f"""
<script>
viewer.controls.target.set({_three(scene.camera_target)});
viewer.camera.position.set({_three(scene.camera_position)});
viewer.camera.far = {max(100.0, 4.0 * distance):.6g};
viewer.controls.update();
viewer.set_dirty();
</script>
<div id="mobman-caption" style="position: absolute; left: 8px; bottom: 8px; padding: 3px 6px;
 font: 12px sans-serif; color: #fff; background: rgba(0, 0, 0, 0.45); border-radius: 3px;">{caption}</div>
"""
    head, sep, tail = page.rpartition("</body>")
    if not sep:
        return page + extra
    return head + extra + sep + tail
