"""The ROS 2 messages mobman speaks, as the DDS types a ROS 2 node puts on the wire.

ROS 2's DDS middlewares (rmw_cyclonedds_cpp, rmw_fastrtps_cpp) map a message ``pkg/msg/Name`` to the DDS type
``pkg::msg::dds_::Name_`` and a topic ``/name`` to the DDS topic ``rt/name``; the payload is the message's fields in
order, serialized as plain CDR (XCDR1, final types, little-endian). Each class here declares one message's fields
with those names and types, so that Eclipse Cyclone DDS (the ``cyclonedds`` package) writes and reads the same bytes
as a ROS 2 node; ``tests/test_ros2_messages.py`` checks every type against an independent serializer.

Units are ROS's (REP 103): metres, radians, seconds, SI rates; frames right-handed, x forward, z up.
"""

# no "from __future__ import annotations": cyclonedds reads the field types at class creation
from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

from mobman.errors import DependencyError

try:
    from cyclonedds.idl import IdlStruct
    from cyclonedds.idl.types import array, float64, int32, uint32
except ImportError:  # the ros2 extra is not installed
    raise DependencyError("ROS 2 messages need Eclipse Cyclone DDS: pip install 'mobman[ros2]'") from None

if TYPE_CHECKING:  # a sequence field is a Sequence (cyclonedds annotates it as one at run time)
    from collections.abc import Sequence as sequence

    Covariance = sequence[float]
else:
    from cyclonedds.idl.types import sequence

    Covariance = array[float64, 36]  # a row-major 6x6 covariance

import numpy as np
import pinocchio as pin

from mobman import se2
from mobman._types import FloatArray
from mobman.errors import InputError

#: The prefix ROS 2 puts before a topic's name on the DDS wire ("rt/" for topics; services use others).
TOPIC_PREFIX = "rt/"


@dataclass
class Time(IdlStruct, typename="builtin_interfaces::msg::dds_::Time_"):
    """builtin_interfaces/msg/Time: seconds and nanoseconds since the clock's epoch."""

    sec: int32 = 0
    nanosec: uint32 = 0


@dataclass
class Header(IdlStruct, typename="std_msgs::msg::dds_::Header_"):
    """std_msgs/msg/Header: when the data was taken and in which frame."""

    stamp: Time = field(default_factory=Time)
    frame_id: str = ""


@dataclass
class JointState(IdlStruct, typename="sensor_msgs::msg::dds_::JointState_"):
    """sensor_msgs/msg/JointState: per joint name its position [m or rad], velocity and effort (empty: unknown)."""

    header: Header = field(default_factory=Header)
    name: sequence[str] = field(default_factory=list)
    position: sequence[float64] = field(default_factory=list)
    velocity: sequence[float64] = field(default_factory=list)
    effort: sequence[float64] = field(default_factory=list)


@dataclass
class Vector3(IdlStruct, typename="geometry_msgs::msg::dds_::Vector3_"):
    """geometry_msgs/msg/Vector3."""

    x: float64 = 0.0
    y: float64 = 0.0
    z: float64 = 0.0


@dataclass
class Point(IdlStruct, typename="geometry_msgs::msg::dds_::Point_"):
    """geometry_msgs/msg/Point [m]."""

    x: float64 = 0.0
    y: float64 = 0.0
    z: float64 = 0.0


@dataclass
class Quaternion(IdlStruct, typename="geometry_msgs::msg::dds_::Quaternion_"):
    """geometry_msgs/msg/Quaternion (x, y, z, w); identity by default, as in ROS."""

    x: float64 = 0.0
    y: float64 = 0.0
    z: float64 = 0.0
    w: float64 = 1.0


@dataclass
class Pose(IdlStruct, typename="geometry_msgs::msg::dds_::Pose_"):
    """geometry_msgs/msg/Pose."""

    position: Point = field(default_factory=Point)
    orientation: Quaternion = field(default_factory=Quaternion)


@dataclass
class PoseStamped(IdlStruct, typename="geometry_msgs::msg::dds_::PoseStamped_"):
    """geometry_msgs/msg/PoseStamped."""

    header: Header = field(default_factory=Header)
    pose: Pose = field(default_factory=Pose)


@dataclass
class PoseWithCovariance(IdlStruct, typename="geometry_msgs::msg::dds_::PoseWithCovariance_"):
    """geometry_msgs/msg/PoseWithCovariance (row-major 6x6 covariance of x, y, z, roll, pitch, yaw)."""

    pose: Pose = field(default_factory=Pose)
    covariance: Covariance = field(default_factory=lambda: [0.0] * 36)


@dataclass
class Twist(IdlStruct, typename="geometry_msgs::msg::dds_::Twist_"):
    """geometry_msgs/msg/Twist: linear [m/s] and angular [rad/s] velocity."""

    linear: Vector3 = field(default_factory=Vector3)
    angular: Vector3 = field(default_factory=Vector3)


@dataclass
class TwistStamped(IdlStruct, typename="geometry_msgs::msg::dds_::TwistStamped_"):
    """geometry_msgs/msg/TwistStamped (what diff_drive_controller takes on ``~/cmd_vel`` since Jazzy)."""

    header: Header = field(default_factory=Header)
    twist: Twist = field(default_factory=Twist)


@dataclass
class TwistWithCovariance(IdlStruct, typename="geometry_msgs::msg::dds_::TwistWithCovariance_"):
    """geometry_msgs/msg/TwistWithCovariance."""

    twist: Twist = field(default_factory=Twist)
    covariance: Covariance = field(default_factory=lambda: [0.0] * 36)


@dataclass
class Odometry(IdlStruct, typename="nav_msgs::msg::dds_::Odometry_"):
    """nav_msgs/msg/Odometry: the pose in ``header.frame_id``, the twist in ``child_frame_id``."""

    header: Header = field(default_factory=Header)
    child_frame_id: str = ""
    pose: PoseWithCovariance = field(default_factory=PoseWithCovariance)
    twist: TwistWithCovariance = field(default_factory=TwistWithCovariance)


@dataclass
class Path(IdlStruct, typename="nav_msgs::msg::dds_::Path_"):
    """nav_msgs/msg/Path: poses in order."""

    header: Header = field(default_factory=Header)
    poses: sequence[PoseStamped] = field(default_factory=list)


@dataclass
class MultiArrayDimension(IdlStruct, typename="std_msgs::msg::dds_::MultiArrayDimension_"):
    """std_msgs/msg/MultiArrayDimension."""

    label: str = ""
    size: uint32 = 0
    stride: uint32 = 0


@dataclass
class MultiArrayLayout(IdlStruct, typename="std_msgs::msg::dds_::MultiArrayLayout_"):
    """std_msgs/msg/MultiArrayLayout (empty for a plain vector, as ros2_control's forward controllers take it)."""

    dim: sequence[MultiArrayDimension] = field(default_factory=list)
    data_offset: uint32 = 0


@dataclass
class Float64MultiArray(IdlStruct, typename="std_msgs::msg::dds_::Float64MultiArray_"):
    """std_msgs/msg/Float64MultiArray: what a forward_command_controller (the arm's rates) takes."""

    layout: MultiArrayLayout = field(default_factory=MultiArrayLayout)
    data: sequence[float64] = field(default_factory=list)


@dataclass
class Transform(IdlStruct, typename="geometry_msgs::msg::dds_::Transform_"):
    """geometry_msgs/msg/Transform."""

    translation: Vector3 = field(default_factory=Vector3)
    rotation: Quaternion = field(default_factory=Quaternion)


@dataclass
class TransformStamped(IdlStruct, typename="geometry_msgs::msg::dds_::TransformStamped_"):
    """geometry_msgs/msg/TransformStamped: ``child_frame_id``'s pose in ``header.frame_id``."""

    header: Header = field(default_factory=Header)
    child_frame_id: str = ""
    transform: Transform = field(default_factory=Transform)


@dataclass
class TFMessage(IdlStruct, typename="tf2_msgs::msg::dds_::TFMessage_"):
    """tf2_msgs/msg/TFMessage (the ``/tf`` topic)."""

    transforms: sequence[TransformStamped] = field(default_factory=list)


#: Every message type here by its ROS name (pkg/msg/Name).
MESSAGE_TYPES: dict[str, type[IdlStruct]] = {
    "builtin_interfaces/msg/Time": Time,
    "std_msgs/msg/Header": Header,
    "sensor_msgs/msg/JointState": JointState,
    "geometry_msgs/msg/Vector3": Vector3,
    "geometry_msgs/msg/Point": Point,
    "geometry_msgs/msg/Quaternion": Quaternion,
    "geometry_msgs/msg/Pose": Pose,
    "geometry_msgs/msg/PoseStamped": PoseStamped,
    "geometry_msgs/msg/PoseWithCovariance": PoseWithCovariance,
    "geometry_msgs/msg/Twist": Twist,
    "geometry_msgs/msg/TwistStamped": TwistStamped,
    "geometry_msgs/msg/TwistWithCovariance": TwistWithCovariance,
    "nav_msgs/msg/Odometry": Odometry,
    "nav_msgs/msg/Path": Path,
    "std_msgs/msg/MultiArrayDimension": MultiArrayDimension,
    "std_msgs/msg/MultiArrayLayout": MultiArrayLayout,
    "std_msgs/msg/Float64MultiArray": Float64MultiArray,
    "geometry_msgs/msg/Transform": Transform,
    "geometry_msgs/msg/TransformStamped": TransformStamped,
    "tf2_msgs/msg/TFMessage": TFMessage,
}


def stamp(t_s: float) -> Time:
    """The builtin_interfaces/Time of ``t_s`` [s] (>= 0), rounded to the nanosecond."""
    ns = round(t_s * 1e9)
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def seconds(time: Time) -> float:
    """A builtin_interfaces/Time in seconds."""
    return time.sec + 1e-9 * time.nanosec


def yaw_orientation(yaw_rad: float) -> Quaternion:
    """The quaternion of a rotation by ``yaw_rad`` [rad] about z (a platform's heading)."""
    w, _, _, z = se2.yaw_quaternion(yaw_rad)
    return Quaternion(z=float(z), w=float(w))


# ------------------------------------------------------------------------------ the messages mobman sends, built


def stamp_ns(ns: int) -> Time:
    """The builtin_interfaces/Time of ``ns`` [ns] (>= 0), exactly."""
    sec, nanosec = divmod(int(ns), 1_000_000_000)
    return Time(sec=sec, nanosec=nanosec)


def joint_state(
    when: Time, names: Iterable[str], positions: Iterable[float], velocities: Iterable[float],
    efforts: Iterable[float] = (),
) -> JointState:  # fmt: skip
    """A sensor_msgs/JointState: per joint name its position [m or rad], rate and effort (empty: not measured)."""
    return JointState(Header(when), list(names), [float(v) for v in positions], [float(v) for v in velocities],
                      [float(v) for v in efforts])  # fmt: skip


def _pose(x_m: float, y_m: float, yaw_rad: float) -> Pose:
    return Pose(Point(float(x_m), float(y_m), 0.0), yaw_orientation(float(yaw_rad)))


def odometry(
    when: Time, pose: Iterable[float], twist: Iterable[float], frame: str = "odom", child: str = "base_footprint"
) -> Odometry:
    """A nav_msgs/Odometry: the platform's pose in ``frame`` and its twist in ``child``; covariances zero.

    ``pose``: (x [m], y [m], yaw [rad]); ``twist``: (forward [m/s], lateral [m/s], yaw rate [rad/s]).
    """
    x, y, yaw = (float(v) for v in pose)
    forward, lateral, omega = (float(v) for v in twist)
    moving = Twist(Vector3(forward, lateral, 0.0), Vector3(0.0, 0.0, omega))
    return Odometry(Header(when, frame), child, PoseWithCovariance(_pose(x, y, yaw)), TwistWithCovariance(moving))


def tf_message(when: Time, pose: Iterable[float], frame: str = "odom", child: str = "base_footprint") -> TFMessage:
    """A tf2_msgs/TFMessage of the one transform ``frame`` -> ``child`` at ``pose`` (x [m], y [m], yaw [rad])."""
    x, y, yaw = (float(v) for v in pose)
    placed = _pose(x, y, yaw)
    moved = Transform(Vector3(placed.position.x, placed.position.y, 0.0), placed.orientation)
    return TFMessage([TransformStamped(Header(when, frame), child, moved)])


def point_pose(
    when: Time, point_m: Iterable[float], frame: str = "odom", rotation: FloatArray | None = None
) -> PoseStamped:
    """A geometry_msgs/PoseStamped at ``point_m`` (x, y[, z]) [m] (z = 0 for a planar point).

    ``rotation``: the pose's orientation, a (3, 3) rotation matrix (its world axes); None: the identity.
    """
    p = [float(v) for v in point_m]
    p += [0.0] * (3 - len(p))
    return PoseStamped(Header(when, frame), Pose(Point(*p), Quaternion() if rotation is None else quaternion(rotation)))


def quaternion(rotation: FloatArray) -> Quaternion:
    """The geometry_msgs/Quaternion of a (3, 3) rotation matrix (w >= 0)."""
    x, y, z, w = (float(v) for v in pin.Quaternion(np.asarray(rotation, dtype=float)).coeffs())
    return Quaternion(x, y, z, w) if w >= 0.0 else Quaternion(-x, -y, -z, -w)


def rotation_of(q: Quaternion) -> FloatArray:
    """The (3, 3) rotation matrix of a geometry_msgs/Quaternion, normalized; :class:`InputError` when it is not one.

    A ROS quaternion is meant to be of unit length; one far from it (below 0.5, as all zeros) names no rotation.
    """
    coeffs = np.array([q.x, q.y, q.z, q.w], dtype=float)
    norm = float(np.linalg.norm(coeffs))
    if not np.isfinite(norm) or norm < 0.5:
        raise InputError(f"the pose's orientation (x, y, z, w) = {coeffs.tolist()} is not a unit quaternion")
    x, y, z, w = coeffs / norm
    return np.asarray(pin.Quaternion(w, x, y, z).toRotationMatrix(), dtype=float)


def twist_stamped(when: Time, linear_m_s: float, angular_rad_s: float, frame: str = "base_footprint") -> TwistStamped:
    """A geometry_msgs/TwistStamped of a differential drive: linear.x [m/s] and angular.z [rad/s]."""
    return TwistStamped(Header(when, frame), Twist(Vector3(x=float(linear_m_s)), Vector3(z=float(angular_rad_s))))


def float64_array(data: Iterable[float]) -> Float64MultiArray:
    """A std_msgs/Float64MultiArray with an empty layout (a plain vector, as forward command controllers take it)."""
    return Float64MultiArray(data=[float(v) for v in data])


def path(when: Time, poses: Iterable[PoseStamped], frame: str = "odom") -> Path:
    """A nav_msgs/Path of ``poses`` in order."""
    return Path(Header(when, frame), list(poses))
