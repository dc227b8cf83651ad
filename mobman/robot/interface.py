"""The robot as a real one is commanded: a measured state by joint name in, a command by joint name out.

A :class:`Robot` is any plant behind one small protocol, simulated or real:

* :meth:`Robot.read` gives the :class:`RobotState` measured now: each joint's position, velocity and (if the robot
  measures it) effort by name, as a ``sensor_msgs/JointState`` carries them, the platform's pose (x, y, yaw) from its
  odometry or localization, and the time stamp of the measurement;
* :meth:`Robot.write` takes a :class:`RateCommand` (the base twist, as ``diff_drive_controller`` takes it, and the
  arm's joint rates by name) or, where the robot has them, an :class:`EffortCommand` (each joint's effort by name,
  wheels included);
* :meth:`Robot.advance` lets one control period pass: a simulated robot integrates it, a real one waits for it.

:class:`mobman.robot.joints.JointLayout` turns a state into mobman's coordinates and a command of mobman's laws into
names and back. mobman's own plants are robots of this kind (:class:`mobman.sim.simulated_robot.SimulatedRobot`);
:class:`mobman.sim.spec.PlantSpec` takes any one (``PlantSpec("robot", robot=...)``) and the run loop, logs, metrics
and warnings work with it as with mobman's plants.

Units: m and rad for positions, m/s and rad/s for rates, N and N m for efforts, s for times.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal, Protocol, runtime_checkable

import numpy as np

from mobman._types import FloatArray
from mobman._validation import finite_array, finite_float
from mobman.errors import InputError

#: What a robot takes: joint rates and a base twist ("velocity"), or joint efforts ("torque").
Interface = Literal["velocity", "torque"]
INTERFACES: tuple[str, ...] = ("velocity", "torque")


def _names(field: str, names: object) -> tuple[str, ...]:
    """``names`` as a tuple of distinct non-empty strings, else an InputError naming ``field``."""
    if isinstance(names, str) or not all(isinstance(n, str) and n for n in names):  # type: ignore[attr-defined]
        raise InputError(f"{field} must be a sequence of non-empty joint names, got {names!r}")
    out: tuple[str, ...] = tuple(names)  # type: ignore[arg-type]
    if len(set(out)) != len(out):
        raise InputError(f"{field} names a joint twice: {sorted({n for n in out if out.count(n) > 1})}")
    return out


def _per_joint(field: str, values: object, n: int) -> FloatArray:
    """``values`` as a finite float vector of ``n`` entries (one per joint name)."""
    return finite_array(field, values, (n,))


@dataclass(frozen=True)
class RobotState:
    """One measurement of the robot, as its drivers publish it.

    Attributes:
        stamp_s: when it was measured, on the robot's clock [s].
        joint_names: the joints measured (any order, any superset of the joints mobman needs).
        positions: each joint's position [m or rad].
        velocities: each joint's rate [m/s or rad/s].
        base_pose: the platform's (x [m], y [m], yaw [rad]) in the odometry (or map) frame.
        efforts: each joint's effort [N or N m], or None when the robot does not measure them.
    """

    stamp_s: float
    joint_names: tuple[str, ...]
    positions: FloatArray
    velocities: FloatArray
    base_pose: FloatArray
    efforts: FloatArray | None = None

    def __post_init__(self) -> None:
        finite_float("stamp_s", self.stamp_s)
        names = _names("joint_names", self.joint_names)
        object.__setattr__(self, "joint_names", names)
        object.__setattr__(self, "positions", _per_joint("positions", self.positions, len(names)))
        object.__setattr__(self, "velocities", _per_joint("velocities", self.velocities, len(names)))
        object.__setattr__(self, "base_pose", finite_array("base_pose", self.base_pose, (3,)))
        if self.efforts is not None:
            object.__setattr__(self, "efforts", _per_joint("efforts", self.efforts, len(names)))


@dataclass(frozen=True)
class RateCommand:
    """A velocity-interface command: the base twist and the other joints' rates.

    Attributes:
        stamp_s: when it was computed, on the clock of the state it answers [s].
        linear_m_s: the platform's forward speed, of the axle midpoint [m/s] (``cmd_vel.linear.x``).
        angular_rad_s: its yaw rate [rad/s] (``cmd_vel.angular.z``).
        joint_names: the joints commanded by rate (the arm's, and a torso's).
        velocities: their rates [m/s or rad/s].
    """

    stamp_s: float
    linear_m_s: float
    angular_rad_s: float
    joint_names: tuple[str, ...]
    velocities: FloatArray

    def __post_init__(self) -> None:
        finite_float("stamp_s", self.stamp_s)
        finite_float("linear_m_s", self.linear_m_s)
        finite_float("angular_rad_s", self.angular_rad_s)
        names = _names("joint_names", self.joint_names)
        object.__setattr__(self, "joint_names", names)
        object.__setattr__(self, "velocities", _per_joint("velocities", self.velocities, len(names)))


@dataclass(frozen=True)
class EffortCommand:
    """A torque-interface command: each actuated joint's effort, the wheels' included.

    Attributes:
        stamp_s: when it was computed [s].
        joint_names: the joints commanded.
        efforts: their efforts [N or N m].
    """

    stamp_s: float
    joint_names: tuple[str, ...]
    efforts: FloatArray

    def __post_init__(self) -> None:
        finite_float("stamp_s", self.stamp_s)
        names = _names("joint_names", self.joint_names)
        object.__setattr__(self, "joint_names", names)
        object.__setattr__(self, "efforts", _per_joint("efforts", self.efforts, len(names)))


Command = RateCommand | EffortCommand


@runtime_checkable
class Robot(Protocol):
    """A plant behind mobman's public robot interface (module docstring)."""

    #: "velocity" (takes :class:`RateCommand`) or "torque" (takes :class:`EffortCommand`).
    interface: Interface

    def read(self) -> RobotState:
        """The state measured now."""
        ...

    def write(self, command: Command) -> None:
        """Send ``command``; the robot follows it until the next one (or its own timeout)."""
        ...

    def advance(self, dt_s: float) -> None:
        """Let ``dt_s`` [s] pass: a simulated robot integrates them, a real one waits."""
        ...


def check_robot(robot: object) -> Robot:
    """``robot`` if it implements :class:`Robot`, else an InputError naming what it lacks."""
    missing = [name for name in ("interface", "read", "write", "advance") if not hasattr(robot, name)]
    if missing:
        raise InputError(
            f"a robot behind mobman's interface needs {', '.join(missing)} (mobman.robot.Robot); "
            f"{type(robot).__name__} has not"
        )
    interface = robot.interface  # type: ignore[attr-defined]
    if interface not in INTERFACES:
        raise InputError(f"a robot's interface must be one of {INTERFACES}, got {interface!r}")
    return robot  # type: ignore[return-value]


def zero_rates(names: tuple[str, ...], stamp_s: float) -> RateCommand:
    """The command that stops a velocity-interface robot: no twist, every joint in ``names`` at rest."""
    return RateCommand(stamp_s, 0.0, 0.0, names, np.zeros(len(names)))
