"""A robot behind the public interface as the plant of mobman's run loop (``PlantSpec("robot", robot=...)``).

:class:`RobotPlant` makes any :class:`mobman.robot.Robot` look like one of mobman's plants to the full-mode loop, so
that its logs, metrics, warnings and records are those of any run: each period the loop reads the robot's state
(through :class:`mobman.robot.JointLayout`: the state by joint name into mobman's coordinates), computes the law, and
steps the plant, which writes the command by joint name and lets the robot advance one control period. A
velocity-interface robot closes its own drive loops: :class:`RateDrive` hands it the velocity law's rate commands as
they are, and the log's efforts are those the robot measured (NaN where it does not).
"""

from __future__ import annotations

import numpy as np

from mobman._types import FloatArray
from mobman.control.velocity import VelocityCoordinationLaw
from mobman.control.velocity_qp import LimitedVelocityLaw
from mobman.core.dynamics import ReducedDynamics
from mobman.core.outputs import OutputMap
from mobman.paths import PathSample
from mobman.robot.interface import Robot
from mobman.robot.joints import JointLayout
from mobman.sim.actuation import VelocityControlOutput


class RobotPlant:
    """A :class:`mobman.robot.Robot` as a :class:`mobman.sim.plants.Plant` of the full-mode loop.

    :meth:`step` takes the velocity law's rate commands (order of nu) for a velocity-interface robot, the efforts for a
    torque-interface one (:attr:`takes_rates` says which); :meth:`reset` starts a robot that can be reset (a
    ``reset()`` method, as :class:`mobman.sim.simulated_robot.SimulatedRobot` has), and otherwise leaves it where it
    is.
    """

    backend = "robot"

    def __init__(self, robot: Robot, dynamics: ReducedDynamics):
        self.robot = robot
        self.dynamics = dynamics
        self.layout = JointLayout(dynamics.robot)
        self.takes_rates = robot.interface == "velocity"
        self.configuration = dynamics.robot.configuration_unchecked
        self._base_from_wheels = dynamics.constraints.base_from_wheels
        self._nu: FloatArray = np.zeros(dynamics.robot.n_nu)
        self.efforts: FloatArray = np.full(dynamics.robot.n_nu, np.nan)
        self.stamp_s = 0.0

    def describe(self) -> str:
        """What the robot is, for the run's record."""
        return f"{type(self.robot).__name__} behind mobman's {self.robot.interface} interface"

    def reset(self, coords: FloatArray, nu: FloatArray) -> None:
        """Reset a robot that can be (``coords`` and ``nu`` are the spec's start; a robot starts where it is)."""
        reset = getattr(self.robot, "reset", None)
        if callable(reset):
            reset()

    def state(self) -> tuple[FloatArray, FloatArray]:
        """The robot's measured state in mobman's coordinates; its efforts and stamp kept for the log."""
        measured = self.robot.read()
        coords, nu = self.layout.coordinates(measured)
        self._nu, self.stamp_s = nu, measured.stamp_s
        at = self.layout.indices(measured.joint_names)[1]
        self.efforts = np.full(len(nu), np.nan) if measured.efforts is None else measured.efforts[at]
        return coords, nu

    def base_twist(self) -> FloatArray:
        """The twist of the measured wheel rates (the robot's own slip is not seen) [m/s, m/s, rad/s]."""
        twist: FloatArray = self._base_from_wheels @ self._nu[:2]
        return twist

    def step(self, command: FloatArray, dt: float, substeps: int) -> bool:
        """Send ``command`` (rates or efforts, order of nu) by joint name and let the robot advance ``dt`` [s]."""
        stamp = self.stamp_s
        layout = self.layout
        sent = layout.rate_command(command, stamp) if self.takes_rates else layout.effort_command(command, stamp)
        self.robot.write(sent)
        self.robot.advance(dt)
        return True  # the next state() is checked: a RobotState is finite, or refused


class RateDrive:
    """The velocity law's rate commands as they are, for a robot that closes its own drive loops.

    The output's efforts are the robot's measured ones (``plant.efforts``). A robot that says it came back after a
    gap (a ``take_resumed()`` that returns True, as :class:`mobman.ros2.nodes.Ros2Robot` has) has the law take up
    from its measured rates (:meth:`mobman.control.velocity_qp.LimitedVelocityLaw.resume`).
    """

    mode = "velocity"

    def __init__(self, law: LimitedVelocityLaw | VelocityCoordinationLaw, plant: RobotPlant):
        self.law = law
        self.outputs: OutputMap = law.outputs
        self._plant = plant

    def reset(self) -> None:
        """Start a run: reset the law."""
        self.law.reset()

    def compute(self, q: FloatArray, nu: FloatArray, target: PathSample, coords: FloatArray) -> VelocityControlOutput:
        """The law's rate command at the measured state, and the efforts the robot measured."""
        take_resumed = getattr(self._plant.robot, "take_resumed", None)
        if take_resumed is not None and take_resumed():  # the robot came back after a gap: from its measured rates
            self.law.resume(nu)
        cmd = self.law.compute(q, nu, target, coords)
        return VelocityControlOutput(self._plant.efforts, cmd.nu_cmd, cmd.outputs, cmd.sigma_min, cmd.damped,
                                     cmd.relaxation)  # fmt: skip
