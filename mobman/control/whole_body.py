"""Whole-body coordination in the full coupled model: one decoupling matrix for platform and arm.

Stacked outputs (m = dims + 2): the end effector's position y_e (planar or
spatial) and the platform's reference point Pr, y_r (planar). The end
effector tracks the path; Pr tracks the end effector, as in the seed, but now
both go through one feedback of the coupled dynamics:

    a_e = ydd_path + Kd_e (yd_path - yd_e) + Kp_e (y_path - y_e)               (eq. 23)
    a_r = f a_e[:2] + Kd_r (yd_e[:2] - yd_r) + Kp_r (y_e[:2] - y_r)            (eq. 23)
    a_o = -Kd_o e_o' - Kp_o e_o                                                (eq. 23, optional)
    u   = Phi^#W ([a_e; a_r; a_o] - Phidot nu) + (I - Phi^#W Phi) u_0        (eq. 22, redundant)
    tau = H u + S^T h                                                       (eq. 18)

With an orientation task (:class:`mobman.core.orientation.OrientationTask`: a tool axis to keep pointed, or the
whole rotation) the hand's orientation error e_o on SO(3) adds its 2 or 3 rows after Pr's, with the path's target
orientation (a pose path, :mod:`mobman.pose_paths`); the rows' e_o'' = Phi_o nu' + Phidot_o nu make each row obey
eq. (23) too (:mod:`mobman.core.orientation`).

``coordination`` sets the feedforward f of Pr, that is the division of labour:

* ``"arm_leads"`` (f = 0, the default): Pr follows the measured end effector on the seed's
  gains alone, as the platform of the seed responds to the arm. The arm tracks the path at the
  end effector's bandwidth and absorbs what the platform does not yet follow (transients, fast
  path components); it returns to its preferred posture as Pr catches up. Pr's error obeys
  e_r'' + Kd_r e_r' + Kp_r e_r = ydd_e, so on a path of constant velocity it decays to zero and
  on a curve it settles at the end effector's acceleration over Kp_r.
* ``"seed"`` (f = 1): Pr's commanded acceleration includes the end effector's, as the seed's
  platform law takes the path's acceleration as Pr's feedforward (paper mode). With the arm's
  dynamics in the same decoupling, once Pr sits on the end effector it moves with it and the arm
  hardly moves: the wheels carry the end effector (a massless arm gives paper mode's motion).

Phi^#W = W^-1 Phi^T (Phi W^-1 Phi^T)^-1 is the W-weighted least-norm inverse
(default W = I). When there are more inputs than outputs (spatial arms), the
null-space term u_0 = Kp_n (q_pref - q_arm) - Kd_n qd_arm (zero on the wheels)
holds the arm near its configuration of maximum manipulability without
disturbing the outputs. For the planar two-link arm Phi is square and the
null space is empty.

Dynamic interaction study: ``compensation`` chooses which coupling terms the
torque law uses (the coupled plant is always simulated in full):

* ``"full"``: the whole H and S^T h;
* ``"platform"``: the platform's torques compensate the arm (full rows), the
  arm's torques use the fixed-base arm model (no platform terms);
* ``"arm"``: the arm's torques compensate the platform (full rows), the
  platform's torques use the platform-only model (the seed's, arm massless);
* ``"none"``: both use their own models only.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from mobman._types import FloatArray
from mobman._validation import finite_array, finite_float
from mobman.control.decoupling import DecouplingSolver
from mobman.control.gains import Gains, commanded_acceleration, commanded_acceleration_floats, compact_gain
from mobman.control.linearizing import ControlOutput
from mobman.core.dynamics import ReducedDynamics
from mobman.core.model import MobileManipulator
from mobman.core.orientation import OrientationTask, orientation_rows
from mobman.core.outputs import (
    OutputMap,
    check_reference_point_regular,
    end_effector,
    reference_point,
    with_orientation,
)
from mobman.errors import InputError
from mobman.paths import OrientationSample, PathSample

Compensation = Literal["full", "platform", "arm", "none"]
COMPENSATIONS: tuple[str, ...] = ("full", "platform", "arm", "none")
Coordination = Literal["arm_leads", "seed"]
#: The share f of the end effector's commanded (x, y) acceleration in Pr's, per coordination.
PR_FEEDFORWARD: dict[str, float] = {"arm_leads": 0.0, "seed": 1.0}
COORDINATIONS: tuple[str, ...] = tuple(PR_FEEDFORWARD)


@dataclass(frozen=True)
class CoordinationGains:
    """Gains of the whole-body law.

    Attributes:
        end_effector: Kp, Kd of the end effector on its path [1/s^2], [1/s].
        reference_point: Kp, Kd of Pr on the end effector (the seed's 4, 4).
        posture_kp: null-space stiffness towards the preferred posture [1/s^2] (>= 0).
        posture_kd: null-space damping [1/s] (>= 0).
        orientation: Kp, Kd of the hand's orientation error, per row [1/s^2], [1/s] (used with an orientation task).
    """

    end_effector: Gains = Gains(100.0, 20.0)
    reference_point: Gains = Gains(4.0, 4.0)
    posture_kp: float = 4.0
    posture_kd: float = 4.0
    orientation: Gains = Gains(100.0, 20.0)

    def __post_init__(self) -> None:
        finite_float("posture_kp", self.posture_kp, nonnegative=True)
        finite_float("posture_kd", self.posture_kd, nonnegative=True)


class WholeBodyController:
    """The whole-body law of the module docstring on a full-mode model.

    Args:
        dynamics: the controller's model, ``ReducedDynamics(robot, "full")``.
        reference_point_m: Pr (x, y) in the platform frame [m].
        ee_dims: 2 (planar end-effector position) or 3.
        gains: :class:`CoordinationGains`.
        preferred_arm_q: the posture held in the null space (rad or m per arm joint).
        weight: W of the weighted least-norm inverse, (n_nu, n_nu) SPD (default I).
        compensation: which coupling the torque law uses (see the module docstring).
        coordination: the division of labour between arm and platform (see the module docstring).
        damping_threshold: eps of the damped least squares (:class:`mobman.control.linearizing.DecouplingSolver`).
        orientation: the hand's orientation task, or None (the orientation free); its target comes with each path
            sample (:attr:`mobman.paths.PathSample.orientation`).

    Attributes:
        pr_feedforward: f of the coordination, the share of the end effector's commanded (x, y) acceleration
            in Pr's [1].

    The compiled twin of this law ("full" compensation) is :class:`mobman.backends.native.laws.NativeWholeBodyLaw`.
    """

    interface = "torque"

    def __init__(
        self,
        dynamics: ReducedDynamics,
        reference_point_m: ArrayLike,
        *,
        ee_dims: int,
        gains: CoordinationGains | None = None,
        preferred_arm_q: ArrayLike | None = None,
        weight: ArrayLike | None = None,
        compensation: Compensation = "full",
        coordination: Coordination = "arm_leads",
        damping_threshold: float = 1e-2,
        orientation: OrientationTask | None = None,
    ):
        _check_choices(dynamics, compensation, coordination)
        if orientation is not None and ee_dims != 3:
            raise InputError("an orientation task needs the spatial end-effector position (ee_dims 3)")
        self.orientation = orientation
        robot = dynamics.robot
        self.coordination: Coordination = coordination
        self.pr_feedforward = PR_FEEDFORWARD[coordination]
        self.compensation: Compensation = compensation
        self.gains = gains or CoordinationGains()
        self.dims = ee_dims
        self.outputs = coordination_outputs(dynamics, reference_point_m, ee_dims, hand_motion=orientation is not None)
        self.dynamics = dynamics
        self.robot = robot
        self.solver = DecouplingSolver(robot.n_nu, weight=weight, damping_threshold=damping_threshold)
        self._set_gains()
        self.preferred_arm_q = (
            np.zeros(robot.n_arm)
            if preferred_arm_q is None
            else finite_array("preferred_arm_q", preferred_arm_q, (robot.n_arm,))
        )
        self._arm_v = arm_coordinates(robot)
        check_enough_inputs(robot, self.outputs.dim, orientation)
        self.redundant = robot.n_nu > self.outputs.dim + self.orientation_rows
        self._platform_model = ReducedDynamics(robot, "paper") if compensation in ("arm", "none") else None
        if self._platform_model is not None:
            self._platform_v = robot.velocity_index_map(self._platform_model.robot)

    def reset(self) -> None:
        """Start a run (the law holds no state between periods)."""

    @property
    def orientation_rows(self) -> int:
        """How many rows the orientation task adds after Pr's (0 without one)."""
        return 0 if self.orientation is None else self.orientation.rows

    def _set_gains(self) -> None:
        """The gain matrices of both tasks, and their diagonals for the float path when all are diagonal."""
        self.kp_e, self.kd_e = self.gains.end_effector.matrices(self.dims)
        self.kp_r, self.kd_r = self.gains.reference_point.matrices(2)
        self._kp_e, self._kd_e = compact_gain(self.kp_e), compact_gain(self.kd_e)
        self._kp_r, self._kd_r = compact_gain(self.kp_r), compact_gain(self.kd_r)
        compact = (self._kp_e, self._kd_e, self._kp_r, self._kd_r)
        self._diagonal = tuple(k.tolist() for k in compact) if all(k.ndim == 1 for k in compact) else None
        k = self.orientation_rows
        none: tuple[FloatArray, FloatArray] = (np.zeros((0, 0)), np.zeros((0, 0)))
        self.kp_o, self.kd_o = self.gains.orientation.matrices(k) if k else none

    def compute(self, q: FloatArray, nu: FloatArray, target: PathSample, coords: FloatArray) -> ControlOutput:
        """Torques for state (q, nu) (``coords``: the same state in minimal coordinates) and the path target."""
        v = self.dynamics.S.dot(nu)
        out = self.outputs.evaluate(q, v)
        y, yd = out.y, out.y_dot
        v_cmd = self._commanded_acceleration(target, y, yd)
        if self.orientation is not None:
            assert out.hand is not None  # the map was built with hand_motion
            rows = orientation_rows(self.orientation, out.hand, target_orientation(self.orientation, target))
            out = with_orientation(out, rows)
            v_cmd = np.concatenate((v_cmd, -self.kd_o.dot(rows.error_rate) - self.kp_o.dot(rows.error)))
        w = v_cmd - out.phi_dot_nu
        if self.redundant:
            g = self.gains
            u0 = g.posture_kp * (self.preferred_arm_q - coords[self._arm_v]) - g.posture_kd * nu[2:]
            u, sigma_min, damped = null_space_solve(self.solver, out.phi, w, u0)
        else:
            u, sigma_min, damped = self.solver(out.phi, w)
        if self.compensation == "full":
            tau = self.dynamics.linearizing_torque_at(q, v, u)
        else:
            tau = self._torque(q, nu, u, coords)
        return ControlOutput(tau, u, v_cmd, out, sigma_min, damped)

    def _commanded_acceleration(self, target: PathSample, y: FloatArray, yd: FloatArray) -> FloatArray:
        """[a_e; a_r] of the module docstring: eq. (23) for the end effector on the path, then for Pr.

        Pr's eq. (23) is on the end effector's (x, y), with f a_e's (x, y) as Pr's feedforward (f of the coordination).
        """
        d = self.dims
        if self._diagonal is not None:  # plain floats: the law's Python backend spends 15 % less
            (kp_e, kd_e, kp_r, kd_r), yl, ydl = self._diagonal, y.tolist(), yd.tolist()
            t = target
            f_e = commanded_acceleration_floats(
                kp_e, kd_e, t.position.tolist(), t.velocity.tolist(), t.acceleration.tolist(), yl[:d], ydl[:d]
            )
            ff = [self.pr_feedforward * a for a in f_e[:2]]
            y_r, yd_r = yl[d : d + 2], ydl[d : d + 2]
            return np.array(f_e + commanded_acceleration_floats(kp_r, kd_r, yl[:2], ydl[:2], ff, y_r, yd_r))
        a_e = commanded_acceleration(
            self._kp_e, self._kd_e, target.position, target.velocity, target.acceleration, y[:d], yd[:d]
        )
        ff_r = self.pr_feedforward * a_e[:2]
        a_r = commanded_acceleration(self._kp_r, self._kd_r, y[:2], yd[:2], ff_r, y[d : d + 2], yd[d : d + 2])
        return np.concatenate((a_e, a_r))

    def _torque(self, q: FloatArray, nu: FloatArray, u: FloatArray, coords: FloatArray) -> FloatArray:
        big_h, bias = self.dynamics.inertia_and_bias(q, nu)
        tau = big_h @ u + bias
        if self.compensation in ("platform", "none"):  # the arm ignores the platform
            nu_arm_only = nu.copy()
            nu_arm_only[:2] = 0.0
            _, bias_fixed_base = self.dynamics.inertia_and_bias(q, nu_arm_only)
            tau[2:] = big_h[2:, 2:] @ u[2:] + bias_fixed_base[2:]
        if self.compensation in ("arm", "none"):  # the platform ignores the arm (the seed's platform model)
            assert self._platform_model is not None
            pm = self._platform_model
            coords_p = coords[self._platform_v]
            h0, b0 = pm.inertia_and_bias(pm.robot.configuration_unchecked(coords_p), nu[:2])
            tau[:2] = h0 @ u[:2] + b0
        return tau


def _check_choices(dynamics: ReducedDynamics, compensation: str, coordination: str) -> None:
    if compensation not in COMPENSATIONS:
        raise InputError(f"compensation must be one of {COMPENSATIONS}, got {compensation!r}")
    check_coordination(dynamics, coordination)


def check_coordination(dynamics: ReducedDynamics, coordination: str) -> None:
    """Refuse a model that is not the full one, an unknown coordination, or a robot without arm joints."""
    if dynamics.mode != "full":
        raise InputError("whole-body coordination needs the full model: ReducedDynamics(robot, 'full')")
    if coordination not in PR_FEEDFORWARD:
        raise InputError(f"coordination must be one of {COORDINATIONS}, got {coordination!r}")
    if dynamics.robot.n_arm == 0:
        raise InputError(f"{dynamics.robot.name} has no arm joints to coordinate")


def coordination_outputs(
    dynamics: ReducedDynamics, reference_point_m: ArrayLike, ee_dims: int, *, hand_motion: bool = False
) -> OutputMap:
    """The stacked outputs y = [y_e; y_r] of the coordination laws.

    The end effector's position (``ee_dims`` 2 or 3) and Pr at ``reference_point_m`` (x, y) in the platform frame [m],
    refused on the wheel axle line (:func:`mobman.core.outputs.check_reference_point_regular`). ``hand_motion``: the
    map also gives the hand's rotation and angular motion (for an orientation task).
    """
    robot = dynamics.robot
    pr = finite_array("reference_point_m", reference_point_m, (2,))
    pr_output = reference_point(*pr)
    check_reference_point_regular(robot, pr_output)
    return OutputMap(robot, [end_effector(robot, dims=ee_dims), pr_output], dynamics.S, hand_motion=hand_motion)


def check_enough_inputs(robot: MobileManipulator, point_rows: int, task: OrientationTask | None) -> None:
    """Refuse an orientation task whose rows, with the points', outnumber the robot's inputs (Phi would be singular)."""
    if task is None:
        return
    rows = point_rows + task.rows
    if rows > robot.n_nu:
        raise InputError(
            f"{robot.name} has {robot.n_nu} inputs (2 wheels, {robot.n_arm} arm joints), too few for the "
            f"{point_rows} position rows and the {task.rows} orientation rows of a {task.kind!r} task: hold a tool "
            "axis only ('axis', 2 rows) or give the arm more joints"
        )


def target_orientation(task: OrientationTask, target: PathSample) -> OrientationSample:
    """The path sample's target orientation, or :class:`InputError` when a law with ``task`` gets a path without one."""
    if target.orientation is None:
        raise InputError(
            f"the law holds the hand's orientation ({task.kind!r} task), but the path gives no target orientation: "
            "use a pose path (mobman.pose_paths.PosePath) or leave the orientation free"
        )
    return target.orientation


def arm_coordinates(robot: MobileManipulator) -> slice | NDArray[np.intp]:
    """Where the arm joints sit in ``coords`` (a slice when they are contiguous, the faster index)."""
    arm_v = robot.arm_v_indices
    contiguous = bool(np.all(np.diff(arm_v) == 1))
    return slice(int(arm_v[0]), int(arm_v[-1]) + 1) if contiguous else arm_v


def null_space_solve(
    solver: DecouplingSolver, phi: FloatArray, w: FloatArray, arm_0: FloatArray
) -> tuple[FloatArray, float, bool]:
    """x = Phi^#W w + (I - Phi^#W Phi) x_0 for x_0 = [0, 0, arm_0] (zero on the wheels), with one solve.

    Computed as Phi^#W (w - Phi x_0) + x_0; returns (x, sigma_min, damped) as :class:`DecouplingSolver`. Undamped,
    Phi x = w: the null-space term x_0 does not disturb the outputs.
    """
    x, sigma_min, damped = solver(phi, w - phi[:, 2:].dot(arm_0))
    x[2:] += arm_0
    return x, sigma_min, damped
