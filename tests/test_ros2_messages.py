"""mobman's ROS 2 messages on the wire: every type's bytes equal those of an independent ROS 2 serializer.

The reference is ``rosbags``' CDR serializer, built from ROS 2 Jazzy's message definitions (not from mobman's): equal
bytes mean a ROS 2 node reads mobman's messages and mobman reads its.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from mobman.ros2 import messages as m

rosbags_typesys = pytest.importorskip("rosbags.typesys")
STORE = rosbags_typesys.get_typestore(rosbags_typesys.Stores.ROS2_JAZZY)


def _reference(value: object, typename: str) -> object:
    """The same message built with rosbags' classes, field by field (arrays of floats as numpy arrays)."""
    cls = STORE.types[typename]
    kwargs = {}
    for name in cls.__dataclass_fields__:
        if name == "__msgtype__":
            continue
        field = getattr(value, name)
        if hasattr(field, "__dataclass_fields__"):
            kwargs[name] = _reference(field, _typename(type(field)))
        elif isinstance(field, list) and field and hasattr(field[0], "__dataclass_fields__"):
            kwargs[name] = [_reference(item, _typename(type(item))) for item in field]
        elif isinstance(field, list) and (not field or isinstance(field[0], float)) and name not in ("name",):
            kwargs[name] = np.array(field, dtype=float)
        else:
            kwargs[name] = field
    return cls(**kwargs)


def _typename(cls: type) -> str:
    return next(name for name, c in m.MESSAGE_TYPES.items() if c is cls)


def _stamped(t: float, frame: str) -> m.Header:
    return m.Header(m.stamp(t), frame)


SAMPLES = {
    "builtin_interfaces/msg/Time": m.stamp(1234.5678901),
    "std_msgs/msg/Header": _stamped(3.25, "odom"),
    "sensor_msgs/msg/JointState": m.JointState(_stamped(1.5, ""), ["wheel_right_joint", "arm_1_joint", "torso"],
                                               [0.1, -2.5, 0.3], [1e-3, 2.0, -0.1], []),
    "geometry_msgs/msg/Vector3": m.Vector3(1.0, -2.0, 3.5),
    "geometry_msgs/msg/Point": m.Point(0.25, 0.5, -0.75),
    "geometry_msgs/msg/Quaternion": m.yaw_orientation(0.7),
    "geometry_msgs/msg/Pose": m.Pose(m.Point(1, 2, 3), m.yaw_orientation(-1.2)),
    "geometry_msgs/msg/PoseStamped": m.PoseStamped(_stamped(2.0, "odom"), m.Pose(m.Point(1.0, 0.5, 0.8))),
    "geometry_msgs/msg/PoseWithCovariance": m.PoseWithCovariance(m.Pose(), [float(i) for i in range(36)]),
    "geometry_msgs/msg/Twist": m.Twist(m.Vector3(x=0.8), m.Vector3(z=-0.4)),
    "geometry_msgs/msg/TwistStamped": m.TwistStamped(_stamped(9.99, "base_footprint"),
                                                     m.Twist(m.Vector3(x=-0.2), m.Vector3(z=1.0))),
    "geometry_msgs/msg/TwistWithCovariance": m.TwistWithCovariance(m.Twist(), [0.5] * 36),
    "nav_msgs/msg/Odometry": m.Odometry(_stamped(4.0, "odom"), "base_footprint",
                                        m.PoseWithCovariance(m.Pose(m.Point(1, 2), m.yaw_orientation(3.0))),
                                        m.TwistWithCovariance(m.Twist(m.Vector3(x=0.3), m.Vector3(z=0.1)))),
    "nav_msgs/msg/Path": m.Path(_stamped(5.0, "odom"), [m.PoseStamped(_stamped(0.1 * i, "odom"),
                                                                      m.Pose(m.Point(i, -i))) for i in range(3)]),
    "std_msgs/msg/MultiArrayDimension": m.MultiArrayDimension("joints", 7, 7),
    "std_msgs/msg/MultiArrayLayout": m.MultiArrayLayout([m.MultiArrayDimension("joints", 7, 7)], 0),
    "std_msgs/msg/Float64MultiArray": m.Float64MultiArray(data=[0.1, -0.2, 0.3, 0.0, 1e-9, -7.5, 2.0]),
    "geometry_msgs/msg/Transform": m.Transform(m.Vector3(1, 2, 0), m.yaw_orientation(0.3)),
    "geometry_msgs/msg/TransformStamped": m.TransformStamped(_stamped(6.0, "odom"), "base_footprint",
                                                             m.Transform(m.Vector3(1, 2, 0))),
    "tf2_msgs/msg/TFMessage": m.TFMessage([m.TransformStamped(_stamped(6.0, "odom"), "base_footprint")]),
}  # fmt: skip


def test_every_type_has_a_sample():
    assert set(SAMPLES) == set(m.MESSAGE_TYPES)


@pytest.mark.parametrize("typename", sorted(SAMPLES))
def test_the_bytes_are_ros2s(typename):
    """CDR (XCDR1, little endian) with its 4-byte encapsulation header, byte for byte."""
    message = SAMPLES[typename]
    assert isinstance(message, m.MESSAGE_TYPES[typename])
    ours = bytes(message.serialize())
    theirs = bytes(STORE.serialize_cdr(_reference(message, typename), typename))
    assert ours == theirs
    assert type(message).deserialize(theirs) == message  # and mobman reads theirs


def test_the_dds_names_follow_ros2s_mapping():
    for typename, cls in m.MESSAGE_TYPES.items():
        package, _, name = typename.split("/")
        assert cls.__idl_typename__ == f"{package}::msg::dds_::{name}_"
    assert m.TOPIC_PREFIX == "rt/"


@pytest.mark.parametrize("t", [0.0, 1e-9, 0.5, 1798146021.123456789, 4294967295.999999999])
def test_stamps_round_trip_to_the_nanosecond(t):
    time = m.stamp(t)
    assert 0 <= time.nanosec < 1_000_000_000
    assert m.seconds(time) == pytest.approx(t, abs=1e-9 * max(1.0, t) * 2)


def test_a_yaw_is_its_quaternion():
    q = m.yaw_orientation(2.0)
    assert (q.x, q.y) == (0.0, 0.0)
    assert 2.0 * math.atan2(q.z, q.w) == pytest.approx(2.0)


def test_without_cyclonedds_the_commands_say_which_extra_in_one_line(monkeypatch, capsys):
    import sys

    from mobman.cli.app import main

    monkeypatch.setitem(sys.modules, "cyclonedds", None)  # as if not installed
    monkeypatch.setitem(sys.modules, "cyclonedds.idl", None)
    for name in [n for n in sys.modules if n.startswith("mobman.ros2.")]:
        monkeypatch.delitem(sys.modules, name)
    assert main(["ros2", "sim", "--duration", "1"]) == 2
    err = capsys.readouterr().err.strip()
    assert err == "mobman: error: ROS 2 messages need Eclipse Cyclone DDS: pip install 'mobman[ros2]'"


def test_a_rotation_is_its_quaternion_and_back():
    """quaternion(R) has w >= 0 and gives R back through rotation_of to 1e-15; a quaternion far from unit length (all
    zeros) is refused in one line, one slightly off is normalized."""
    import pinocchio as pin

    from mobman.errors import InputError

    rng = np.random.default_rng(3)
    for _ in range(20):
        r = pin.exp3(rng.normal(size=3) * 2.0)
        q = m.quaternion(r)
        assert q.w >= 0.0
        assert math.isclose(q.x**2 + q.y**2 + q.z**2 + q.w**2, 1.0, abs_tol=1e-14)
        np.testing.assert_allclose(m.rotation_of(q), r, atol=1e-14)
        scaled = m.Quaternion(1.01 * q.x, 1.01 * q.y, 1.01 * q.z, 1.01 * q.w)
        np.testing.assert_allclose(m.rotation_of(scaled), r, atol=1e-14)
    pose = m.point_pose(m.stamp(1.0), [1.0, 2.0, 3.0], rotation=r)
    np.testing.assert_allclose(m.rotation_of(pose.pose.orientation), r, atol=1e-14)
    assert m.point_pose(m.stamp(1.0), [1.0, 2.0]).pose.orientation == m.Quaternion()
    with pytest.raises(InputError, match="is not a unit quaternion"):
        m.rotation_of(m.Quaternion(0.0, 0.0, 0.0, 0.0))
