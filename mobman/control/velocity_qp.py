"""The velocity-level law under limits: the rate command closest to what the velocity law asks.

The velocity law (:class:`mobman.control.velocity.VelocityCoordinationLaw`) gives the rate command nu* with
Phi nu* = [v_e; v_r] (and the posture in the null space). Under the robot's limits the law takes instead, each
control period, the solution of

    min_nu  W_e |Phi_e (nu - nu*)|^2 + W_r |Phi_r (nu - nu*)|^2 + W_u |nu - nu*|^2
    s.t.    -(1 - m) nud_max <= nu <= (1 - m) nud_max                         command rates
            k (q_min - q) <= nu <= k (q_max - q)                               command positions (barrier)
            twist T nu[:2] inside the base controller's profile after the last command      twist (optional)
            J_d S nu >= -k (d + T J_d S nu_now - d_m)                           clearances (optional)

the QP of :class:`mobman.control.constrained.LimitedInput` with the unknown the rate command: Phi_e (nu - nu*) is the
end effector's commanded velocity not delivered [m/s], and the weights W_e >> W_r >> W_u (those of
:class:`mobman.control.constrained.LimitOptions`) keep the torque law's priorities: the end effector first, then Pr,
then the posture. The rows are the providers :mod:`mobman.control.rows.command_rates`,
:mod:`mobman.control.rows.command_positions`, :mod:`mobman.control.rows.twist` and
:mod:`mobman.control.rows.command_clearances`. Around obstacles Pr's target is moved as the torque law moves it
(C3, C4 of :mod:`mobman.control.detour`: delta, delta' of :func:`mobman.control.detour.pr_detour`), here as a
velocity: Pr's commanded velocity gains g delta + delta', g the gain of Pr's error in v_r (K_r for "seed", 2 K_r for
"arm_leads"). T is the drives' lag, m at least their step overshoot's share (both set by the drive,
:func:`mobman.sim.actuation.make_drive`). When nu* meets every row it is sent as it is, and the error dynamics of the
velocity law hold (e_e' = -K_e e_e); otherwise the relaxation is recorded per sample
(:class:`mobman.control.constrained.Relaxation`, its "m_s2" fields then in m/s) and the arm_leads integral is held,
as when the unconstrained law's command was scaled.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from mobman._types import FloatArray
from mobman.control.clearance import ClearanceOptions
from mobman.control.constrained import LimitedInput, LimitOptions, Relaxation
from mobman.control.decoupling import pr_input_shift
from mobman.control.detour import Detour, detour_of, pr_detour
from mobman.control.plan_tracking import planned_rate_shift
from mobman.control.rows.base import RowProvider, RowState
from mobman.control.rows.command_accelerations import CommandAccelerationRows
from mobman.control.rows.command_clearances import CommandClearanceRows
from mobman.control.rows.command_positions import CommandPositionRows
from mobman.control.rows.command_rates import CommandRateRows
from mobman.control.rows.twist import TwistRows
from mobman.control.velocity import VelocityCommand, VelocityCoordinationLaw
from mobman.core.distances.model import DistanceModel
from mobman.description.base_profile import BaseProfile
from mobman.description.limits import RobotLimits
from mobman.errors import InputError
from mobman.paths import PathSample


def _no_inertia() -> FloatArray:
    raise AssertionError("the velocity-level rows need no inertia")


class LimitedVelocityLaw:
    """:class:`mobman.control.velocity.VelocityCoordinationLaw` under the robot's limits and its base profile.

    Args:
        law: the unconstrained velocity law (built without limits).
        limits: the robot's limits (joint rates and positions of nu).
        profile: the base controller's profile (:mod:`mobman.description.base_profile`); None: no twist rows.
        options: the QP's weights, rate margin, barrier rate and position margin.
        distances: the distances to keep (obstacles and self pairs), as clearance rows and through Pr's detour;
            None: none.
        clearance: the clearance rows' margins and barrier rates (default :class:`ClearanceOptions`).
        clearance_lag_s: how long the drives take to follow a new command [s], counted against each pair's headroom
            (:mod:`mobman.control.rows.command_clearances`).
        extra_rows: further row providers on the rate command, stacked after these.

    Attributes:
        law, limits, profile, options: as given.
        rows: the row providers, in the QP's order.
        qp: the QP (:class:`mobman.control.constrained.LimitedInput`).
        twist: the twist rows (None without a profile).
        outputs, robot, dims, dt_s: the law's.
    """

    interface = "velocity"

    def __init__(
        self,
        law: VelocityCoordinationLaw,
        limits: RobotLimits,
        *,
        profile: BaseProfile | None = None,
        options: LimitOptions | None = None,
        distances: DistanceModel | None = None,
        clearance: ClearanceOptions | None = None,
        clearance_lag_s: float = 0.0,
        extra_rows: Sequence[RowProvider] = (),
        accelerations: FloatArray | None = None,
    ):
        if law.velocity_limits is not None:
            raise InputError("the limited velocity law takes the velocity law built without limits (limits=None)")
        if not isinstance(limits, RobotLimits):
            raise InputError(f"limits must be a mobman.description.limits.RobotLimits, got {limits!r}")
        if profile is not None and not isinstance(profile, BaseProfile):
            raise InputError(f"profile must be a mobman.description.base_profile.BaseProfile, got {profile!r}")
        robot = law.robot
        if tuple(limits.joints.joint_names) != robot.nu_joint_names:
            raise InputError(
                f"the limits are for joints {list(limits.joints.joint_names)}, the robot's nu is "
                f"{list(robot.nu_joint_names)}"
            )
        self.law, self.limits, self.profile = law, limits, profile
        self.options = o = options or LimitOptions()
        self.outputs, self.robot, self.dims, self.dt_s = law.outputs, robot, law.dims, law.dt_s
        self.twist = (
            None
            if profile is None
            else TwistRows(profile, law.twist_from_wheels, robot.n_nu, dt_s=law.dt_s, interface="velocity")
        )
        rows: list[RowProvider] = [
            CommandRateRows(limits, margin=o.rate_margin),
            CommandPositionRows(
                robot, limits, rate=o.position_rate, margin=o.position_margin, accelerations=accelerations
            ),  # fmt: skip
        ]
        self.accelerations = None if accelerations is None else CommandAccelerationRows(accelerations, dt_s=law.dt_s)
        if self.accelerations is not None:
            rows.append(self.accelerations)
        if self.twist is not None:
            rows.append(self.twist)
        self.clearance = clearance or ClearanceOptions()
        if distances is not None:
            limits_v_w = None if profile is None else profile.deceleration_limits()
            braking = None if limits_v_w is None else (limits_v_w, np.linalg.inv(law.twist_from_wheels))
            rows.append(CommandClearanceRows(distances, law.dynamics.S, self.clearance, clearance_lag_s, accelerations,
                                             braking))  # fmt: skip
        rows.extend(extra_rows)
        self.detour: Detour | None = detour_of(distances, law.outputs, self.clearance)
        self.rows = tuple(rows)
        self.qp = LimitedInput(
            self.rows, n_nu=robot.n_nu, ee_dims=law.dims, options=o, orientation_rows=law.orientation_rows
        )
        self._zeros = np.zeros(robot.n_nu)

    def reset(self) -> None:
        """Start a run: the law's integral, the twist rows' last command (the robot at rest)."""
        self.law.reset()
        if self.twist is not None:
            self.twist.reset()
        if self.accelerations is not None:
            self.accelerations.reset()

    def resume(self, nu_cmd: FloatArray) -> None:
        """Take up after commands were lost: the rates the drives last had, ``nu_cmd``, as the last command sent.

        The twist and acceleration rows then step from what the robot does, not from the law's lost commands (a law
        reads them from the robot's controllers when it reconnects).
        """
        if self.twist is not None:
            self.twist.accept(self.law.twist_from_wheels.dot(nu_cmd[:2]))
        if self.accelerations is not None:
            self.accelerations.accept(nu_cmd)

    def compute(self, q: FloatArray, nu: FloatArray, target: PathSample, coords: FloatArray) -> VelocityCommand:
        """The command at state (q, nu) for the path sample ``target`` (module docstring).

        Its relaxation is :attr:`mobman.control.velocity.VelocityCommand.relaxation`.
        """
        law = self.law
        free = law.command(q, nu, target, coords, law.pr_integral)
        if target.platform is None:
            wanted, moved = self._detour(free)
        else:  # a plan leads Pr (P6 of mobman.control.plan_tracking); the detour is off
            wanted, moved = free.nu_cmd + planned_rate_shift(law, free, target.platform), 0.0
        state = RowState(q, nu, coords, wanted, self._zeros, _no_inertia)
        nu_cmd, relaxation = self.qp.solve(state, free.outputs.phi)
        if moved:
            relaxation = Relaxation(True, *relaxation[1:5], moved, *relaxation[6:])
        law.advance(free, not relaxation.limited and target.platform is None)
        twist = law.twist_from_wheels.dot(nu_cmd[:2])
        if self.twist is not None:
            self.twist.accept(twist)
        if self.accelerations is not None:
            self.accelerations.accept(nu_cmd)
        if not relaxation.limited and target.platform is None:  # the free command itself
            return free._replace(relaxation=relaxation)
        return VelocityCommand(nu_cmd, twist, free.output_velocity, free.outputs, free.sigma_min, free.damped, 1.0,
                               relaxation)  # fmt: skip

    def _detour(self, free: VelocityCommand) -> tuple[FloatArray, float]:
        """(nu* on Pr's moved target, |delta| [m]): unchanged while no obstacle is within the detour radius."""
        if self.detour is None:
            return free.nu_cmd, 0.0
        out = free.outputs
        delta, delta_rate = pr_detour(out.y[:2], out.y_dot[:2], self.detour)
        size = math.hypot(delta[0], delta[1])
        if size == 0.0:
            return free.nu_cmd, 0.0
        shift = self.law.pr_error_gain_per_s * delta + delta_rate
        return free.nu_cmd + pr_input_shift(self.law.solver, out.phi, self.dims, shift), size


__all__ = ["LimitedVelocityLaw", "Relaxation"]
