"""The arm's preferred configuration: maximum manipulability, and the reference point Pr it defines.

Manipulability of the end-effector position (Yoshikawa): w(q) = sqrt(det(J J^T)),
J = d p_ee / d q_arm, (dims, n_arm), expressed in the platform frame (w does not
change under the platform's rotation about z).

* Planar two-link arm: analytic, w = l1 l2 |sin theta_2|, maximal at theta_2 = +-pi/2
  (:class:`mobman.core.planar_arm.PlanarTwoLinkArm`).
* Spatial arms: a numeric maximization over the arm's joint space within its
  position limits shrunk by a margin (5 % of each joint's range at both ends by
  default), with the end-effector height fixed (SLSQP, from a start posture).

Pr is the end effector's (x, y) there, in the platform frame. A Pr near the wheel axle line makes
the decoupling matrix Phi nearly singular whatever the arm does, so the search also keeps Pr's
regularity (:func:`reference_point_regularity`) at or above a bound.

Pr's block of Phi. Let Pr sit at (d, e) from the axle midpoint P0 in the platform frame (d ahead
of the axle, e to the left), b be the half-track, r the wheel radius, and (v, omega) P0's forward
speed [m/s] and the yaw rate [rad/s] (P0 has no lateral speed: the wheels do not slip). Then Pr's
world velocity is

    p_r' = R(phi) B (v, omega),      B = [[1, -e], [0, d]],      det B = d [m],

and with v = (r / 2) (s_r theta_r' + s_l theta_l'), omega = (r / 2b) (s_r theta_r' - s_l theta_l')
(s_r, s_l = +-1, the wheels' forward signs) Pr's block of Phi, its rows over the wheel columns, is

    Phi_r = R(phi) B W,   W = (r / 2) [[s_r, s_l], [s_r / b, -s_l / b]],   det Phi_r = -s_r s_l r^2 d / (2 b)

(the seed's det Phi = -r^2 (d + x_r) / (2 b) for s_r = s_l = 1 and Pr at x_r in the Pc frame).
Writing B W = B_b (r / sqrt 2) Q with Q orthogonal and the dimensionless B_b = [[1, -e/b], [0, d/b]]
gives the singular values of Phi_r exactly:

    sigma(Phi_r) = (r / sqrt 2) sigma(B_b),
    sigma_max,min(B_b) = sqrt((s +- sqrt(s^2 - 4 d^2 / b^2)) / 2),   s = 1 + (d^2 + e^2) / b^2,

so the regularity kappa = sigma_min(B_b) = (|d| / b) / sigma_max(B_b) lies in [0, 1], vanishes on the
axle line (d = 0), is ~ |d| / sqrt(b^2 + d^2 + e^2) near it, and is 1 at (d, e) = (b, 0). kappa is
the smallest speed of Pr, over all directions, per unit RMS wheel rim speed (r theta' of the two
wheels); moving Pr at V m/s in its worst direction takes an RMS rim speed of V / kappa. Because Pr's
rows of the whole Phi are zero on the arm columns, sigma_min(Phi) <= sigma_min(Phi_r) = r kappa / sqrt 2
at every sample of a run.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from mobman._types import FloatArray
from mobman._validation import finite_array, finite_float
from mobman.core.model import MobileManipulator
from mobman.core.orientation import HandMotion, OrientationSample, OrientationTask, orientation_rows
from mobman.core.planar_arm import PlanarTwoLinkArm
from mobman.errors import InputError, ModelError

#: Default smallest regularity kappa [1] of the preferred Pr (module docstring): Pr's block of Phi then
#: has sigma_min >= 0.25 r / sqrt 2 (0.017 m/rad for TIAGo's 0.0985 m wheels, 0.027 m/rad for the paper
#: platform's 0.15 m), above the 0.01 at which runs report Phi as near-singular and the decoupling solve
#: starts damping. The shipped robots' unconstrained optima have kappa >= 0.87, so the bound leaves them alone.
MIN_PR_REGULARITY = 0.25
#: Default smallest wrist regularity (:func:`wrist_regularity`) of the preferred posture under an orientation task
#: [m/rad and 1/rad rows]: the shipped arms' optima have 0.25 (TIAGo), 0.135 (Panda) and 0.17 (UR5) with a tool axis
#: or the whole rotation, so the bound leaves them alone; at 0.05 the hand still turns at 1 rad/s for 20 rad/s of the
#: arm's joints at most.
MIN_WRIST_REGULARITY = 0.05
#: How far below the bound a search result may end (SLSQP meets inequalities to about this) [1].
_REGULARITY_TOL = 1e-6


@dataclass(frozen=True)
class PreferredConfiguration:
    """Result of :func:`preferred_configuration`.

    Attributes:
        arm_q: arm joint values [rad or m].
        manipulability: w at ``arm_q`` [m^dims].
        end_effector_m: end-effector position in the platform frame [m], (3,).
        reference_point_m: Pr = the end effector's (x, y) in the platform frame [m].
        method: "analytic" or "numeric".
        regularity: kappa of Pr [1] (:func:`reference_point_regularity`); NaN when not computed.
        wrist: the wrist regularity under the orientation task searched for (:func:`wrist_regularity`); NaN without one.
    """

    arm_q: FloatArray
    manipulability: float
    end_effector_m: FloatArray
    reference_point_m: FloatArray
    method: str
    regularity: float = math.nan
    wrist: float = math.nan


def manipulability(robot: MobileManipulator, data: Any, q: FloatArray, dims: int = 3) -> float:
    """w = sqrt(det(J J^T)) of the end-effector position over the arm joints, at Pinocchio configuration q."""
    jac = pin.computeFrameJacobian(robot.model, data, q, robot.end_effector_frame_id, pin.LOCAL_WORLD_ALIGNED)
    j = jac[:dims][:, robot.arm_v_indices]
    return float(np.sqrt(max(np.linalg.det(j @ j.T), 0.0)))


def wrist_regularity(
    robot: MobileManipulator, data: Any, q: FloatArray, task: OrientationTask, target_rotation: ArrayLike | None = None
) -> float:
    """sigma_min of the arm's columns of the end effector's position rows and ``task``'s orientation rows at q.

    The rows of the decoupling matrix an arm moves (:mod:`mobman.core.orientation`; m/rad for the position, 1 per
    rad for the orientation), for the target ``target_rotation`` (default: the hand's own rotation, zero error). It
    vanishes where the arm cannot turn the hand about every axis of the task while it holds the end effector's
    position: a wrist singularity (two wrist axes lined up). The position rows alone may be regular there.
    """
    fid = robot.end_effector_frame_id
    pin.framesForwardKinematics(robot.model, data, q)
    own = np.array(data.oMf[fid].rotation)
    rotation = own if target_rotation is None else np.asarray(target_rotation, dtype=float)
    jac = pin.computeFrameJacobian(robot.model, data, q, fid, pin.LOCAL_WORLD_ALIGNED)[:, robot.arm_v_indices]
    zero = np.zeros(3)
    hand = HandMotion(own, zero, jac[3:], jac[3:], zero)
    rows = orientation_rows(task, hand, OrientationSample(rotation, zero, zero))
    return float(np.linalg.svd(np.vstack((jac[:3], rows.phi)), compute_uv=False)[-1])


def reference_point_regularity(robot: MobileManipulator, reference_point_m: ArrayLike) -> float:
    """kappa = sigma_min(B_b) in [0, 1] of a platform point Pr (module docstring) [1].

    With (d, e) = Pr - P0 in the platform frame [m], b the half-track [m] and s = 1 + (d^2 + e^2) / b^2:
    kappa = (|d| / b) / sqrt((s + sqrt(s^2 - 4 d^2 / b^2)) / 2). 0 on the wheel axle line, 1 at (b, 0).
    """
    pr = finite_array("reference_point_m", reference_point_m, (2,))
    b = robot.drive.half_track_m
    d = (float(pr[0]) - robot.drive.axle_midpoint_m[0]) / b
    e = (float(pr[1]) - robot.drive.axle_midpoint_m[1]) / b
    s = 1.0 + d * d + e * e
    sigma_max = math.sqrt(0.5 * (s + math.sqrt(max(s * s - 4.0 * d * d, 0.0))))
    return abs(d) / sigma_max  # sigma_min sigma_max = |det B_b| = |d| / b, without the cancellation of s - sqrt(...)


def reference_point_sigma_min(robot: MobileManipulator, reference_point_m: ArrayLike) -> float:
    """sigma_min(Phi_r) = r kappa / sqrt 2 [m/rad]: the smallest singular value of Pr's block of Phi.

    That block is Pr's rows of Phi over the wheel rates; its sigma_min is an upper bound of sigma_min(Phi) (module
    docstring).
    """
    return robot.drive.wheel_radius_m / math.sqrt(2.0) * reference_point_regularity(robot, reference_point_m)


def _is_planar_two_link(robot: MobileManipulator) -> bool:
    try:
        PlanarTwoLinkArm.from_robot(robot)
    except ModelError:
        return False
    return True


#: w at or below this [m^dims] is no manipulability at all: a degenerate arm (the shipped arms' optima are 0.17 to
#: 0.35).
DEGENERATE_W = 1e-12


def preferred_configuration(
    robot: MobileManipulator,
    *,
    start_arm_q: ArrayLike | None = None,
    end_effector_height_m: float | None = None,
    elbow_sign: float = -1.0,
    limit_margin: float = 0.05,
    min_pr_regularity: float = MIN_PR_REGULARITY,
    orientation: OrientationTask | None = None,
    min_wrist_regularity: float = MIN_WRIST_REGULARITY,
) -> PreferredConfiguration:
    """The arm configuration of maximum manipulability and the reference point Pr it defines.

    Args:
        robot: the mobile manipulator.
        start_arm_q: start of the numeric search (default: middle of the joint limits, 0 for
            unlimited joints).
        end_effector_height_m: height the end effector is held at [m] (default: its height at
            ``start_arm_q``). Ignored for the planar arm.
        elbow_sign: branch of the planar two-link arm (-1: theta_2 = -90 deg).
        limit_margin: fraction [1] of each bounded joint's range (upper - lower position limit of
            the URDF, [rad] or [m]) kept free at both ends: the numeric search stays within
            [lower + limit_margin (upper - lower), upper - limit_margin (upper - lower)], so the
            preferred posture leaves the arm room to move before it meets a joint limit.
            0 <= limit_margin < 0.5; 0 searches the raw limits. Joints without position limits
            (continuous ones) are searched over [-pi, pi] without a margin. The analytic optimum of
            the planar two-link arm (theta_2 = +-90 deg) does not use it.
        min_pr_regularity: smallest regularity kappa [1] of Pr, 0 <= min_pr_regularity < 1 (default
            :data:`MIN_PR_REGULARITY`; 0 turns the bound off). kappa = sigma_min(Phi_r) / (r / sqrt 2),
            with Phi_r Pr's block of the decoupling matrix (module docstring); for Pr at (d, e) from
            the axle midpoint, kappa ~ |d| / sqrt(b^2 + d^2 + e^2) near the axle line. The numeric search
            maximizes w without the bound first; only when that optimum's kappa is below the bound does
            it search again with kappa(Pr) >= min_pr_regularity as a constraint (from the start and from
            the unconstrained optimum, keeping the better), so a robot whose optimum already meets the
            bound gets the unconstrained optimum unchanged.
        orientation: the hand's orientation task of the runs from this posture, or None. With one, the posture is
            also kept away from wrist singularities: when the optimum's :func:`wrist_regularity` is below
            ``min_wrist_regularity`` the search runs again with it as a constraint (spatial arms; as for kappa).
        min_wrist_regularity: that bound (>= 0; 0 turns it off).

    Raises:
        InputError: ``limit_margin`` outside [0, 0.5), ``min_pr_regularity`` outside [0, 1), a start of
            the wrong shape, no configuration holds the end effector at the requested height, or no
            configuration found keeps kappa(Pr) at the bound (for the planar arm: its analytic optimum
            misses it).
    """
    margin = finite_float("limit_margin", limit_margin, nonnegative=True)
    if not margin < 0.5:
        raise InputError(f"limit_margin must be in [0, 0.5) (a fraction of each joint's range), got {margin}")
    kappa_min = finite_float("min_pr_regularity", min_pr_regularity, nonnegative=True)
    if not kappa_min < 1.0:
        raise InputError(f"min_pr_regularity must be in [0, 1) (kappa is at most 1), got {kappa_min}")
    wrist_min = finite_float("min_wrist_regularity", min_wrist_regularity, nonnegative=True)
    data = robot.create_data()
    if _is_planar_two_link(robot):
        if orientation is not None:
            raise InputError("the planar two-link arm has no wrist to hold an orientation task")
        found = _analytic(robot, data, elbow_sign, kappa_min)
    else:
        found = _numeric(robot, data, start_arm_q, end_effector_height_m, margin, kappa_min)
        if orientation is not None:
            found = _away_from_wrist_singularities(robot, data, found, orientation, wrist_min, margin, kappa_min)
    if not found.manipulability > DEGENERATE_W:
        raise ModelError(
            f"the arm of {robot.name} has manipulability {found.manipulability:.3g} at its best configuration: its "
            f"joints {list(robot.arm_joint_names)} do not move the end effector ({robot.end_effector_frame}) in every "
            "direction (zero-length links, or axes through the end effector); check the arm's URDF"
        )
    return found


def _analytic(robot: MobileManipulator, data: Any, elbow_sign: float, kappa_min: float) -> PreferredConfiguration:
    arm = PlanarTwoLinkArm.from_robot(robot)
    theta = arm.preferred_configuration(elbow_sign)
    q = robot.configuration(robot.neutral_coordinates(arm=theta))
    pin.framesForwardKinematics(robot.model, data, q)
    ee = data.oMf[robot.end_effector_frame_id].translation.copy()
    kappa = reference_point_regularity(robot, ee[:2])
    if kappa < kappa_min:
        raise InputError(_regularity_message(robot, ee[:2], kappa, kappa_min, "the planar arm's analytic optimum"))
    return PreferredConfiguration(theta, arm.manipulability(theta), ee, ee[:2].copy(), "analytic", kappa)


def _regularity_message(robot: MobileManipulator, pr: FloatArray, kappa: float, kappa_min: float, what: str) -> str:
    ahead = float(pr[0]) - robot.drive.axle_midpoint_m[0]
    return (
        f"{what} puts Pr at ({pr[0]:.4f}, {pr[1]:.4f}) m in the platform frame of {robot.name}, {ahead:.4f} m ahead "
        f"of the wheel axle, with regularity kappa = {kappa:.4g} < min_pr_regularity = {kappa_min:.4g}; lower "
        f"min_pr_regularity (0 turns the bound off) or choose Pr yourself"
    )


def _search_box(robot: MobileManipulator, margin: float) -> tuple[FloatArray, FloatArray]:
    """(lower, upper) of the numeric search [rad or m].

    The URDF's position limits with ``margin`` of each bounded joint's range kept free at both ends, [-pi, pi] for the
    unbounded ones.
    """
    m = robot.model
    lo, hi = [], []
    for name in robot.arm_joint_names:
        j = m.joints[m.getJointId(name)]
        if j.nq == 1:
            lo.append(float(m.lowerPositionLimit[j.idx_q]))
            hi.append(float(m.upperPositionLimit[j.idx_q]))
        else:
            lo.append(-np.pi)
            hi.append(np.pi)
    lower, upper = np.array(lo), np.array(hi)
    bounded = np.isfinite(lower) & np.isfinite(upper) & (upper - lower < 1e6)
    lower = np.where(bounded, lower, -np.pi)
    upper = np.where(bounded, upper, np.pi)
    keep = np.where(bounded, margin * (upper - lower), 0.0)
    return lower + keep, upper - keep


class _ArmSearch:
    """Arm postures x with the platform at the origin: the end effector, w, and SLSQP over them."""

    def __init__(self, robot: MobileManipulator, data: Any, lower: FloatArray, upper: FloatArray):
        self.robot, self.data, self.lower, self.upper = robot, data, lower, upper

    def q_of(self, x: FloatArray) -> FloatArray:
        return self.robot.configuration_unchecked(self.robot.neutral_coordinates(arm=x))

    def end_effector(self, x: FloatArray) -> FloatArray:
        pin.framesForwardKinematics(self.robot.model, self.data, self.q_of(x))
        return np.asarray(self.data.oMf[self.robot.end_effector_frame_id].translation)

    def w(self, x: FloatArray) -> float:
        return manipulability(self.robot, self.data, self.q_of(x))

    def kappa(self, x: FloatArray) -> float:
        return reference_point_regularity(self.robot, self.end_effector(x)[:2])

    def maximize(
        self, x0: FloatArray, z_goal: float, kappa_min: float, *, extra: Sequence[dict[str, Any]] = ()
    ) -> tuple[FloatArray, str]:
        """SLSQP from ``x0``: max w with the end-effector height at ``z_goal`` [m].

        When ``kappa_min`` > 0, also kappa(Pr) >= ``kappa_min``; ``extra``: further SLSQP constraints. Returns the
        result clipped into the box, and the optimizer's message.
        """
        from scipy.optimize import minimize

        scale = max(self.w(x0), 1e-6)
        constraints: list[dict[str, Any]] = [{"type": "eq", "fun": lambda x: self.end_effector(x)[2] - z_goal}]
        if kappa_min > 0.0:
            constraints.append({"type": "ineq", "fun": lambda x: self.kappa(x) - kappa_min})
        constraints.extend(extra)
        res = minimize(
            lambda x: -self.w(x) / scale,
            x0,
            method="SLSQP",
            bounds=list(zip(self.lower, self.upper)),
            constraints=constraints,
            options={"maxiter": 300, "ftol": 1e-10},
        )
        return np.clip(res.x, self.lower, self.upper), str(res.message)

    def feasible(self, x: FloatArray, z_goal: float, kappa_min: float) -> bool:
        return abs(self.end_effector(x)[2] - z_goal) <= 1e-6 and self.kappa(x) >= kappa_min - _REGULARITY_TOL


def _numeric(
    robot: MobileManipulator,
    data: Any,
    start: ArrayLike | None,
    height: float | None,
    margin: float,
    kappa_min: float,
) -> PreferredConfiguration:
    lower, upper = _search_box(robot, margin)
    search = _ArmSearch(robot, data, lower, upper)
    x0 = (0.5 * (lower + upper) if start is None else finite_array("start_arm_q", start, (robot.n_arm,))).copy()
    z_goal = float(search.end_effector(x0)[2]) if height is None else finite_float("end_effector_height_m", height)
    x0 = np.clip(x0, lower, upper)
    x, message = search.maximize(x0, z_goal, 0.0)
    if not search.feasible(x, z_goal, 0.0):
        raise InputError(
            f"no arm configuration of {robot.name} holds the end effector at height {z_goal:.4f} m "
            f"(optimizer: {message})"
        )
    if search.kappa(x) < kappa_min:
        x = _regular_optimum(search, (x0, x), z_goal, kappa_min)
    ee = search.end_effector(x).copy()
    kappa = reference_point_regularity(robot, ee[:2])
    return PreferredConfiguration(x, search.w(x), ee, ee[:2].copy(), "numeric", kappa)


def _away_from_wrist_singularities(
    robot: MobileManipulator,
    data: Any,
    found: PreferredConfiguration,
    task: OrientationTask,
    wrist_min: float,
    margin: float,
    kappa_min: float,
) -> PreferredConfiguration:
    """``found``, or the best posture of w with :func:`wrist_regularity` >= ``wrist_min`` when ``found``'s is below."""
    search = _ArmSearch(robot, data, *_search_box(robot, margin))

    def wrist(x: FloatArray) -> float:
        return wrist_regularity(robot, data, search.q_of(x), task)

    z_goal = float(found.end_effector_m[2])
    x = found.arm_q
    if wrist(x) < wrist_min:
        extra = [{"type": "ineq", "fun": lambda x: wrist(x) - wrist_min}]
        x = search.maximize(found.arm_q, z_goal, kappa_min, extra=extra)[0]
        if not (search.feasible(x, z_goal, kappa_min) and wrist(x) >= wrist_min - _REGULARITY_TOL):
            raise InputError(
                f"no arm posture of {robot.name} found with the end effector at {z_goal:.4f} m and wrist regularity "
                f">= {wrist_min:g} for the orientation task ({task.kind!r}, the best found {wrist(x):.3g}); lower "
                "min_wrist_regularity (0 turns the bound off)"
            )
    ee = search.end_effector(x).copy()
    return PreferredConfiguration(x, search.w(x), ee, ee[:2].copy(), "numeric", search.kappa(x), wrist(x))


def _regular_optimum(search: _ArmSearch, starts: tuple[FloatArray, ...], z_goal: float, kappa_min: float) -> FloatArray:
    """The best posture of w from SLSQP runs with kappa(Pr) >= ``kappa_min``, one from each start."""
    found = [x for x, _ in (search.maximize(s, z_goal, kappa_min) for s in starts)]
    ok = [x for x in found if search.feasible(x, z_goal, kappa_min)]
    if not ok:
        best = max(found, key=search.kappa)
        pr = search.end_effector(best)[:2]
        raise InputError(
            _regularity_message(
                search.robot, pr, search.kappa(best), kappa_min, "the most regular posture the search found"
            )
        )
    return max(ok, key=search.w)
