"""Where a robot's ROS 2 interface lives: topics, the arm controllers' joint order, QoS, the domain, the timeouts.

A YAML file (``urdf/tiago_ros2.yaml`` is TIAGo's) gives :class:`Ros2Config`::

    domain_id: 0
    topics: {joint_states: /joint_states, odom: /mobile_base_controller/odom,
             cmd_vel: /mobile_base_controller/cmd_vel, ee_target: /mobman/ee_target}
    rate_controllers:            # each a forward velocity controller: a Float64MultiArray in its joints' order
      - {topic: /arm_forward_velocity_controller/commands, joints: [arm_1_joint, ..., arm_7_joint]}
    qos: {reliability: reliable, depth: 10}
    state_timeout_s: 0.1         # the controller stops the robot when its state is older
    target_timeout_s: 0.5        # ... or when its targets (from the ee_target topic) are
    command_timeout_s: 0.5       # the simulated robot stops when its commands are older

Topic names are ROS 2 names (``/a/b``); on the DDS wire each becomes ``rt/a/b``
(:data:`mobman.ros2.messages.TOPIC_PREFIX`).
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from mobman._validation import finite_float
from mobman.description.yaml_source import read_yaml
from mobman.errors import InputError

_TOPIC = re.compile(r"^/[A-Za-z][A-Za-z0-9_]*(/[A-Za-z][A-Za-z0-9_]*)*$")
#: The QoS reliabilities a topic may have (ROS 2's "reliable" default, or "best_effort" as for sensor data).
RELIABILITIES = ("reliable", "best_effort")


def _topic(where: str, name: object) -> str:
    if not isinstance(name, str) or not _TOPIC.match(name):
        raise InputError(f"{where} must be a ROS 2 topic name such as '/joint_states', got {name!r}")
    return name


@dataclass(frozen=True)
class RateController:
    """A forward velocity controller: its command topic (std_msgs/Float64MultiArray) and its joints, in order."""

    topic: str
    joints: tuple[str, ...]

    def __post_init__(self) -> None:
        _topic("a rate controller's topic", self.topic)
        if not self.joints or not all(isinstance(j, str) and j for j in self.joints):
            raise InputError(f"the rate controller {self.topic} needs its joints' names, got {self.joints!r}")


@dataclass(frozen=True)
class Ros2Config:
    """A robot's ROS 2 interface (module docstring).

    Attributes:
        domain_id: the DDS domain (ROS_DOMAIN_ID), 0 to 232.
        joint_states: the sensor_msgs/JointState topic.
        odom: the nav_msgs/Odometry topic (the base's pose and twist).
        cmd_vel: the base controller's geometry_msgs/TwistStamped command topic.
        ee_target: the end-effector targets (geometry_msgs/PoseStamped), when the path comes from a topic; the
            controller also publishes the target it tracks there when it makes the path itself.
        rate_controllers: the forward velocity controllers, each with its joints in its order.
        reliability: "reliable" or "best_effort", for every topic.
        depth: the keep-last history depth.
        state_timeout_s: the controller stops the robot when its state is older than this [s].
        target_timeout_s: ... or its targets from ``ee_target`` are [s].
        command_timeout_s: the simulated robot stops when its commands are older than this [s].
        source: where the configuration came from.
    """

    domain_id: int = 0
    joint_states: str = "/joint_states"
    odom: str = "/mobile_base_controller/odom"
    cmd_vel: str = "/mobile_base_controller/cmd_vel"
    ee_target: str = "/mobman/ee_target"
    rate_controllers: tuple[RateController, ...] = field(default_factory=tuple)
    reliability: str = "reliable"
    depth: int = 10
    state_timeout_s: float = 0.1
    target_timeout_s: float = 0.5
    command_timeout_s: float = 0.5
    source: str = ""

    def __post_init__(self) -> None:
        if not isinstance(self.domain_id, int) or isinstance(self.domain_id, bool) or not 0 <= self.domain_id <= 232:
            raise InputError(f"domain_id must be an integer 0 to 232, got {self.domain_id!r}")
        for name in ("joint_states", "odom", "cmd_vel", "ee_target"):
            _topic(name, getattr(self, name))
        if self.reliability not in RELIABILITIES:
            raise InputError(f"qos reliability must be one of {RELIABILITIES}, got {self.reliability!r}")
        if not isinstance(self.depth, int) or isinstance(self.depth, bool) or self.depth < 1:
            raise InputError(f"qos depth must be an integer >= 1, got {self.depth!r}")
        for name in ("state_timeout_s", "target_timeout_s", "command_timeout_s"):
            finite_float(name, getattr(self, name), positive=True)
        topics = [self.joint_states, self.odom, self.cmd_vel, self.ee_target, *(c.topic for c in self.rate_controllers)]
        if len(set(topics)) != len(topics):
            raise InputError(f"a topic is named twice: {sorted({t for t in topics if topics.count(t) > 1})}")
        joints = [j for c in self.rate_controllers for j in c.joints]
        if len(set(joints)) != len(joints):
            raise InputError("a joint is in two rate controllers")

    def rate_joints(self) -> tuple[str, ...]:
        """Every joint the rate controllers command, in their order."""
        return tuple(j for c in self.rate_controllers for j in c.joints)

    def check_robot(self, rate_joints: tuple[str, ...], robot_name: str) -> None:
        """The rate controllers command exactly the joints ``rate_joints`` that mobman's law commands by rate."""
        given = set(self.rate_joints())
        if given != set(rate_joints):
            missing, extra = sorted(set(rate_joints) - given), sorted(given - set(rate_joints))
            raise InputError(
                f"the ROS 2 configuration {self.source or ''} does not fit {robot_name}: its rate controllers "
                f"{'lack ' + ', '.join(missing) if missing else ''}{'; ' if missing and extra else ''}"
                f"{'name ' + ', '.join(extra) + ' (not joints of its law)' if extra else ''}"
            )


def ros2_config_from_data(data: Any, where: str = "the ROS 2 configuration") -> Ros2Config:
    """A :class:`Ros2Config` from its YAML mapping (module docstring)."""
    if not isinstance(data, dict):
        raise InputError(f"{where} must be a mapping, got {type(data).__name__}")
    known = {"domain_id", "topics", "rate_controllers", "qos", "state_timeout_s", "target_timeout_s",
             "command_timeout_s"}  # fmt: skip
    unknown = sorted(set(data) - known)
    if unknown:
        raise InputError(f"{where} has unknown keys {unknown}; it takes {sorted(known)}")
    topics = data.get("topics", {}) or {}
    if not isinstance(topics, dict) or set(topics) - {"joint_states", "odom", "cmd_vel", "ee_target"}:
        raise InputError(f"{where}: topics takes joint_states, odom, cmd_vel and ee_target, got {topics!r}")
    controllers = []
    for entry in data.get("rate_controllers", []) or []:
        if not isinstance(entry, dict) or set(entry) != {"topic", "joints"} or not isinstance(entry["joints"], list):
            raise InputError(f"{where}: each rate controller is {{topic: /name, joints: [names]}}, got {entry!r}")
        controllers.append(RateController(entry["topic"], tuple(entry["joints"])))
    qos = data.get("qos", {}) or {}
    if not isinstance(qos, dict) or set(qos) - {"reliability", "depth"}:
        raise InputError(f"{where}: qos takes reliability and depth, got {qos!r}")
    timeouts = {k: data[k] for k in ("state_timeout_s", "target_timeout_s", "command_timeout_s") if k in data}
    return Ros2Config(domain_id=data.get("domain_id", 0), **topics, rate_controllers=tuple(controllers), **qos,
                      **timeouts, source=where)  # fmt: skip


def load_ros2_config(path: str | Path) -> Ros2Config:
    """The :class:`Ros2Config` of a YAML file."""
    return ros2_config_from_data(read_yaml(path, "the ROS 2 configuration"), str(path))


def tiago_ros2_config() -> Ros2Config:
    """TIAGo's: ``urdf/tiago_ros2.yaml`` (its ros2_control topics; arm and torso by forward velocity controllers)."""
    from mobman.description.robots import urdf_directory

    return load_ros2_config(urdf_directory() / "tiago_ros2.yaml")
