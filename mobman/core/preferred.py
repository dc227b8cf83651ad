"""The arm's preferred configuration: maximum manipulability, and the reference point Pr it defines.

Manipulability of the end-effector position (Yoshikawa): w(q) = sqrt(det(J J^T)),
J = d p_ee / d q_arm, (dims, n_arm), expressed in the platform frame (w does not
change under the platform's rotation about z).

* Planar two-link arm: analytic, w = l1 l2 |sin theta_2|, maximal at theta_2 = +-pi/2
  (:class:`mobman.core.planar_arm.PlanarTwoLinkArm`).
* Spatial arms: a numeric maximization over the arm's joint space within its
  position limits shrunk by a margin (5 % of each joint's range at both ends by
  default), with the end-effector height fixed (SLSQP, from a start posture).

Pr is the end effector's (x, y) there, in the platform frame.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from mobman._types import FloatArray
from mobman._validation import finite_array, finite_float
from mobman.core.model import MobileManipulator
from mobman.core.planar_arm import PlanarTwoLinkArm
from mobman.errors import InputError, ModelError


@dataclass(frozen=True)
class PreferredConfiguration:
    """Result of :func:`preferred_configuration`.

    Attributes:
        arm_q: arm joint values [rad or m].
        manipulability: w at ``arm_q`` [m^dims].
        end_effector_m: end-effector position in the platform frame [m], (3,).
        reference_point_m: Pr = the end effector's (x, y) in the platform frame [m].
        method: "analytic" or "numeric".
    """

    arm_q: FloatArray
    manipulability: float
    end_effector_m: FloatArray
    reference_point_m: FloatArray
    method: str


def manipulability(robot: MobileManipulator, data: Any, q: FloatArray, dims: int = 3) -> float:
    """w = sqrt(det(J J^T)) of the end-effector position over the arm joints, at Pinocchio configuration q."""
    jac = pin.computeFrameJacobian(robot.model, data, q, robot.end_effector_frame_id, pin.LOCAL_WORLD_ALIGNED)
    j = jac[:dims][:, robot.arm_v_indices]
    return float(np.sqrt(max(np.linalg.det(j @ j.T), 0.0)))


def _is_planar_two_link(robot: MobileManipulator) -> bool:
    try:
        PlanarTwoLinkArm.from_robot(robot)
    except ModelError:
        return False
    return True


def preferred_configuration(
    robot: MobileManipulator,
    *,
    start_arm_q: ArrayLike | None = None,
    end_effector_height_m: float | None = None,
    elbow_sign: float = -1.0,
    limit_margin: float = 0.05,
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

    Raises:
        InputError: ``limit_margin`` outside [0, 0.5), a start of the wrong shape, or no
            configuration holds the end effector at the requested height.
    """
    margin = finite_float("limit_margin", limit_margin, nonnegative=True)
    if not margin < 0.5:
        raise InputError(f"limit_margin must be in [0, 0.5) (a fraction of each joint's range), got {margin}")
    data = robot.create_data()
    if _is_planar_two_link(robot):
        arm = PlanarTwoLinkArm.from_robot(robot)
        theta = arm.preferred_configuration(elbow_sign)
        q = robot.configuration(robot.neutral_coordinates(arm=theta))
        pin.framesForwardKinematics(robot.model, data, q)
        ee = data.oMf[robot.end_effector_frame_id].translation.copy()
        return PreferredConfiguration(theta, arm.manipulability(theta), ee, ee[:2].copy(), "analytic")
    return _numeric(robot, data, start_arm_q, end_effector_height_m, margin)


def _numeric(
    robot: MobileManipulator, data: Any, start: ArrayLike | None, height: float | None, margin: float
) -> PreferredConfiguration:
    from scipy.optimize import minimize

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
    # keep margin * range free at both ends of each bounded joint (none for the unbounded ones)
    keep = np.where(bounded, margin * (upper - lower), 0.0)
    lower, upper = lower + keep, upper - keep
    x0 = (0.5 * (lower + upper) if start is None else finite_array("start_arm_q", start, (robot.n_arm,))).copy()

    def q_of(x: FloatArray) -> FloatArray:
        return robot.configuration_unchecked(robot.neutral_coordinates(arm=x))

    def ee_height(x: FloatArray) -> float:
        pin.framesForwardKinematics(m, data, q_of(x))
        return float(data.oMf[robot.end_effector_frame_id].translation[2])

    z_goal = ee_height(x0) if height is None else finite_float("end_effector_height_m", height)
    x0 = np.clip(x0, lower, upper)
    scale = max(manipulability(robot, data, q_of(x0)), 1e-6)
    res = minimize(
        lambda x: -manipulability(robot, data, q_of(x)) / scale,
        x0,
        method="SLSQP",
        bounds=list(zip(lower, upper)),
        constraints=[{"type": "eq", "fun": lambda x: ee_height(x) - z_goal}],
        options={"maxiter": 300, "ftol": 1e-10},
    )
    x = np.clip(res.x, lower, upper)
    if abs(ee_height(x) - z_goal) > 1e-6:
        raise InputError(
            f"no arm configuration of {robot.name} holds the end effector at height {z_goal:.4f} m "
            f"(optimizer: {res.message})"
        )
    q = q_of(x)
    pin.framesForwardKinematics(m, data, q)
    ee = data.oMf[robot.end_effector_frame_id].translation.copy()
    return PreferredConfiguration(x, manipulability(robot, data, q), ee, ee[:2].copy(), "numeric")
