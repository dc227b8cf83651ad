"""Runs written as ROS 2 bags (mobman.ros2.bag), read back by two independent readers: rosbags and mcap (with
mcap_ros2's decoder, which parses the message definitions the file carries)."""

import math
import os
import sys
from pathlib import Path

import numpy as np
import pytest

from mobman.errors import DependencyError, InputError, MobmanError
from mobman.ros2.bag import BagSummary, BagTopics, write_bag
from mobman.sim.actuation import ActuationOptions
from mobman.sim.results import SimulationResult
from mobman.studies.scenarios import run_named

START_NS = 1_750_000_000_123_456_789  # a wall-clock start (2025), to see it added to every stamp
TYPES = {
    "/joint_states": "sensor_msgs/msg/JointState",
    "/odom": "nav_msgs/msg/Odometry",
    "/tf": "tf2_msgs/msg/TFMessage",
    "/cmd_vel": "geometry_msgs/msg/TwistStamped",
    "/arm_forward_velocity_controller/commands": "std_msgs/msg/Float64MultiArray",
    "/mobman/ee_pose": "geometry_msgs/msg/PoseStamped",
    "/mobman/ee_target": "geometry_msgs/msg/PoseStamped",
    "/mobman/ee_path": "nav_msgs/msg/Path",
    "/mobman/ee_target_path": "nav_msgs/msg/Path",
}
COMMANDS = ("/cmd_vel", "/arm_forward_velocity_controller/commands")
PATHS = ("/mobman/ee_path", "/mobman/ee_target_path")


@pytest.fixture(scope="module")
def velocity_run():
    """TIAGo (continuous wheels, a prismatic torso, 3-D end effector) through the velocity interface, 0.3 s."""
    return run_named(
        "tiago", "circle", "full", duration_s=0.3, backend="python", actuation=ActuationOptions(mode="velocity")
    )


@pytest.fixture(scope="module")
def torque_run():
    """The paper robot (planar end effector) through the torque interface, 0.3 s."""
    return run_named("paper", "circle", "full", duration_s=0.3, backend="python")


@pytest.fixture(scope="module")
def velocity_bag(velocity_run, tmp_path_factory):
    path = tmp_path_factory.mktemp("velocity") / "run.mcap"
    return write_bag(velocity_run, path, start_ns=START_NS)


def _stamp(header):
    return header.stamp.sec * 1_000_000_000 + header.stamp.nanosec


def _read_rosbags(path):
    """topic -> (type, count in the index, [(log time [ns], message)]) through rosbags' AnyReader."""
    from rosbags.highlevel import AnyReader

    with AnyReader([Path(path)]) as reader:
        out = {c.topic: (c.msgtype, c.msgcount, []) for c in reader.connections}
        for connection, ns, raw in reader.messages():
            out[connection.topic][2].append((ns, reader.deserialize(raw, connection.msgtype)))
    return out


def _read_mcap(path):
    """topic -> (type, count in the summary, [(log time [ns], message)]) through mcap and mcap_ros2's decoder."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        assert reader.get_header().profile == "ros2"
        counts = summary.statistics.channel_message_counts
        out = {}
        for cid, ch in summary.channels.items():
            schema = summary.schemas[ch.schema_id]
            assert (schema.encoding, ch.message_encoding) == ("ros2msg", "cdr")
            out[ch.topic] = (schema.name, counts[cid], [])
        for _, channel, message, decoded in reader.iter_decoded_messages(log_time_order=True):
            assert message.publish_time == message.log_time
            out[channel.topic][2].append((message.log_time, decoded))
    return out


READERS = {"rosbags": _read_rosbags, "mcap": _read_mcap}


@pytest.fixture(scope="module", params=sorted(READERS))
def read_back(request, velocity_bag):
    return READERS[request.param](velocity_bag.path)


def _quaternion_yaw(q):
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


def _wrapped(a):
    return (np.asarray(a) + np.pi) % (2 * np.pi) - np.pi


def test_the_summary_counts_every_message(velocity_run, velocity_bag):
    n = len(velocity_run)
    assert isinstance(velocity_bag, BagSummary)
    assert velocity_bag.path.name == "run.mcap" and velocity_bag.path.is_file()
    assert velocity_bag.message_counts == {t: 1 if t in PATHS else n for t in TYPES}
    assert velocity_bag.message_count == 7 * n + 2
    assert velocity_bag.duration_s == pytest.approx(velocity_run.t[-1] - velocity_run.t[0], abs=1e-9)
    assert os.listdir(velocity_bag.path.parent) == ["run.mcap"]  # the bag folder it was written in is gone


def test_both_readers_see_the_topics_types_counts_and_stamps(velocity_run, read_back):
    n = len(velocity_run)
    stamps = START_NS + np.rint(velocity_run.t * 1e9).astype(np.int64)
    assert {topic: msgtype for topic, (msgtype, _, _) in read_back.items()} == TYPES
    for topic, (_, count, messages) in read_back.items():
        expected = 1 if topic in PATHS else n
        assert count == len(messages) == expected, topic
        times = np.array([ns for ns, _ in messages])
        if topic in PATHS:
            assert times.tolist() == [stamps[-1]]
        else:
            np.testing.assert_array_equal(times, stamps, err_msg=topic)
            assert np.all(np.diff(times) > 0), topic
        for ns, m in messages:
            header = m.transforms[0].header if topic == "/tf" else getattr(m, "header", None)
            if header is not None:
                assert _stamp(header) == ns, topic


def test_joint_states_are_the_logged_coordinates_velocities_and_efforts(velocity_run, read_back):
    robot, log = velocity_run.robot, velocity_run.log
    model = robot.model
    names = [model.names[j] for j in range(2, model.njoints)]
    idx = [model.joints[j].idx_v for j in range(2, model.njoints)]
    messages = [m for _, m in read_back["/joint_states"][2]]
    assert all(list(m.name) == names for m in messages)
    assert "wheel_right_joint" in names and "torso_lift_joint" in names
    np.testing.assert_allclose([m.position for m in messages], log["coords"][:, idx], rtol=0, atol=1e-12)
    np.testing.assert_allclose([m.velocity for m in messages], log["v"][:, idx], rtol=0, atol=1e-12)
    effort = np.array([m.effort for m in messages])
    for k, joint in enumerate(robot.nu_joint_names):
        np.testing.assert_allclose(effort[:, names.index(joint)], log["tau"][:, k], rtol=0, atol=1e-12, err_msg=joint)
    others = [i for i, name in enumerate(names) if name not in robot.nu_joint_names]
    assert np.all(effort[:, others] == 0.0)
    assert messages[0].header.frame_id == ""


def test_odometry_and_tf_are_the_platform_pose_and_twist(velocity_run, read_back):
    coords, v = velocity_run["coords"], velocity_run["v"]
    odom = [m for _, m in read_back["/odom"][2]]
    assert all((m.header.frame_id, m.child_frame_id) == ("odom", "base_footprint") for m in odom)
    position = np.array([[m.pose.pose.position.x, m.pose.pose.position.y, m.pose.pose.position.z] for m in odom])
    np.testing.assert_allclose(position, np.column_stack([coords[:, :2], np.zeros(len(odom))]), rtol=0, atol=1e-12)
    yaw = np.array([_quaternion_yaw(m.pose.pose.orientation) for m in odom])
    np.testing.assert_allclose(_wrapped(yaw - coords[:, 2]), 0.0, atol=1e-12)
    assert abs(coords[-1, 2]) > 1e-3  # the heading moved: the check sees a turn
    twist = np.array([[m.twist.twist.linear.x, m.twist.twist.linear.y, m.twist.twist.angular.z] for m in odom])
    np.testing.assert_allclose(twist, v[:, :3], rtol=0, atol=1e-12)
    assert all(m.twist.twist.linear.z == m.twist.twist.angular.x == m.twist.twist.angular.y == 0.0 for m in odom)

    tf = [m.transforms for _, m in read_back["/tf"][2]]
    assert all(len(t) == 1 and (t[0].header.frame_id, t[0].child_frame_id) == ("odom", "base_footprint") for t in tf)
    tr = np.array([[t[0].transform.translation.x, t[0].transform.translation.y] for t in tf])
    np.testing.assert_allclose(tr, coords[:, :2], rtol=0, atol=1e-12)
    yaw = np.array([_quaternion_yaw(t[0].transform.rotation) for t in tf])
    np.testing.assert_allclose(_wrapped(yaw - coords[:, 2]), 0.0, atol=1e-12)


def test_the_commands_are_the_twist_of_the_commanded_wheel_rates_and_the_arm_rates(velocity_run, read_back):
    robot, nu_cmd = velocity_run.robot, velocity_run["nu_cmd"]
    drive = robot.drive
    r, b = drive.wheel_radius_m, drive.half_track_m
    wr, wl = nu_cmd[:, 0] * drive.forward_sign[0], nu_cmd[:, 1] * drive.forward_sign[1]  # forward-rolling rates
    cmd = [m for _, m in read_back["/cmd_vel"][2]]
    assert cmd[0].header.frame_id == "base_footprint"
    linear = np.array([m.twist.linear.x for m in cmd])
    angular = np.array([m.twist.angular.z for m in cmd])
    np.testing.assert_allclose(linear, r * (wr + wl) / 2, rtol=0, atol=1e-12)
    np.testing.assert_allclose(angular, r * (wr - wl) / (2 * b), rtol=0, atol=1e-12)
    assert np.abs(linear).max() > 1e-3 and np.abs(angular).max() > 1e-3
    assert all(m.twist.linear.y == m.twist.linear.z == m.twist.angular.x == m.twist.angular.y == 0 for m in cmd)

    arm = [m for _, m in read_back["/arm_forward_velocity_controller/commands"][2]]
    assert all(len(m.layout.dim) == 0 and m.layout.data_offset == 0 for m in arm)
    np.testing.assert_allclose([m.data for m in arm], nu_cmd[:, 2:], rtol=0, atol=1e-12)
    assert len(arm[0].data) == len(robot.arm_joint_names)


def test_the_end_effector_poses_and_paths_are_the_logged_ones(velocity_run, read_back):
    stamps = START_NS + np.rint(velocity_run.t * 1e9).astype(np.int64)
    for topic, path_topic, key in (("/mobman/ee_pose", PATHS[0], "ee"), ("/mobman/ee_target", PATHS[1], "ee_des")):
        points = velocity_run[key]
        assert points.shape[1] == 3
        poses = [m for _, m in read_back[topic][2]]
        [(_, path)] = read_back[path_topic][2]
        for stamped in (poses, list(path.poses)):
            assert all(p.header.frame_id == "odom" for p in stamped)
            xyz = np.array([[p.pose.position.x, p.pose.position.y, p.pose.position.z] for p in stamped])
            np.testing.assert_allclose(xyz, points, rtol=0, atol=1e-12, err_msg=topic)
            q = np.array(
                [
                    [p.pose.orientation.x, p.pose.orientation.y, p.pose.orientation.z, p.pose.orientation.w]
                    for p in stamped
                ]
            )
            np.testing.assert_array_equal(q, np.tile([0.0, 0.0, 0.0, 1.0], (len(stamped), 1)))
        np.testing.assert_array_equal([_stamp(p.header) for p in path.poses], stamps)
        assert path.header.frame_id == "odom"


def test_a_torque_run_has_no_commands_a_planar_end_effector_and_renamed_topics(torque_run, tmp_path):
    topics = BagTopics(odom="/robot/odom", ee_pose="/robot/ee", odom_frame="world", base_frame="base_link")
    summary = write_bag(torque_run, tmp_path / "paper.mcap", topics=topics)
    n = len(torque_run)
    assert "nu_cmd" not in torque_run.log
    expected = {t: 1 if t in PATHS else n for t in TYPES if t not in COMMANDS}
    expected["/robot/odom"], expected["/robot/ee"] = expected.pop("/odom"), expected.pop("/mobman/ee_pose")
    assert summary.message_counts == expected
    stamps = np.rint(torque_run.t * 1e9).astype(np.int64)  # start_ns = 0: times from the run's start
    assert stamps[0] == 0
    for name, read in READERS.items():
        bag = read(summary.path)
        assert {topic: count for topic, (_, count, _) in bag.items()} == expected, name
        odom = [m for _, m in bag["/robot/odom"][2]]
        assert (odom[0].header.frame_id, odom[0].child_frame_id) == ("world", "base_link")
        np.testing.assert_array_equal([_stamp(m.header) for m in odom], stamps)
        tf = bag["/tf"][2][-1][1].transforms[0]
        assert (tf.header.frame_id, tf.child_frame_id) == ("world", "base_link")
        ee = np.array([[m.pose.position.x, m.pose.position.y, m.pose.position.z] for _, m in bag["/robot/ee"][2]])
        np.testing.assert_allclose(ee, np.column_stack([torque_run["ee"], np.zeros(n)]), rtol=0, atol=1e-12)
        names = list(bag["/joint_states"][2][0][1].name)
        effort = np.array([m.effort for _, m in bag["/joint_states"][2]])
        for k, joint in enumerate(torque_run.robot.nu_joint_names):
            np.testing.assert_allclose(effort[:, names.index(joint)], torque_run["tau"][:, k], rtol=0, atol=1e-12)


def test_an_existing_file_is_not_overwritten(torque_run, tmp_path):
    path = tmp_path / "run.mcap"
    path.write_bytes(b"keep me")
    with pytest.raises(InputError, match=r"run\.mcap.* exists already"):
        write_bag(torque_run, path)
    assert path.read_bytes() == b"keep me"
    assert os.listdir(tmp_path) == ["run.mcap"]


def test_a_missing_or_unwritable_folder_is_refused(torque_run, tmp_path, monkeypatch):
    with pytest.raises(InputError, match=r"folder .*nowhere.* does not exist"):
        write_bag(torque_run, tmp_path / "nowhere" / "run.mcap")
    locked = tmp_path / "locked"
    locked.mkdir(mode=0o500)
    try:
        if os.access(locked, os.W_OK):  # running as root: permissions do not bind, so the check is told they do
            monkeypatch.setattr(os, "access", lambda *args, **kwargs: False)
        with pytest.raises(InputError, match=r"folder .*locked.* not writable"):
            write_bag(torque_run, locked / "run.mcap")
    finally:
        locked.chmod(0o700)
    assert os.listdir(locked) == []


def test_a_folder_that_refuses_the_bag_is_an_input_error(torque_run, tmp_path, monkeypatch):
    """A folder that turns out not to take new files (a permission os.access does not see): InputError too."""
    import tempfile

    def refuse(*args, **kwargs):
        raise PermissionError(13, "Permission denied")

    monkeypatch.setattr(tempfile, "mkdtemp", refuse)
    with pytest.raises(InputError, match="not writable: Permission denied"):
        write_bag(torque_run, tmp_path / "run.mcap")


@pytest.mark.parametrize("name", ["run", "run.bag", "run.db3", ".mcap"])
def test_a_path_that_is_not_an_mcap_file_is_refused(torque_run, tmp_path, name):
    with pytest.raises(InputError, match=r"must be a file name ending in '\.mcap'"):
        write_bag(torque_run, tmp_path / name)
    assert os.listdir(tmp_path) == []


def test_bad_runs_and_arguments_are_refused(torque_run, tmp_path):
    path = tmp_path / "run.mcap"
    with pytest.raises(InputError, match="no robot"):
        write_bag(SimulationResult(log=torque_run.log, info=torque_run.info), path)
    log = dict(torque_run.log)
    del log["v"]
    with pytest.raises(InputError, match=r"log has no \['v'\]"):
        write_bag(SimulationResult(log=log, robot=torque_run.robot), path)
    log = {**torque_run.log, "coords": torque_run["coords"][:, :3]}
    with pytest.raises(InputError, match="'coords' must have shape"):
        write_bag(SimulationResult(log=log, robot=torque_run.robot), path)
    empty = {k: a[:0] for k, a in torque_run.log.items()}
    with pytest.raises(InputError, match="no logged samples"):
        write_bag(SimulationResult(log=empty, robot=torque_run.robot), path)
    for start in (-1, 1.5, True, 2**31 * 10**9):
        with pytest.raises(InputError, match="start_ns"):
            write_bag(torque_run, path, start_ns=start)
    assert not path.exists()


@pytest.mark.parametrize(
    "kwargs",
    [{"odom": "odom"}, {"tf": "/tf/"}, {"cmd_vel": "/1cmd"}, {"odom_frame": "/odom"}, {"ee_path": "/tf"}],
)
def test_bad_topic_names_are_refused(kwargs):
    with pytest.raises(InputError, match="BagTopics"):
        BagTopics(**kwargs)
    with pytest.raises(InputError, match="must differ"):
        BagTopics(base_frame="odom")
    with pytest.raises(InputError, match="must be a topic"):
        BagTopics(joint_states="")


def test_without_rosbags_the_error_names_the_extra(torque_run, tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "rosbags.rosbag2", None)  # import rosbags.rosbag2 now raises ImportError
    with pytest.raises(DependencyError, match=r"pip install 'mobman\[ros2\]'") as caught:
        write_bag(torque_run, tmp_path / "run.mcap")
    assert isinstance(caught.value, MobmanError)
    assert os.listdir(tmp_path) == []


def test_mobman_run_writes_the_bag_and_refuses_an_existing_one_before_running(tmp_path, capsys):
    from rosbags.highlevel import AnyReader

    from mobman.cli.app import main

    bag = tmp_path / "run.mcap"
    args = ["run", "--robot", "tiago", "--duration", "0.2", "--rate", "100", "--actuation", "velocity", "--no-html",
            "--quiet", "--out", str(tmp_path / "out"), "--bag", str(bag)]  # fmt: skip
    assert main(args) == 0
    assert "bag: " in capsys.readouterr().out and bag.is_file()
    with AnyReader([bag]) as reader:
        assert {c.topic for c in reader.connections} >= {"/joint_states", "/odom", "/cmd_vel"}
    stamp = bag.stat().st_mtime_ns
    assert main(args) == 2  # refused before the run: no log written, the bag as it was
    assert "exists already" in capsys.readouterr().err
    assert bag.stat().st_mtime_ns == stamp


def test_a_run_that_held_the_hands_orientation_bags_its_orientations(tmp_path):
    """TIAGo with the tool axis level: /mobman/ee_pose and /mobman/ee_target (and their paths) carry the logged
    rotations of the hand and its target as quaternions (to 1e-12 once turned back into matrices)."""
    from mobman.ros2 import messages as m

    run = run_named("tiago", "circle", "full", duration_s=0.2, backend="python", orientation="level")
    back = _read_rosbags(write_bag(run, tmp_path / "oriented.mcap", start_ns=START_NS).path)
    for topic, path_topic, key in (("/mobman/ee_pose", PATHS[0], "ee_rotation"),
                                   ("/mobman/ee_target", PATHS[1], "ee_rotation_des")):  # fmt: skip
        [(_, path)] = back[path_topic][2]
        for stamped in ([msg for _, msg in back[topic][2]], list(path.poses)):
            rotations = np.array([m.rotation_of(p.pose.orientation) for p in stamped])
            np.testing.assert_allclose(rotations, run[key], atol=1e-12, err_msg=topic)
