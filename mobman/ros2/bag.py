"""A run written as a ROS 2 bag: rosbag2 in MCAP with standard message types, for Foxglove and ``ros2 bag play``.

:func:`write_bag` turns a :class:`mobman.sim.results.SimulationResult` into one ``FILE.mcap``. Per logged sample
(its time the log's ``t`` plus ``start_ns``, both as the bag's log time and as every ``header.stamp``):

* ``/joint_states`` (sensor_msgs/msg/JointState): every joint of the model but the planar root, with its position
  [rad or m] from ``coords``, velocity [rad/s or m/s] from ``v`` and the applied effort [N m or N] from ``tau`` for
  the joints of ``nu`` (0.0 for the others). A wheel (continuous joint) has its unwrapped angle as logged.
* ``/odom`` (nav_msgs/msg/Odometry): the platform pose (x, y [m], heading as a yaw quaternion) in ``odom``, its
  twist (forward, lateral [m/s], yaw rate [rad/s]) in ``base_footprint``; covariances zero.
* ``/tf`` (tf2_msgs/msg/TFMessage): the transform ``odom`` -> ``base_footprint`` of the same pose.
* ``/mobman/ee_pose``, ``/mobman/ee_target`` (geometry_msgs/msg/PoseStamped): the end effector's position and its
  target [m] in ``odom`` (z = 0 for a planar task), with the hand's orientation and its target for a run that held
  it (:mod:`mobman.core.orientation`), else the identity.
* Velocity-interface runs only (the log has ``nu_cmd``): ``/cmd_vel`` (geometry_msgs/msg/TwistStamped, frame
  ``base_footprint``), the commanded wheel rates as the base twist (v of P0 [m/s], omega [rad/s]) that
  :func:`mobman.control.velocity.twist_from_wheels` gives; ``/arm_forward_velocity_controller/commands``
  (std_msgs/msg/Float64MultiArray) the commanded arm joint rates [rad/s or m/s] in ``robot.arm_joint_names`` order.

and once, at the last sample, ``/mobman/ee_path`` and ``/mobman/ee_target_path`` (nav_msgs/msg/Path): every
sample's end-effector and target pose. The run's world frame is published as ``odom``. :class:`BagTopics` renames
topics and frames.

Layout: a single MCAP file (profile ``ros2``, schemas ``ros2msg``, messages ``cdr``), the storage file of a rosbag2
(version 9, ROS 2 Jazzy) bag, written by ``rosbags.rosbag2.Writer`` and taken out of its bag folder. The file carries
the bag's metadata itself (the MCAP metadata record ``rosbag2``), as rosbag2's MCAP plugin writes it, so no
``metadata.yaml`` is needed. This is the layout every reader opens: ``rosbags`` (``rosbags.rosbag2.Reader`` and
``rosbags.highlevel.AnyReader``) reads the file as it reads a bag folder, ``mcap`` (``mcap.reader.make_reader``
with ``mcap_ros2.decoder.DecoderFactory``) and Foxglove decode it from its embedded message definitions, and
rosbag2's ``ros2 bag play`` takes a single MCAP file too (read back here with the two Python readers; no ROS install was
at hand); a rosbag2 folder, by contrast, is not a file ``mcap`` can open. Messages are
serialized by the ``rosbags`` typestore of ROS 2 Jazzy (its ``serialize_cdr``), which also writes their definitions
and type hashes. No QoS profiles are recorded (there was no publisher), so a player offers ROS 2's default QoS
(reliable, volatile, keep last 10).

Units are ROS's (REP 103): metres, radians, seconds, SI rates; stamps in nanoseconds since ``start_ns``'s epoch.
Needs the extra ``pip install 'mobman[ros2]'``.
"""

from __future__ import annotations

import importlib
import os
import re
import shutil
import tempfile
from collections.abc import Callable, Iterator
from dataclasses import dataclass, fields
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np

from mobman._types import FloatArray
from mobman.control.velocity import twist_from_wheels
from mobman.core.dynamics import ReducedDynamics
from mobman.core.model import MobileManipulator
from mobman.core.orientation import is_rotation
from mobman.errors import DependencyError, InputError, MobmanError
from mobman.ros2 import messages as m
from mobman.sim.results import SimulationResult

#: The suffix of the file :func:`write_bag` writes (by which readers and ``ros2 bag play`` know its storage).
SUFFIX = ".mcap"
#: The rosbag2 metadata version written: ROS 2 Jazzy's.
ROSBAG2_VERSION = 9
#: A header stamp's seconds are an int32: the latest time a bag can hold [ns].
_MAX_STAMP_NS = (2**31 - 1) * 1_000_000_000 + 999_999_999
_TOPIC = re.compile(r"^(/[A-Za-z_][A-Za-z0-9_]*)+$")
_FRAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_/]*$")
_JOINT_STATE = "sensor_msgs/msg/JointState"
_ODOMETRY = "nav_msgs/msg/Odometry"
_TF = "tf2_msgs/msg/TFMessage"
_TWIST = "geometry_msgs/msg/TwistStamped"
_ARRAY = "std_msgs/msg/Float64MultiArray"
_POSE = "geometry_msgs/msg/PoseStamped"
_PATH = "nav_msgs/msg/Path"
_NEEDED = ("t", "coords", "v", "tau", "ee", "ee_des")


@dataclass(frozen=True)
class BagTopics:
    """The topic names and frame ids of a bag (:func:`write_bag`); pass another to rename them.

    Attributes:
        joint_states: every joint's position, velocity, effort (sensor_msgs/msg/JointState).
        odom: the platform's pose and twist (nav_msgs/msg/Odometry).
        tf: the transform ``odom_frame`` -> ``base_frame`` (tf2_msgs/msg/TFMessage).
        cmd_vel: the commanded base twist (geometry_msgs/msg/TwistStamped), velocity interface only.
        arm_commands: the commanded arm joint rates (std_msgs/msg/Float64MultiArray), velocity interface only.
        ee_pose: the end effector's position (geometry_msgs/msg/PoseStamped).
        ee_target: the end effector's target (geometry_msgs/msg/PoseStamped).
        ee_path: every sample's end-effector pose, once at the end (nav_msgs/msg/Path).
        ee_target_path: every sample's target pose, once at the end (nav_msgs/msg/Path).
        odom_frame: the fixed frame: the run's world.
        base_frame: the platform frame (the URDF root link's).
    """

    joint_states: str = "/joint_states"
    odom: str = "/odom"
    tf: str = "/tf"
    cmd_vel: str = "/cmd_vel"
    arm_commands: str = "/arm_forward_velocity_controller/commands"
    ee_pose: str = "/mobman/ee_pose"
    ee_target: str = "/mobman/ee_target"
    ee_path: str = "/mobman/ee_path"
    ee_target_path: str = "/mobman/ee_target_path"
    odom_frame: str = "odom"
    base_frame: str = "base_footprint"

    def __post_init__(self) -> None:
        names = [f.name for f in fields(self)]
        for name in names:
            value = getattr(self, name)
            frame = name.endswith("_frame")
            pattern, what = (_FRAME, "a frame id such as 'odom'") if frame else (_TOPIC, "a topic such as '/odom'")
            if not isinstance(value, str) or not pattern.fullmatch(value) or value.endswith("/"):
                raise InputError(f"BagTopics.{name} must be {what} (letters, digits, '_', '/'), got {value!r}")
        topics = [getattr(self, n) for n in names if not n.endswith("_frame")]
        if len(set(topics)) != len(topics):
            twice = sorted({t for t in topics if topics.count(t) > 1})
            raise InputError(f"BagTopics names a topic twice: {twice}")
        if self.odom_frame == self.base_frame:
            raise InputError(f"BagTopics.odom_frame and base_frame must differ, both are {self.odom_frame!r}")


@dataclass(frozen=True)
class BagSummary:
    """What :func:`write_bag` wrote.

    Attributes:
        path: the ``.mcap`` file.
        message_counts: topic -> number of messages, in the order the topics were added.
        duration_s: time from the first message to the last [s].
    """

    path: Path
    message_counts: dict[str, int]
    duration_s: float

    @property
    def message_count(self) -> int:
        """All messages of the bag."""
        return sum(self.message_counts.values())


def write_bag(
    result: SimulationResult, path: str | os.PathLike[str], *, topics: BagTopics = BagTopics(), start_ns: int = 0
) -> BagSummary:
    """Write the run ``result`` as a ROS 2 bag ``path`` (a new ``.mcap`` file; see the module docstring).

    Args:
        result: a run with its robot (``result.robot``) and its log: ``t``, ``coords``, ``v``, ``tau``, ``ee``,
            ``ee_des`` and, for a velocity-interface run, ``nu_cmd``.
        path: the file to write, ending in ``.mcap``; it must not exist, its folder must.
        topics: the topic names and frame ids.
        start_ns: the time of the run's start, added to every sample's ``t`` [ns since the epoch; 0: times from the
            run's start].

    Returns:
        The file, its message count per topic and its duration.

    Raises:
        InputError: ``path`` exists, does not end in ``.mcap``, or its folder is missing or not writable; the
            result has no robot, no samples, or a log entry is missing or has the wrong shape; ``start_ns`` is
            not a non-negative integer or puts a stamp beyond what ROS time holds.
        DependencyError: ``rosbags`` is not installed (``pip install 'mobman[ros2]'``).
        MobmanError: the file cannot be written (e.g. the disk is full).
    """
    if not isinstance(topics, BagTopics):
        raise InputError(f"topics must be a BagTopics, got {type(topics).__name__}")
    run = _Run.of(result, start_ns)
    target = _new_file(path)
    packages = _packages()
    folder = _temporary_folder(target)
    try:
        counts = _write(packages, run, topics, folder / target.stem)
        _place(folder / target.stem / f"{target.stem}{SUFFIX}", target)
    except OSError as exc:
        raise MobmanError(f"cannot write the bag {str(target)!r}: {exc.strerror or exc}") from None
    finally:
        shutil.rmtree(folder, ignore_errors=True)
    return BagSummary(path=target, message_counts=counts, duration_s=float(run.ns[-1] - run.ns[0]) / 1e9)


# ----------------------------------------------------------------------------------------------------- the run


@dataclass(frozen=True)
class _Run:
    """The arrays of a run a bag is written from, checked."""

    robot: MobileManipulator
    ns: np.ndarray  # (N,) int64 stamps [ns]
    coords: FloatArray  # (N, nv) [m, rad]
    v: FloatArray  # (N, nv) [m/s, rad/s]
    tau: FloatArray  # (N, k) efforts of the first k joints of nu [N m, N]
    ee: FloatArray  # (N, 3) [m]
    ee_des: FloatArray  # (N, 3) [m]
    nu_cmd: FloatArray | None  # (N, n_nu) [rad/s, m/s]
    ee_rotation: FloatArray | None = None  # (N, 3, 3), a run holding the hand's orientation
    ee_rotation_des: FloatArray | None = None  # (N, 3, 3), its targets

    @classmethod
    def of(cls, result: SimulationResult, start_ns: int) -> _Run:
        """The checked arrays of ``result``, stamped from ``start_ns`` [ns]."""
        if not isinstance(result, SimulationResult):
            raise InputError(f"result must be a SimulationResult, got {type(result).__name__}")
        robot = result.robot
        if robot is None:
            raise InputError("the result has no robot (a loaded result does not keep it): its joints are unknown")
        if isinstance(start_ns, bool) or not isinstance(start_ns, int | np.integer) or start_ns < 0:
            raise InputError(f"start_ns must be a non-negative integer [ns], got {start_ns!r}")
        log = result.log
        missing = [k for k in _NEEDED if k not in log]
        if missing:
            raise InputError(f"the result's log has no {missing}; a bag needs {list(_NEEDED)}")
        t = np.asarray(log["t"], dtype=float)
        n = t.shape[0] if t.ndim == 1 else 0
        if t.ndim != 1 or n == 0:
            raise InputError(f"the result has no logged samples (t has shape {t.shape})")
        if not np.all(np.isfinite(t)) or np.any(np.diff(t) < 0.0):
            raise InputError("the log's times t must be finite and must not decrease")
        ns = int(start_ns) + np.rint(t * 1e9).astype(np.int64)
        if ns[0] < 0 or ns[-1] > _MAX_STAMP_NS:
            raise InputError(
                f"start_ns + t must lie in [0, {_MAX_STAMP_NS}] ns (ROS time); the run spans [{ns[0]}, {ns[-1]}] ns"
            )
        nv, n_nu = robot.nv, robot.n_nu
        coords = _columns(log, "coords", n, (nv,))
        v = _columns(log, "v", n, (nv,))
        tau = _columns(log, "tau", n, (2, n_nu))
        ee, ee_des = (_columns(log, k, n, (2, 3)) for k in ("ee", "ee_des"))
        nu_cmd = _columns(log, "nu_cmd", n, (n_nu,)) if "nu_cmd" in log else None
        rotations = [_rotations(log, key, n) for key in ("ee_rotation", "ee_rotation_des")]
        return cls(robot, ns, coords, v, tau, _spatial(ee), _spatial(ee_des), nu_cmd, *rotations)


def _rotations(log: dict[str, FloatArray], key: str, n: int) -> FloatArray | None:
    """The log's (N, 3, 3) rotations ``key`` (None when it has none), each checked to be a rotation."""
    if key not in log:
        return None
    rotations = np.asarray(log[key], dtype=float)
    if rotations.shape != (n, 3, 3) or not np.all(is_rotation(rotations)):
        raise InputError(f"the log's {key} must be {n} rotation matrices, (N, 3, 3), got an array of shape "
                         f"{rotations.shape} or matrices that are not rotations")  # fmt: skip
    return rotations


def _columns(log: dict[str, FloatArray], key: str, n: int, widths: tuple[int, ...]) -> FloatArray:
    """``log[key]`` as an (n, w) float array, w one of ``widths``."""
    a = np.asarray(log[key], dtype=float)
    if a.ndim != 2 or a.shape[0] != n or a.shape[1] not in widths:
        shapes = " or ".join(f"({n}, {w})" for w in widths)
        raise InputError(f"log entry {key!r} must have shape {shapes} for this robot, got {a.shape}")
    return a


def _spatial(points: FloatArray) -> FloatArray:
    """(N, 3) points from (N, 2) or (N, 3) ones (z = 0 for planar ones) [m]."""
    if points.shape[1] == 3:
        return points
    return np.column_stack([points, np.zeros(points.shape[0])])


# ---------------------------------------------------------------------------------------------------- the file


def _new_file(path: str | os.PathLike[str]) -> Path:
    """``path`` as a Path, refused when it cannot be a new ``.mcap`` file."""
    try:
        target = Path(path)
    except TypeError:
        raise InputError(f"path must be a file name such as 'run.mcap', got {path!r}") from None
    if target.suffix != SUFFIX or target.stem in ("", "."):
        raise InputError(f"the bag {str(target)!r} must be a file name ending in {SUFFIX!r} (e.g. 'run.mcap')")
    if target.exists() or target.is_symlink():
        raise InputError(f"the bag {str(target)!r} exists already; not overwriting it")
    folder = target.parent
    if not folder.is_dir():
        raise InputError(f"the folder {str(folder)!r} of the bag {str(target)!r} does not exist")
    if not os.access(folder, os.W_OK | os.X_OK):
        raise InputError(f"the folder {str(folder)!r} of the bag {str(target)!r} is not writable")
    return target


def check_bag_path(path: str | os.PathLike[str]) -> Path:
    """``path`` as a Path when :func:`write_bag` can write a new bag there and its packages are installed.

    For a caller to refuse a bad ``--bag`` before a run rather than after it; the same InputError or
    DependencyError as :func:`write_bag`.
    """
    target = _new_file(path)
    _packages()
    return target


def _temporary_folder(target: Path) -> Path:
    """A new hidden folder beside ``target``, where the bag folder is written before its file is taken out."""
    try:
        return Path(tempfile.mkdtemp(prefix=f".{target.name}.", dir=target.parent))
    except OSError as exc:
        raise InputError(
            f"the folder {str(target.parent)!r} of the bag {str(target)!r} is not writable: {exc.strerror or exc}"
        ) from None


def _place(source: Path, target: Path) -> None:
    """Move the written file ``source`` to ``target``, which must still not exist."""
    try:
        os.link(source, target)  # fails if target exists: never overwrites
    except FileExistsError:
        raise InputError(f"the bag {str(target)!r} exists already; not overwriting it") from None
    except OSError:  # a file system without hard links
        if target.exists():
            raise InputError(f"the bag {str(target)!r} exists already; not overwriting it") from None
        os.replace(source, target)


def _packages() -> SimpleNamespace:
    """The ``rosbags`` modules a bag is written with: ``rosbag2`` and ``typesys``."""
    try:
        rosbag2 = importlib.import_module("rosbags.rosbag2")
        typesys = importlib.import_module("rosbags.typesys")
    except ImportError:
        raise DependencyError("writing a ROS 2 bag needs rosbags: pip install 'mobman[ros2]'") from None
    return SimpleNamespace(rosbag2=rosbag2, typesys=typesys)


# ----------------------------------------------------------------------------------------------- the messages


@dataclass(frozen=True)
class _Topic:
    """One topic of a bag: its name, its type and its message at each sample (None: none then)."""

    name: str
    msgtype: str
    message: Callable[[int], Any | None]


def _topics(run: _Run, topics: BagTopics) -> list[_Topic]:
    """Every topic the bag of ``run`` has, its messages built as mobman sends them (:mod:`mobman.ros2.messages`)."""
    robot, n = run.robot, len(run.ns)
    model = robot.model
    joints = range(2, model.njoints)  # 0: the universe, 1: the planar root
    names = [str(model.names[j]) for j in joints]
    v_index = np.array([model.joints[j].idx_v for j in joints], dtype=int)
    effort = np.zeros_like(run.v)
    k = run.tau.shape[1]
    effort[:, robot.nu_v_indices[:k]] = run.tau
    position, velocity, effort = run.coords[:, v_index], run.v[:, v_index], effort[:, v_index]
    odom, base = topics.odom_frame, topics.base_frame
    stamps = [m.stamp_ns(int(ns)) for ns in run.ns]

    def pose(points: FloatArray, rotations: FloatArray | None, j: int) -> Any:
        return m.point_pose(stamps[j], points[j], odom, rotation=None if rotations is None else rotations[j])

    def path_of(points: FloatArray, rotations: FloatArray | None) -> Callable[[int], Any | None]:
        def path(i: int) -> Any | None:
            if i != n - 1:
                return None
            return m.path(stamps[i], [pose(points, rotations, j) for j in range(n)], odom)

        return path

    out = [
        _Topic(topics.joint_states, _JOINT_STATE,
               lambda i: m.joint_state(stamps[i], names, position[i], velocity[i], effort[i])),
        _Topic(topics.odom, _ODOMETRY, lambda i: m.odometry(stamps[i], run.coords[i, :3], run.v[i, :3], odom, base)),
        _Topic(topics.tf, _TF, lambda i: m.tf_message(stamps[i], run.coords[i, :3], odom, base)),
    ]  # fmt: skip
    if run.nu_cmd is not None:
        twists = run.nu_cmd[:, :2] @ twist_from_wheels(ReducedDynamics(robot, "full")).T  # (v [m/s], omega [rad/s])
        arm = run.nu_cmd[:, 2:]
        out += [
            _Topic(topics.cmd_vel, _TWIST, lambda i: m.twist_stamped(stamps[i], twists[i, 0], twists[i, 1], base)),
            _Topic(topics.arm_commands, _ARRAY, lambda i: m.float64_array(arm[i])),
        ]
    out += [
        _Topic(topics.ee_pose, _POSE, lambda i: pose(run.ee, run.ee_rotation, i)),
        _Topic(topics.ee_target, _POSE, lambda i: pose(run.ee_des, run.ee_rotation_des, i)),
        _Topic(topics.ee_path, _PATH, path_of(run.ee, run.ee_rotation)),
        _Topic(topics.ee_target_path, _PATH, path_of(run.ee_des, run.ee_rotation_des)),
    ]
    return out


def _write(packages: SimpleNamespace, run: _Run, topics: BagTopics, folder: Path) -> dict[str, int]:
    """Write the bag folder ``folder`` of ``run`` (rosbag2, MCAP storage); the message count per topic.

    The payloads are the CDR of mobman's own messages (their bytes are ROS 2's: ``tests/test_ros2_messages.py``); the
    typestore of ROS 2 Jazzy gives each connection its message definition and type hash.
    """
    typestore = packages.typesys.get_typestore(packages.typesys.Stores.ROS2_JAZZY)
    plan = _topics(run, topics)
    counts = dict.fromkeys((t.name for t in plan), 0)
    writer = packages.rosbag2.Writer(
        folder, version=ROSBAG2_VERSION, storage_plugin=packages.rosbag2.StoragePlugin.MCAP
    )
    with writer:
        connections = [writer.add_connection(t.name, t.msgtype, typestore=typestore) for t in plan]
        for i, ns in _samples(run):
            for topic, connection in zip(plan, connections):
                message = topic.message(i)
                if message is not None:
                    writer.write(connection, ns, bytes(message.serialize()))
                    counts[topic.name] += 1
    return counts


def _samples(run: _Run) -> Iterator[tuple[int, int]]:
    """(index, stamp [ns]) of each sample, in time order."""
    for i, ns in enumerate(run.ns.tolist()):
        yield i, int(ns)
