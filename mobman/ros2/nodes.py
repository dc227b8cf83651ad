"""mobman's two ROS 2 nodes: the controller, and a simulated robot on the topics a TIAGo has.

* :func:`run_controller` (``mobman ros2 control``): mobman's velocity law on a robot it reaches only through ROS 2
  topics (:class:`Ros2Robot`, a :class:`mobman.robot.Robot`): it subscribes the joint states and the odometry, takes
  the end-effector targets from its own path (publishing each on ``ee_target``) or from the ``ee_target`` topic, and
  publishes the base twist as ``diff_drive_controller`` takes it (geometry_msgs/TwistStamped) and the joint rates as
  each forward velocity controller takes them (std_msgs/Float64MultiArray, in its joints' order). It answers each new
  state at once, and it stops the robot (a zero twist and zero rates) and says so when its state is older than
  ``state_timeout_s`` or its targets from the topic older than ``target_timeout_s``; it takes up again when they
  come back (a restarted robot is picked up).
* :func:`run_sim` (``mobman ros2 sim``): :class:`mobman.sim.simulated_robot.SimulatedRobot` (MuJoCo with TIAGo's
  drives and the emulated base controller) in real time, publishing ``/joint_states``, the odometry and ``/tf``
  every command period and taking the commands above; commands older than ``command_timeout_s`` stop it, and it
  says so. It keeps the truth: the end effector's true error against each target the controller published, matched
  by stamp, and the latency of each base command (sent, by its stamp, to received: both on this machine's clock).

Commands are stamped when they are sent (the wall clock, as ROS's ``now()``); states with the simulated time.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin

from mobman import se2
from mobman._types import FloatArray
from mobman.core.dynamics import ReducedDynamics
from mobman.core.orientation import OrientationSample
from mobman.core.outputs import OutputMap, end_effector
from mobman.errors import InputError
from mobman.paths import PathSample, PathSource
from mobman.robot.interface import RateCommand, RobotState
from mobman.robot.joints import JointLayout
from mobman.ros2 import messages as m
from mobman.ros2.config import Ros2Config
from mobman.ros2.dds import Bus
from mobman.sim.actuation import ActuationOptions
from mobman.sim.results import SimulationResult
from mobman.sim.spec import PlantSpec, RunSpec

Log = Callable[[str], None]


#: How long the controller waits for the odometry of a joint state it has [s] (the simulated robot sends both at once).
ODOMETRY_GRACE_S = 0.003


class Ros2Robot:
    """A robot reached through ROS 2 topics, behind mobman's robot interface (the controller's side)."""

    interface = "velocity"

    def __init__(self, config: Ros2Config, layout: JointLayout, *, log: Log = print):
        config.check_robot(layout.rate_joints, layout.robot.name)
        self.config, self.layout, self.log = config, layout, log
        self.bus = bus = Bus(config)
        self.joint_states = bus.reader(config.joint_states, m.JointState)
        self.odom = bus.reader(config.odom, m.Odometry)
        self.targets = bus.reader(config.ee_target, m.PoseStamped)
        self.cmd_vel = bus.writer(config.cmd_vel, m.TwistStamped)
        self.target_writer = bus.writer(config.ee_target, m.PoseStamped)
        self.controllers = [(bus.writer(c.topic, m.Float64MultiArray), c.joints) for c in config.rate_controllers]
        self._wait = bus.waiter([self.joint_states, self.odom])
        self._used_stamp = -math.inf
        self._stale = False
        self.resumed = False
        self.stops = 0

    def _take(self) -> None:
        self.joint_states.take()
        self.odom.take()

    def _fresh(self) -> bool:
        timeout = self.config.state_timeout_s
        return (self.joint_states.latest is not None and self.odom.latest is not None
                and self.joint_states.age_s() <= timeout and self.odom.age_s() <= timeout)  # fmt: skip

    def wait_for_state(self) -> None:
        """Until the robot's state is fresh; meanwhile a robot seen before is told to stop, and that is said once."""
        self._take()
        while not self._fresh():
            seen = self.joint_states.latest is not None  # (a robot never seen is not commanded)
            if not self._stale and seen:
                self.log(f"no state from the robot for more than {self.config.state_timeout_s:g} s: stopping it "
                         "(zero twist and rates) until it is back")  # fmt: skip
                self.stops += 1
            self._stale = True
            if seen:
                self.stop()
            self._wait(0.005)
            self._take()
        if self._stale and self.stops:
            self.log("the robot's state is back: taking up from its measured rates")
            self.resumed = True
        self._stale = False

    def read(self) -> RobotState:
        """The latest joint state and odometry as a RobotState (waits, the robot stopped, while they are stale)."""
        self.wait_for_state()
        js, odom = self.joint_states.latest, self.odom.latest
        assert js is not None and odom is not None
        pose = odom.pose.pose
        q = pose.orientation
        yaw = se2.quaternion_yaw((q.w, q.x, q.y, q.z))
        efforts = np.asarray(js.effort, dtype=float) if len(js.effort) == len(js.name) else None
        stamp = m.seconds(js.header.stamp)
        self._used_stamp = stamp
        return RobotState(stamp, tuple(js.name), np.asarray(js.position, dtype=float),
                          np.asarray(js.velocity, dtype=float), np.array([pose.position.x, pose.position.y, yaw]),
                          efforts)  # fmt: skip

    @property
    def stamp_s(self) -> float:
        """The stamp of the state read last [s] (the robot's clock)."""
        return self._used_stamp

    def take_resumed(self) -> bool:
        """Whether the robot came back since the last call (the law then takes up from its measured rates)."""
        resumed, self.resumed = self.resumed, False
        return resumed

    def write(self, command: RateCommand) -> None:
        """Publish ``command``: the twist on ``cmd_vel``, each rate controller's joints in its order."""
        self.cmd_vel.write(m.twist_stamped(m.stamp(time.time()), command.linear_m_s, command.angular_rad_s))
        rates = dict(zip(command.joint_names, command.velocities))
        for writer, joints in self.controllers:
            writer.write(m.float64_array([rates.get(j, 0.0) for j in joints]))

    def stop(self) -> None:
        """Publish a zero twist and zero rates."""
        self.write(RateCommand(0.0, 0.0, 0.0, (), np.zeros(0)))

    def _new_state(self) -> bool:
        """Whether a joint state other than the one read has come (a restarted robot's stamps start again)."""
        js = self.joint_states.latest
        return js is not None and m.seconds(js.header.stamp) != self._used_stamp

    def _odometry_with_it(self) -> bool:
        """Whether the odometry came with the latest joint state: the same stamp, or taken after it."""
        js, odom = self.joint_states.latest, self.odom.latest
        if js is None or odom is None:
            return False
        same = m.seconds(odom.header.stamp) == m.seconds(js.header.stamp)
        return same or self.odom.received_s >= self.joint_states.received_s

    def advance(self, dt_s: float) -> None:
        """Until the robot's next joint state arrives (at most the state timeout), and its odometry.

        The odometry is waited for :data:`ODOMETRY_GRACE_S` at most (a robot may publish it at a lower rate: then the
        latest one).
        """
        deadline = time.monotonic() + self.config.state_timeout_s
        self._take()
        while not self._new_state() and (left := deadline - time.monotonic()) > 0:
            self._wait(min(left, 0.01))
            self._take()
        grace = time.monotonic() + ODOMETRY_GRACE_S
        while self._new_state() and not self._odometry_with_it() and (left := grace - time.monotonic()) > 0:
            self._wait(left)
            self._take()

    def publish_target(self, stamp_s: float, position: FloatArray, rotation: FloatArray | None = None) -> None:
        """The target tracked for the state of ``stamp_s`` [s] on ``ee_target``, with its orientation (or none)."""
        self.target_writer.write(m.point_pose(m.stamp(max(0.0, stamp_s)), position, rotation=rotation))


class PublishedPath:
    """A path that publishes each sample it gives as the target of the robot's latest state."""

    def __init__(self, path: PathSource, robot: Ros2Robot):
        self.path, self.robot = path, robot

    def sample(self, t: float) -> PathSample:
        """The path's sample at ``t`` [s], published as the target of the state the robot read last."""
        target = self.path.sample(t)
        rotation = None if target.orientation is None else target.orientation.rotation
        self.robot.publish_target(self.robot.stamp_s, target.position, rotation)
        return target


class TopicPath:
    """The end-effector targets of the ``ee_target`` topic (geometry_msgs/PoseStamped), as a path.

    The velocity is the difference of the last two targets over their stamps; the acceleration zero. With
    ``oriented`` (a law holding the hand's orientation) the poses' orientations are the target orientations, their
    angular velocity log3(R_k R_{k-1}^T) / (t_k - t_{k-1}) (world axes), their angular acceleration zero. Targets older
    than ``target_timeout_s`` stop the robot (said once) until new ones come.
    """

    def __init__(self, robot: Ros2Robot, dims: int, *, oriented: bool = False):
        self.robot, self.dims, self.oriented = robot, dims, oriented
        self._previous: tuple[float, FloatArray, FloatArray | None] | None = None
        self._last: tuple[float, FloatArray, FloatArray | None] | None = None

    def _take(self) -> None:
        for message in self.robot.targets.take():
            p = message.pose.position
            rotation = m.rotation_of(message.pose.orientation) if self.oriented else None
            self._previous, self._last = self._last, (m.seconds(message.header.stamp),
                                                      np.array([p.x, p.y, p.z])[: self.dims], rotation)  # fmt: skip

    def sample(self, t: float) -> PathSample:
        """The latest target (``t`` is not used: the topic's targets are the path), or a stop until one comes."""
        robot = self.robot
        self._take()
        said = False
        while self._last is None or robot.targets.age_s() > robot.config.target_timeout_s:
            if not said:
                robot.log(f"no end-effector target for more than {robot.config.target_timeout_s:g} s: stopping the "
                          "robot until targets come")  # fmt: skip
                said = True
            robot.stop()
            time.sleep(0.01)
            self._take()
        if said:
            robot.log("targets again: tracking")
            robot.resumed = True
        assert self._last is not None
        stamp, position, rotation = self._last
        velocity, angular = np.zeros(self.dims), np.zeros(3)
        if self._previous is not None and stamp > self._previous[0]:
            dt = stamp - self._previous[0]
            velocity = (position - self._previous[1]) / dt
            if rotation is not None and self._previous[2] is not None:
                angular = np.asarray(pin.log3(rotation @ self._previous[2].T), dtype=float) / dt
        orientation = None if rotation is None else OrientationSample(rotation, angular, np.zeros(3))
        return PathSample(position, velocity, np.zeros(self.dims), orientation)


def run_controller(
    spec: RunSpec,
    config: Ros2Config,
    *,
    targets_from_topic: bool = False,
    path_from: Callable[[FloatArray, FloatArray], PathSource] | None = None,
    log: Log = print,
) -> SimulationResult:
    """mobman's velocity law on the robot of ``config``'s topics, for ``spec``'s duration at its control rate.

    ``spec``: a full-mode run whose robot, law, path, base profile and options (duration, control rate: the law's
    period) are the controller's; its plant is replaced by the robot on the topics. ``path_from``: the path made from
    where the end effector is when the robot is found [m] and the hand's rotation then (world axes; for a law holding
    the hand's orientation, the path's target orientations start from it), replacing ``spec``'s, which starts at the
    start posture's;
    ``targets_from_topic``: the targets are the ``ee_target`` topic's instead. The log is the controller's view: the
    state it measured and the commands it sent. With ``spec``'s planner (:mod:`mobman.planning`) the plans are made
    in their thread while the law goes on (it never waits for one), the hand's future extrapolated at constant
    velocity (the targets are published as they are given), and ``log`` gets the planner's line at the end.
    """
    from mobman.sim.simulation import build

    layout = JointLayout(spec.robot)
    robot = Ros2Robot(config, layout, log=log)
    log(f"waiting for the robot's state on {config.joint_states} and {config.odom} (domain {config.domain_id}) ...")
    robot.wait_for_state()
    log("robot found: controlling")
    dims = spec.ee_dims()
    path = spec.path
    oriented = spec.law.orientation is not None
    if path_from is not None:  # the path starts at the hand, wherever the robot is
        coords = layout.coordinates(robot.read())[0]
        hand = _hand(spec).evaluate(spec.robot.configuration(coords), np.zeros(spec.robot.nv))
        assert hand.hand is not None  # the map gives the hand's motion
        path = path_from(hand.y[:dims], hand.hand.rotation)
    path = TopicPath(robot, dims, oriented=oriented) if targets_from_topic else PublishedPath(path, robot)
    controller_spec = spec.replace(
        path=path, plant=PlantSpec("robot", robot=robot),
        actuation=ActuationOptions(mode="velocity", base_profile=spec.actuation.base_profile,
                                   velocity_gains=spec.actuation.velocity_gains, drives=spec.actuation.drives),
    )  # fmt: skip
    try:
        sim = build(controller_spec)
        result = sim.run()
        if sim.planner is not None:  # what its plans could not keep, and how late they came
            log(sim.planner.line())
        return result
    finally:
        for _ in range(3):
            robot.stop()  # the robot is left at rest


@dataclass(frozen=True)
class SimReport:
    """What the simulated robot measured of a run.

    Attributes:
        duration_s: simulated time [s].
        commands: base commands received.
        stops: times the watchdog stopped the robot for want of commands.
        ee_rms_m: the end effector's true RMS error against the controller's targets after ``settle_s`` [m] (None:
            no targets).
        settle_s: the transient left out [s].
        latency_us: (p50, p99, max) of the base commands' latency, sent to received [us] (None: no commands).
        overruns: periods the simulation finished late (it could not keep real time).
        truth: t [s], coords, nu of every period.
        interrupted: whether it was stopped (Ctrl-C, SIGTERM) before its duration.
        slowest_at_s: the simulated time [s] at which the slowest command arrived.
    """

    duration_s: float
    commands: int
    stops: int
    ee_rms_m: float | None
    settle_s: float
    latency_us: tuple[float, float, float] | None
    overruns: int
    truth: dict[str, FloatArray]
    interrupted: bool = False
    slowest_at_s: float | None = None

    def line(self) -> str:
        """One line for the terminal."""
        ee = (
            "no targets"
            if self.ee_rms_m is None
            else f"true end-effector RMS after {self.settle_s:g} s {self.ee_rms_m:.3e} m"
        )
        lat = (
            ""
            if self.latency_us is None
            else (
                f"; command latency p50 {self.latency_us[0]:.0f} us, p99 "
                f"{self.latency_us[1]:.0f} us, max {self.latency_us[2]:.0f} us"
            )
        )
        return (f"simulated {self.duration_s:.2f} s: {self.commands} base commands, {self.stops} stops for want of "
                f"commands, {self.overruns} late periods; {ee}{lat}")  # fmt: skip


def run_sim(
    spec: RunSpec, config: Ros2Config, *, duration_s: float, settle_s: float = 2.0, log: Log = print
) -> SimReport:
    """The simulated robot of ``spec`` on ``config``'s topics, in real time for ``duration_s`` [s] (module docstring).

    ``spec``: a full-mode velocity-interface run (its plant, drives, base profile, sensing; ``command_period``: the
    periods between two published states, the base controller's update).
    """
    from mobman.sim.simulated_robot import SimulatedRobot

    if spec.actuation.mode != "velocity":
        raise InputError("the simulated ROS 2 robot takes the velocity interface: give actuation mode 'velocity'")
    robot = SimulatedRobot(spec, command_timeout_s=config.command_timeout_s)
    layout = robot.layout
    config.check_robot(layout.rate_joints, spec.robot.name)
    bus = Bus(config)
    cmd_vel = bus.reader(config.cmd_vel, m.TwistStamped)
    rates = [(bus.reader(c.topic, m.Float64MultiArray), c.joints) for c in config.rate_controllers]
    targets = bus.reader(config.ee_target, m.PoseStamped)
    joint_states = bus.writer(config.joint_states, m.JointState)
    odom = bus.writer(config.odom, m.Odometry)
    tf = bus.writer("/tf", m.TFMessage)
    period = spec.options.dt_s * spec.actuation.command_period
    arm = dict.fromkeys(layout.rate_joints, 0.0)
    twist = (0.0, 0.0)
    latencies: list[float] = []
    arrivals: list[float] = []  # the simulated time of each
    stamped_targets: dict[int, FloatArray] = {}
    stops = overruns = commands = 0
    stopped = False
    new = False
    wait = bus.waiter([cmd_vel, targets, *(reader for reader, _ in rates)])

    def take() -> None:  # the commands and targets come: each base command's latency at its arrival
        nonlocal twist, commands, new
        for message in cmd_vel.take():
            twist = (message.twist.linear.x, message.twist.angular.z)
            latencies.append(time.time() - m.seconds(message.header.stamp))
            arrivals.append(robot.t_s)
            commands += 1
            new = True
        for reader, joints in rates:
            for rate_message in reader.take():
                arm.update(zip(joints, rate_message.data))
                new = True
        for target in targets.take():
            p = target.pose.position
            stamped_targets[round(m.seconds(target.header.stamp) / period)] = np.array([p.x, p.y, p.z])

    start = time.monotonic()
    k = 0
    log(f"simulating {spec.robot.name} on {config.joint_states}, {config.odom}, {config.cmd_vel} "
        f"(domain {config.domain_id}) every {period * 1e3:g} ms for {duration_s:g} s")  # fmt: skip
    interrupted = False
    try:
        while robot.t_s < duration_s - 1e-9:
            take()
            if new:
                new = False
                robot.write(RateCommand(robot.t_s, twist[0], twist[1], tuple(arm), np.array(list(arm.values()))))
            robot.advance(period)
            if robot.stopped != stopped:
                stopped = robot.stopped
                stops += stopped
                timeout = config.command_timeout_s
                said = f"no command for more than {timeout:g} s: stopping" if stopped else "commands again: moving"
                log(f"t = {robot.t_s:.2f} s: {said}")
            _publish_state(robot.read(), layout, joint_states, odom, tf)
            k += 1
            deadline = start + k * period
            if time.monotonic() - deadline > period:
                overruns += 1
            while (left := deadline - time.monotonic()) > 0:  # real time: wait for the next period, taking what comes
                wait(left)
                take()
    except KeyboardInterrupt:  # Ctrl-C, or SIGTERM on the command line: the report of what ran
        interrupted = True
        log(f"interrupted at t = {robot.t_s:.2f} s")
    truth = robot.truth()
    return SimReport(robot.t_s, commands, stops, _true_rms(spec, truth, stamped_targets, period, settle_s), settle_s,
                     _percentiles(latencies), overruns, truth, interrupted,
                     arrivals[int(np.argmax(latencies))] if latencies else None)  # fmt: skip


def _publish_state(state: RobotState, layout: JointLayout, joint_states: Any, odom: Any, tf: Any) -> None:
    """The state as a TIAGo's drivers publish it: JointState, Odometry (pose in odom, twist in base_footprint), tf."""
    when = m.stamp(state.stamp_s)
    joint_states.write(m.joint_state(when, state.joint_names, state.positions, state.velocities,
                                     () if state.efforts is None else state.efforts))  # fmt: skip
    v, omega = layout.twist_from_wheels @ layout.coordinates(state)[1][:2]
    odom.write(m.odometry(when, state.base_pose, (v, 0.0, omega)))
    tf.write(m.tf_message(when, state.base_pose))


def _true_rms(
    spec: RunSpec, truth: dict[str, FloatArray], targets: dict[int, FloatArray], period: float, settle_s: float
) -> float | None:
    """The true end effector's RMS error against the targets, each matched to the truth at its stamp, after settle_s."""
    dims = spec.ee_dims()
    robot = spec.robot
    outputs = _hand(spec)
    index = {round(t / period): i for i, t in enumerate(truth["t"])}
    errors = []
    for tick, target in targets.items():
        i = index.get(tick)
        if i is None or truth["t"][i] < settle_s:
            continue
        ee = outputs.positions(robot.configuration(truth["coords"][i]))[:dims]
        errors.append(float(np.sum((ee - target[:dims]) ** 2)))
    return float(np.sqrt(np.mean(errors))) if errors else None


def _hand(spec: RunSpec) -> OutputMap:
    """The end effector of ``spec``'s robot as an output map: its position [m] in the task's dims, its rotation."""
    robot = spec.robot
    return OutputMap(robot, [end_effector(robot, dims=spec.ee_dims())], ReducedDynamics(robot, "full").S,
                     hand_motion=True)  # fmt: skip


def _percentiles(latencies_s: list[float]) -> tuple[float, float, float] | None:
    if not latencies_s:
        return None
    us = 1e6 * np.array(latencies_s)
    return float(np.percentile(us, 50)), float(np.percentile(us, 99)), float(us.max())
