"""mobman's ROS 2 nodes in separate processes on loopback: the closed loop, and peers killed and restarted.

The simulated robot is MuJoCo's TIAGo with its drives and the emulated base controller (``mobman ros2 sim``); the
controller (``mobman ros2 control``) reaches it only through DDS topics. Each test takes its own DDS domain.
"""

from __future__ import annotations

import json
import os
import signal
import time

import numpy as np
import pytest

pytest.importorskip("cyclonedds")
pytest.importorskip("mujoco")

from mobman.ros2.launch import NodeProcess  # noqa: E402 (after the skips)


@pytest.fixture
def domain():
    return str(120 + os.getpid() % 100)


def _finish(sim: NodeProcess, control: NodeProcess, timeout_s: float, *, sim_too: bool = False) -> None:
    """Wait for the controller (and with ``sim_too`` the robot) to exit 0, kill both either way, and fail on a
    traceback in either's output."""
    try:
        assert control.finish(timeout_s) == 0, "\n".join(control.lines)
        if sim_too:
            assert sim.finish(timeout_s) == 0, "\n".join(sim.lines)
    finally:
        sim.kill()
        control.kill()
    assert not any("Traceback" in line for line in sim.lines + control.lines), "\n".join(control.lines)


@pytest.mark.realtime
def test_the_loop_through_the_middleware_tracks_as_in_one_process(tmp_path, domain):
    """TIAGo's circle at 0.3 m/s, the law at 100 Hz over the topics: the true end-effector error after 2 s within 1.5
    times that of the same run in one process (its law, drives and base controller the same, without the topics)."""
    sim = NodeProcess("sim", "--duration", "9", "--domain", domain, "--out", str(tmp_path / "sim"), cwd=tmp_path)
    control = NodeProcess("control", "--duration", "5", "--domain", domain, "--out", str(tmp_path / "control"),
                   cwd=tmp_path)  # fmt: skip
    _finish(sim, control, 60, sim_too=True)
    report = json.loads((tmp_path / "sim" / "ros2_sim.json").read_text())

    from mobman.sim.simulation import simulate
    from mobman.studies.ros2 import tiago_velocity_spec

    in_process = simulate(tiago_velocity_spec("circle", speed_m_s=0.3, duration_s=5.0, command_period=10))
    late = in_process["t"][::10] >= 2.0
    error = np.linalg.norm(in_process["ee"][::10] - in_process["ee_des"][::10], axis=1)[late]
    reference_rms = float(np.sqrt(np.mean(error**2)))
    assert report["ee_rms_m"] is not None and report["ee_rms_m"] < 1.5 * reference_rms, (report, reference_rms)
    assert report["commands"] >= 490  # one per 10 ms state for 5 s
    p50, p99, _ = report["latency_us"]
    assert p50 < 5000  # the loopback's latency is well below the 10 ms period


def test_killed_peers_stop_the_other_side_and_are_picked_up_again(tmp_path, domain):
    """kill -9 the simulated robot: the controller stops the robot and says so, and takes up when a new one comes;
    kill -9 the controller: the robot stops after its command timeout, says so, and moves again under a new one."""
    nodes = []

    def start(*args: str) -> NodeProcess:
        node = NodeProcess(*args, "--domain", domain, cwd=tmp_path)
        nodes.append(node)
        return node

    try:
        sim = start("sim", "--duration", "60")
        control = start("control", "--duration", "60")
        control.wait_for("robot found: controlling", 60)
        time.sleep(1.0)  # controlling
        sim.kill()
        assert control.wait_for("no state from the robot", 5) < 2.0
        sim = start("sim", "--duration", "60")
        control.wait_for("the robot's state is back", 60)
        control.kill()
        sim.wait_for("no command for more than 0.5 s: stopping", 5)
        control = start("control", "--duration", "1")
        sim.wait_for("commands again: moving", 60)
        assert control.finish(60) == 0
        sim.process.send_signal(signal.SIGTERM)
        assert sim.finish(30) == 130  # interrupted, in one line
    finally:
        for node in nodes:
            node.kill()
    output = [line for node in nodes for line in node.lines]
    assert not any("Traceback" in line for line in output), "\n".join(output)


def test_targets_from_a_topic_are_tracked_and_their_loss_stops_the_robot(tmp_path, domain):
    """Targets another node publishes (geometry_msgs/PoseStamped): tracked; when they stop, the controller stops the
    robot and says so; when they come again, it tracks again."""
    from mobman.ros2 import messages as m
    from mobman.ros2.config import tiago_ros2_config
    from mobman.ros2.dds import Bus
    from mobman.studies.scenarios import whole_body_setup

    config = tiago_ros2_config()
    bus = Bus(config.__class__(**{**config.__dict__, "domain_id": int(domain)}))
    writer = bus.writer(config.ee_target, m.PoseStamped)
    start = whole_body_setup("tiago").start_point()
    sim = NodeProcess("sim", "--duration", "60", "--domain", domain, cwd=tmp_path)
    control = NodeProcess("control", "--duration", "3", "--targets-from-topic", "--domain", domain, "--out",
                   str(tmp_path / "control"), cwd=tmp_path)  # fmt: skip

    began = time.monotonic()

    def publish(seconds: float) -> None:  # a target moving along x at 2 cm/s from the hand's start
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            t = time.monotonic()
            point = m.Point(float(start[0]) + 0.02 * (t - began), float(start[1]), float(start[2]))
            writer.write(m.PoseStamped(m.Header(m.stamp(t), "odom"), m.Pose(point)))
            time.sleep(0.01)

    try:
        publish(0.5)
        control.wait_for("robot found: controlling", 60)
        publish(1.5)
        assert control.wait_for("no end-effector target for more than 0.5 s", 5) < 2.0
        publish(4.0)
        control.wait_for("targets again: tracking", 1)
        assert control.finish(30) == 0
    finally:
        sim.kill()
        control.kill()
    assert not any("Traceback" in line for line in sim.lines + control.lines), "\n".join(control.lines)
    log = np.load(tmp_path / "control" / "ros2_control.npz")
    late = log["t"] >= log["t"][-1] - 0.5
    assert np.linalg.norm(log["ee"] - log["ee_des"], axis=1)[late].max() < 5e-3  # it tracks the published targets
    assert np.ptp(log["ee_des"][:, 0]) > 0.02  # which moved


class _Targets:
    """A target topic's reader stand-in: the messages given, taken once; age 0."""

    def __init__(self, messages):
        self.messages = list(messages)

    def take(self):
        out, self.messages = self.messages, []
        return out

    def age_s(self):
        return 0.0


class _TopicRobot:
    """What TopicPath asks of a Ros2Robot: its target reader and config."""

    def __init__(self, messages):
        from mobman.ros2.config import tiago_ros2_config

        self.targets, self.config = _Targets(messages), tiago_ros2_config()


def test_a_topic_path_of_a_law_holding_the_hand_takes_the_poses_orientations():
    """Oriented, the targets' orientations are the samples' (back from their quaternions to 1e-14), their angular
    velocity log3(R_1 R_0^T) over the stamps' difference; not oriented, no orientation; a zero quaternion is refused."""
    import pinocchio as pin

    from mobman.errors import InputError
    from mobman.ros2 import messages as m
    from mobman.ros2.nodes import TopicPath

    r0 = pin.exp3(np.array([0.2, -0.4, 1.0]))
    r1 = pin.exp3(np.array([0.0, 0.0, 0.05])) @ r0  # turned by 0.05 rad about z in 0.1 s
    poses = [m.point_pose(m.stamp(1.0), [1.0, 0.0, 0.8], rotation=r0),
             m.point_pose(m.stamp(1.1), [1.02, 0.0, 0.8], rotation=r1)]  # fmt: skip
    sample = TopicPath(_TopicRobot(poses), 3, oriented=True).sample(0.0)
    np.testing.assert_allclose(sample.position, [1.02, 0.0, 0.8])
    np.testing.assert_allclose(sample.velocity, [0.2, 0.0, 0.0], atol=1e-9)
    np.testing.assert_allclose(sample.orientation.rotation, r1, atol=1e-14)
    np.testing.assert_allclose(sample.orientation.angular_velocity_rad_s, [0.0, 0.0, 0.5], atol=1e-9)
    assert TopicPath(_TopicRobot(poses), 3).sample(0.0).orientation is None
    zero = m.PoseStamped(m.Header(m.stamp(1.0), "odom"), m.Pose(m.Point(1.0, 0.0, 0.8), m.Quaternion(0, 0, 0, 0)))
    with pytest.raises(InputError, match="not a unit quaternion"):
        TopicPath(_TopicRobot([zero]), 3, oriented=True).sample(0.0)


@pytest.mark.realtime
def test_a_level_hand_through_the_middleware(tmp_path, domain):
    """TIAGo's figure-eight at 0.3 m/s with the tool axis held up, the law at 100 Hz over the topics: the hand's tilt
    after 2 s, as the controller measured it, within 1 deg, and the targets it published carry the orientation."""
    sim = NodeProcess("sim", "--duration", "10", "--domain", domain, cwd=tmp_path)
    control = NodeProcess("control", "--duration", "5", "--path", "figure8", "--orientation", "level", "--domain",
                          domain, "--out", str(tmp_path / "control"), cwd=tmp_path)  # fmt: skip
    _finish(sim, control, 60)
    log = np.load(tmp_path / "control" / "ros2_control.npz")
    late = log["t"] >= 2.0
    assert np.degrees(log["orientation_error_rad"][late]).max() < 1.0
    assert np.linalg.norm(log["ee"] - log["ee_des"], axis=1)[late].max() < 5e-3


@pytest.mark.realtime
def test_the_planner_through_the_middleware_takes_tiago_through_the_gate(tmp_path, domain):
    """TIAGo's line through the gate of examples/world_gate.json, the law at 100 Hz over the topics led by the
    planner in its own thread (the hand's future extrapolated): every plan made, the footprint's clearance as the
    controller measured it above the margin (82 mm in the API's run), the end effector within 5 mm after 2 s."""
    world = os.path.join(os.path.dirname(__file__), "..", "examples", "world_gate.json")
    sim = NodeProcess("sim", "--duration", "15", "--domain", domain, cwd=tmp_path)
    control = NodeProcess("control", "--duration", "11", "--path", "line", "--planner", "--obstacles", world,
                          "--domain", domain, "--out", str(tmp_path / "control"), cwd=tmp_path)  # fmt: skip
    _finish(sim, control, 90)
    said = [line for line in control.lines if "planner:" in line]
    assert said and "(the hand's future: constant velocity)" in said[0] and " 0 failed" in said[0], said
    clearance = [line for line in control.lines if "clearance: platform" in line]
    assert clearance, "\n".join(control.lines)
    platform_m = float(clearance[0].split("clearance: platform ")[1].split(" m")[0].lstrip(">= "))
    assert platform_m > 0.05
    log = np.load(tmp_path / "control" / "ros2_control.npz")
    late = log["t"] >= 2.0
    assert np.linalg.norm(log["ee"] - log["ee_des"], axis=1)[late].max() < 5e-3
