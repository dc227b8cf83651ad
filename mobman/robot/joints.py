"""Joint names to mobman's coordinates and back: what a JointState-like message means to mobman's laws.

mobman's laws work in minimal coordinates ``coords`` (x, y, heading, then every other joint's value in Pinocchio's
velocity order) and independent rates ``nu`` (right wheel, left wheel, then the arm joints); a robot's drivers speak
by joint name in their own order, and its base takes a twist. :class:`JointLayout` is the one map between the two:

* :meth:`JointLayout.coordinates`: a :class:`mobman.robot.interface.RobotState` -> (coords, nu);
* :meth:`JointLayout.state`: (coords, nu) -> a RobotState (what a simulated robot publishes);
* :meth:`JointLayout.rate_command` / :meth:`JointLayout.command_rates`: the law's rate command nu_cmd <-> a
  :class:`mobman.robot.interface.RateCommand`, the wheels as the base twist (v, omega) = T (w_r, w_l) of
  :func:`mobman.control.velocity.twist_from_wheels` and back through T's inverse;
* :meth:`JointLayout.effort_command`: the torque law's efforts by name.
"""

from __future__ import annotations

import numpy as np

from mobman._types import FloatArray
from mobman.control.velocity import twist_from_wheels
from mobman.core.dynamics import ReducedDynamics
from mobman.core.model import MobileManipulator
from mobman.errors import InputError
from mobman.robot.interface import EffortCommand, RateCommand, RobotState


class JointLayout:
    """The joints of ``robot`` by name, and the base's twist from its wheel rates (module docstring).

    Attributes:
        robot: the robot.
        joint_names: the joints of ``coords[3:]``, in its order (Pinocchio's velocity order).
        rate_joints: the joints a :class:`RateCommand` names: the arm's (``robot.arm_joint_names``).
        wheel_joints: the right and the left wheel.
    """

    def __init__(self, robot: MobileManipulator):
        self.robot = robot
        model = robot.model
        by_index = sorted((model.joints[j].idx_v, model.names[j]) for j in range(2, model.njoints))
        self.joint_names: tuple[str, ...] = tuple(name for _, name in by_index)
        self.rate_joints: tuple[str, ...] = tuple(robot.arm_joint_names)
        self.wheel_joints = (robot.drive.right_joint, robot.drive.left_joint)
        self._nu_names = robot.nu_joint_names
        self._coord_of = {name: 3 + i for i, name in enumerate(self.joint_names)}
        self.twist_from_wheels: FloatArray = twist_from_wheels(ReducedDynamics(robot, "full"))
        self._wheels_from_twist = np.linalg.inv(self.twist_from_wheels)
        self._cache: tuple[tuple[str, ...], FloatArray, FloatArray] | None = None

    def indices(self, names: tuple[str, ...]) -> tuple[FloatArray, FloatArray]:
        """Where each joint of coords[3:] and each joint of nu sit in ``names`` (one lookup per order seen)."""
        cached = self._cache
        if cached is not None and cached[0] == names:
            return cached[1], cached[2]
        where = {name: i for i, name in enumerate(names)}
        missing = [name for name in self.joint_names if name not in where]
        if missing:
            raise InputError(
                f"the robot's state has no {', '.join(missing)}: a state for {self.robot.name} names every joint of "
                f"its model ({', '.join(self.joint_names)})"
            )
        coords = np.array([where[name] for name in self.joint_names], dtype=int)
        rates = np.array([where[name] for name in self._nu_names], dtype=int)
        self._cache = (names, coords, rates)
        return coords, rates

    def coordinates(self, state: RobotState) -> tuple[FloatArray, FloatArray]:
        """(coords, nu) of ``state``: the base pose, then every joint's position; the wheels' and arm's rates."""
        at_coords, at_rates = self.indices(state.joint_names)
        coords = np.empty(3 + len(self.joint_names))
        coords[:3] = state.base_pose
        coords[3:] = state.positions[at_coords]
        return coords, state.velocities[at_rates]

    def state(
        self, coords: FloatArray, nu: FloatArray, stamp_s: float, efforts: FloatArray | None = None
    ) -> RobotState:
        """The RobotState of (coords, nu) at ``stamp_s`` [s]; ``efforts`` in the order of nu (None: not measured).

        Joints outside nu (locked in the laws' model) are reported at rest.
        """
        velocities = np.zeros(len(self.joint_names))
        velocities[[self._coord_of[name] - 3 for name in self._nu_names]] = nu
        measured = None
        if efforts is not None:
            measured = np.zeros(len(self.joint_names))
            measured[[self._coord_of[name] - 3 for name in self._nu_names]] = efforts
        return RobotState(stamp_s, self.joint_names, coords[3:].copy(), velocities, coords[:3].copy(), measured)

    def rate_command(self, nu_cmd: FloatArray, stamp_s: float) -> RateCommand:
        """The law's rate command ``nu_cmd`` (order of nu) as a base twist and the arm's rates."""
        v, omega = self.twist_from_wheels @ nu_cmd[:2]
        return RateCommand(stamp_s, float(v), float(omega), self.rate_joints, np.array(nu_cmd[2:], dtype=float))

    def command_rates(self, command: RateCommand) -> FloatArray:
        """nu_cmd of ``command``: the wheel rates of its twist, then the arm joints' rates by name.

        A joint of the arm the command does not name keeps rate 0 (it is held); a name that is not an arm joint is
        refused.
        """
        nu_cmd = np.zeros(len(self._nu_names))
        nu_cmd[:2] = self._wheels_from_twist @ np.array([command.linear_m_s, command.angular_rad_s])
        arm = {name: 2 + i for i, name in enumerate(self.rate_joints)}
        unknown = [name for name in command.joint_names if name not in arm]
        if unknown:
            raise InputError(
                f"a rate command for {self.robot.name} names {', '.join(unknown)}, not among its rate-commanded "
                f"joints ({', '.join(self.rate_joints)})"
            )
        nu_cmd[[arm[name] for name in command.joint_names]] = command.velocities
        return nu_cmd

    def effort_command(self, tau: FloatArray, stamp_s: float) -> EffortCommand:
        """The torque law's efforts ``tau`` (order of nu) by joint name."""
        return EffortCommand(stamp_s, self._nu_names, np.array(tau, dtype=float))

    def command_efforts(self, command: EffortCommand) -> FloatArray:
        """tau (order of nu) of ``command``; a joint of nu it does not name gets 0, an unknown name is refused."""
        at = {name: i for i, name in enumerate(self._nu_names)}
        unknown = [name for name in command.joint_names if name not in at]
        if unknown:
            raise InputError(f"an effort command for {self.robot.name} names {', '.join(unknown)}, not among its "
                             f"actuated joints ({', '.join(self._nu_names)})")  # fmt: skip
        tau = np.zeros(len(self._nu_names))
        tau[[at[name] for name in command.joint_names]] = command.efforts
        return tau
