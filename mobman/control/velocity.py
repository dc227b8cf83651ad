"""The coordination law at velocity level: joint-rate and base-twist commands, as a stock robot accepts them.

A TIAGo-like robot takes velocity commands: a twist (v, omega) through its differential-drive base
controller and joint rates for its arm. This law commands those, from the same outputs and the same
decoupling matrix as the whole-body torque law (:mod:`mobman.control.whole_body`): y = [y_e; y_r]
(the end effector, 2 or 3 coordinates, then Pr, planar) with y' = Phi nu, Phi = J_h S (eq. 20).

    v_e    = yd_path + K_e (y_path - y_e)                                             [m/s]
    e_r    = y_e[:2] - y_r,   z = integral of e_r dt                                 [m], [m s]
    v_r    = f (v_e[:2] + K_r e_r) + (1 - f) (2 K_r e_r + K_r^2 z)                    [m/s]
    v_o    = c_o - K_o e_o                                      (with an orientation task) [1/s]
    nu_cmd = Phi^#W [v_e; v_r; v_o] + (I - Phi^#W Phi) nu_0,   nu_0 = [0, 0, K_n (q_pref - q_arm)]

e_o is the hand's orientation error on SO(3) and e_o' = Phi_o nu - c_o (:mod:`mobman.core.orientation`), so on a
robot that follows nu_cmd e_o' = -K_o e_o: each orientation row decays as exp(-K_o t).

f is the coordination's share of the end effector's command in Pr's
(:data:`mobman.control.whole_body.PR_FEEDFORWARD`). On a robot whose joints follow nu_cmd, y' = Phi
nu_cmd = [v_e; v_r] (not damped, not limited), so with e_e = y_path - y_e:

* the end effector: e_e' = -K_e e_e, e_e(t) = e_e(0) exp(-K_e t), for either coordination;
* ``"seed"`` (f = 1): Pr takes the end effector's commanded velocity as feedforward, as the seed's
  platform takes the path's acceleration: e_r' = -K_r e_r, e_r(t) = e_r(0) exp(-K_r t). The
  wheels carry the end effector.
* ``"arm_leads"`` (f = 0): Pr follows the end effector's motion through a PI on its own error, the
  integral of the torque law's a_r = Kd_r e_r' + Kp_r e_r with Kd_r = 2 K_r, Kp_r = K_r^2 (the
  integral state z starts at 0, so the platform starts from rest). Then
  e_r'' + 2 K_r e_r' + K_r^2 e_r = ydd_e, the torque law's arm_leads error dynamics: on a line at
  constant velocity V (e_e = 0) e_r(t) = (e_r(0) + (V - K_r e_r(0)) t) exp(-K_r t); on a curve Pr
  settles at the end effector's acceleration over K_r^2 behind it. The arm takes the transients
  and the fast components, the platform catches up.

Why not the measured end-effector velocity as Pr's feedforward for arm_leads (the term
(1 - f) yd_e, which looks like the torque law's Kd_r (yd_e - yd_r))? At velocity level it is a
feedforward, not a damping: v_r = yd_e + K_r e_r gives e_r' = -K_r e_r and y_r = y_e at every
frequency once the error has decayed, so the platform copies every motion of the end effector
and the arm never leads; on a robot that follows its commands yd_e = v_e and the law is the
seed's, one sample late. The torque law's arm_leads filters the end effector's motion through
(Kd_r s + Kp_r) / (s^2 + Kd_r s + Kp_r); the PI above is that filter at velocity level.

Defaults (:class:`VelocityGains`) put the poles where the torque law's default gains put them:
K_e = 10 1/s (Kp_e = 100, Kd_e = 20: s^2 + 20 s + 100 = (s + 10)^2), K_r = 2 1/s (the seed's
Kp_r = Kd_r = 4: (s + 2)^2, and the PI of arm_leads has exactly those gains, 2 K_r = K_r^2 = 4),
K_n = 2 1/s (posture Kp = Kd = 4, likewise).

The integral z advances by e_r dt_s at each :meth:`VelocityCoordinationLaw.compute` (one call per
control period dt_s), except on samples whose command was damped or scaled by the velocity limits
(the outputs did not get what was asked, so z would wind up). :meth:`VelocityCoordinationLaw.command`
is the same law for a given z, without state.

With ``limits`` (:class:`mobman.description.limits.RobotLimits`), nu_cmd is scaled by one factor
s = min(1, min_j vmax_j / abs(nu_cmd_j)) so no joint of nu exceeds its velocity limit: the joint-space
direction is kept, so Phi nu_cmd keeps its direction too and the outputs slow down along their
commanded paths (the tracking error then grows; the error dynamics above no longer hold).

The base's twist: a diff-drive base controller accepts (v, omega), the forward speed of P0 (the
axle midpoint) [m/s] and the yaw rate [rad/s], and turns them into wheel rates. With mobman's
wheel rates of nu (right, left) and forward signs s_r, s_l (:class:`mobman.core.model.DriveGeometry`,
+1 when a positive rate rolls the platform forward):

    v = r (s_r w_r + s_l w_l) / 2,   omega = r (s_r w_r - s_l w_l) / (2 b)

(b the half track; faster right wheel, positive omega: a left turn). mobman reads it from the rolling
constraints' G (:attr:`mobman.core.constraints.RollingConstraints.base_from_wheels`, the platform
frame's forward, lateral and yaw rates per wheel rate): v = G[0] w - a_y G[2] w, omega = G[2] w, with
(a_x, a_y) the axle midpoint in the platform frame (the origin for the paper robot and TIAGo).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from mobman._types import FloatArray
from mobman._validation import finite_array, finite_float
from mobman.control.decoupling import DecouplingSolver
from mobman.control.whole_body import (
    PR_FEEDFORWARD,
    Coordination,
    WholeBodyController,
    arm_coordinates,
    check_coordination,
    check_enough_inputs,
    coordination_outputs,
    null_space_solve,
    target_orientation,
)
from mobman.core.dynamics import ReducedDynamics
from mobman.core.model import MobileManipulator
from mobman.core.orientation import OrientationTask, orientation_rows
from mobman.core.outputs import OutputMap, OutputState, with_orientation
from mobman.description.limits import RobotLimits
from mobman.errors import InputError
from mobman.paths import PathSample

if TYPE_CHECKING:
    from mobman.control.constrained import Relaxation


@dataclass(frozen=True)
class VelocityGains:
    """Gains of the velocity-level coordination law (module docstring), each a rate [1/s].

    Attributes:
        end_effector_per_s: K_e, the end effector's error decays as exp(-K_e t) (> 0).
        reference_point_per_s: K_r, Pr's pole (seed: exp(-K_r t); arm_leads: a double pole) (> 0).
        posture_per_s: K_n, the null-space rate towards the preferred posture (>= 0; 0 turns it off).
        orientation_per_s: K_o, the hand's orientation error decays as exp(-K_o t) (> 0; with an orientation task).
    """

    end_effector_per_s: float = 10.0
    reference_point_per_s: float = 2.0
    posture_per_s: float = 2.0
    orientation_per_s: float = 10.0

    def __post_init__(self) -> None:
        finite_float("end_effector_per_s", self.end_effector_per_s, positive=True)
        finite_float("reference_point_per_s", self.reference_point_per_s, positive=True)
        finite_float("posture_per_s", self.posture_per_s, nonnegative=True)
        finite_float("orientation_per_s", self.orientation_per_s, positive=True)


class VelocityCommand(NamedTuple):
    """What the velocity law commands at one sample (a named tuple: built once per control period).

    Attributes:
        nu_cmd: joint rates (right wheel, left wheel, arm joints) [rad/s] or [m/s], (n_nu,).
        twist: (v [m/s], omega [rad/s]) of the platform, the base controller's command (module docstring).
        output_velocity: the commanded [v_e; v_r] [m/s] (then v_o [1/s] with an orientation task), before any
            velocity-limit scaling.
        outputs: the output state the law used.
        sigma_min: smallest singular value of Phi.
        damped: whether damped least squares was used.
        scale: the velocity-limit factor s in (0, 1] applied to nu_cmd (1: no limit binds).
        relaxation: what the limited velocity law's QP changed (:mod:`mobman.control.velocity_qp`); None for this
            law.
    """

    nu_cmd: FloatArray
    twist: FloatArray
    output_velocity: FloatArray
    outputs: OutputState
    sigma_min: float
    damped: bool
    scale: float
    relaxation: Relaxation | None = None


def twist_from_wheels(dynamics: ReducedDynamics) -> FloatArray:
    """T, (2, 2): (v of P0 [m/s], omega [rad/s]) = T (w_r, w_l), from the rolling constraints' G.

    See the module docstring; equal to [[r s_r / 2, r s_l / 2], [r s_r / (2 b), -r s_l / (2 b)]].
    """
    g = dynamics.constraints.base_from_wheels
    a_y = dynamics.robot.drive.axle_midpoint_m[1]
    return np.array([g[0] - a_y * g[2], g[2]])


class VelocityCoordinationLaw:
    """The velocity-level coordination law of the module docstring on a full-mode model.

    Args:
        dynamics: the model, ``ReducedDynamics(robot, "full")``.
        reference_point_m: Pr (x, y) in the platform frame [m].
        ee_dims: 2 (planar end-effector position) or 3.
        gains: :class:`VelocityGains`.
        preferred_arm_q: the posture held in the null space (rad or m per arm joint; default 0).
        weight: W of the weighted least-norm inverse, (n_nu, n_nu) SPD (default I).
        coordination: "arm_leads" (default) or "seed" (module docstring).
        damping_threshold: eps of the damped least squares (:class:`DecouplingSolver`), as the torque law's.
        dt_s: the control period [s], the step of the arm_leads integral.
        limits: the robot's limits; their joint velocities scale the command (module docstring). None: none.
        orientation: the hand's orientation task (:class:`mobman.core.orientation.OrientationTask`), or None.
    """

    interface = "velocity"

    def __init__(
        self,
        dynamics: ReducedDynamics,
        reference_point_m: ArrayLike,
        *,
        ee_dims: int,
        gains: VelocityGains | None = None,
        preferred_arm_q: ArrayLike | None = None,
        weight: ArrayLike | None = None,
        coordination: Coordination = "arm_leads",
        damping_threshold: float = 1e-2,
        dt_s: float = 1e-3,
        limits: RobotLimits | None = None,
        orientation: OrientationTask | None = None,
    ):
        check_coordination(dynamics, coordination)
        if orientation is not None and ee_dims != 3:
            raise InputError("an orientation task needs the spatial end-effector position (ee_dims 3)")
        outputs = coordination_outputs(dynamics, reference_point_m, ee_dims, hand_motion=orientation is not None)
        solver = DecouplingSolver(dynamics.robot.n_nu, weight=weight, damping_threshold=damping_threshold)
        self._assemble(dynamics, outputs, solver, coordination, preferred_arm_q, gains, dt_s, limits, orientation)

    @classmethod
    def from_controller(
        cls,
        controller: WholeBodyController,
        *,
        gains: VelocityGains | None = None,
        dt_s: float = 1e-3,
        limits: RobotLimits | None = None,
    ) -> VelocityCoordinationLaw:
        """The velocity law on the torque law's parts; only the gains are the velocity law's.

        The parts: its model, output map (Pr, end effector), decoupling solver (weight, damping), preferred posture,
        coordination and orientation task.
        """
        law = cls.__new__(cls)
        law._assemble(
            controller.dynamics,
            controller.outputs,
            controller.solver,
            controller.coordination,
            controller.preferred_arm_q,
            gains,
            dt_s,
            limits,
            controller.orientation,
        )
        return law

    def _assemble(
        self,
        dynamics: ReducedDynamics,
        outputs: OutputMap,
        solver: DecouplingSolver,
        coordination: Coordination,
        preferred_arm_q: ArrayLike | None,
        gains: VelocityGains | None,
        dt_s: float,
        limits: RobotLimits | None,
        orientation: OrientationTask | None = None,
    ) -> None:
        robot = dynamics.robot
        self.orientation = orientation
        self.orientation_rows = 0 if orientation is None else orientation.rows
        self.dynamics, self.robot, self.outputs, self.solver = dynamics, robot, outputs, solver
        self.coordination: Coordination = coordination
        self._f = PR_FEEDFORWARD[coordination]
        self.gains = gains or VelocityGains()
        self.dims = outputs.outputs[0].dims
        self.dt_s = finite_float("dt_s", dt_s, positive=True)
        self.preferred_arm_q = (
            np.zeros(robot.n_arm)
            if preferred_arm_q is None
            else finite_array("preferred_arm_q", preferred_arm_q, (robot.n_arm,))
        )
        self._arm_v = arm_coordinates(robot)
        check_enough_inputs(robot, outputs.dim, orientation)
        self.redundant = robot.n_nu > outputs.dim + self.orientation_rows
        self.twist_from_wheels = twist_from_wheels(dynamics)
        self.velocity_limits = _velocity_limits(robot, limits)
        self.pr_integral = np.zeros(2)

    @property
    def pr_error_gain_per_s(self) -> float:
        """The gain of Pr's error e_r in v_r: f K_r + (1 - f) 2 K_r [1/s].

        K_r for "seed", 2 K_r for "arm_leads" (module docstring).
        """
        k_r = self.gains.reference_point_per_s
        return self._f * k_r + (1.0 - self._f) * 2.0 * k_r

    def reset(self) -> None:
        """Zero the state: the arm_leads integral z of Pr's error [m s]."""
        self.pr_integral = np.zeros(2)

    def resume(self, nu_cmd: FloatArray) -> None:
        """Take up after lost commands (``nu_cmd``: the rates the drives last had): nothing to do, no row holds them."""

    def compute(self, q: FloatArray, nu: FloatArray, target: PathSample, coords: FloatArray) -> VelocityCommand:
        """The command at state (q, nu) for the path sample ``target``; then the arm_leads integral advances.

        ``coords``: the same configuration in minimal coordinates. The arm_leads integral advances by one control period
        (module docstring).
        """
        cmd = self.command(q, nu, target, coords, self.pr_integral)
        self.advance(cmd, cmd.scale == 1.0)
        return cmd

    def advance(self, cmd: VelocityCommand, delivered: bool) -> None:
        """Advance the arm_leads integral z by e_r dt_s after ``cmd`` (module docstring).

        It is held when the outputs did not get what was asked (``delivered`` False: a limit changed the command) or
        the solve was damped.
        """
        if self._f < 1.0 and delivered and not cmd.damped:
            y = cmd.outputs.y
            self.pr_integral = self.pr_integral + self.dt_s * (y[:2] - y[self.dims : self.dims + 2])

    def command(
        self, q: FloatArray, nu: FloatArray, target: PathSample, coords: FloatArray, pr_integral: ArrayLike
    ) -> VelocityCommand:
        """The law of the module docstring for a given integral z (``pr_integral``, (2,) [m s]), without state.

        ``nu`` (the measured joint rates) gives only the reported output velocities y'; the command
        depends on the configuration, the target and z.
        """
        out = self.outputs.evaluate(q, self.dynamics.S.dot(nu))
        w = self.output_velocity(target, out.y, pr_integral)
        if self.orientation is not None:
            assert out.hand is not None  # the map was built with hand_motion
            rows = orientation_rows(self.orientation, out.hand, target_orientation(self.orientation, target))
            out = with_orientation(out, rows)
            w = np.concatenate((w, rows.target_rate - self.gains.orientation_per_s * rows.error))
        if self.redundant:
            nu_0 = self.gains.posture_per_s * (self.preferred_arm_q - coords[self._arm_v])
            nu_cmd, sigma_min, damped = null_space_solve(self.solver, out.phi, w, nu_0)
        else:
            nu_cmd, sigma_min, damped = self.solver(out.phi, w)
        scale = self._limit_scale(nu_cmd)
        if scale < 1.0:
            nu_cmd = scale * nu_cmd
        return VelocityCommand(nu_cmd, self.twist_from_wheels.dot(nu_cmd[:2]), w, out, sigma_min, damped, scale)

    def output_velocity(self, target: PathSample, y: FloatArray, pr_integral: ArrayLike) -> FloatArray:
        """[v_e; v_r] of the module docstring [m/s] for outputs ``y`` (the points') and the integral z [m s]."""
        d = self.dims
        if target.position.shape != (d,) or target.velocity.shape != (d,):
            raise InputError(f"the path sample must have {d} coordinates, got {target.position.shape}")
        z0, z1 = (float(v) for v in np.asarray(pr_integral, dtype=float))
        g = self.gains
        k_e, k_r, f = g.end_effector_per_s, g.reference_point_per_s, self._f
        yl, pos, vel = y.tolist(), target.position.tolist(), target.velocity.tolist()  # floats: 3x faster here
        v_e = [vel[i] + k_e * (pos[i] - yl[i]) for i in range(d)]
        e_r = (yl[0] - yl[d], yl[1] - yl[d + 1])
        v_r = [
            f * (v_e[i] + k_r * e_r[i]) + (1.0 - f) * (2.0 * k_r * e_r[i] + k_r * k_r * z)
            for i, z in ((0, z0), (1, z1))
        ]
        return np.array(v_e + v_r)

    def _limit_scale(self, nu_cmd: FloatArray) -> float:
        """s = min(1, min_j vmax_j / abs(nu_j)) (1 without limits)."""
        if self.velocity_limits is None:
            return 1.0
        ratio = np.abs(nu_cmd) / self.velocity_limits
        worst = float(ratio.max())
        return 1.0 / worst if worst > 1.0 and math.isfinite(worst) else 1.0


def _velocity_limits(robot: MobileManipulator, limits: RobotLimits | None) -> FloatArray | None:
    """The joint velocity limits of nu [rad/s or m/s] (inf where none), or None without limits."""
    if limits is None:
        return None
    names = robot.nu_joint_names
    if limits.joints.joint_names != names:
        raise InputError(f"the limits are for joints {list(limits.joints.joint_names)}, the robot's are {list(names)}")
    return limits.joints.arrays()[1]
