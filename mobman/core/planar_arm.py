"""Kinematics of a planar two-link arm (the seed's manipulator) mounted on the platform.

Angles [rad], lengths [m]. The arm base frame is parallel to the platform
frame at the first joint.

Forward kinematics:  p = (l1 cos t1 + l2 cos(t1 + t2), l1 sin t1 + l2 sin(t1 + t2))
Manipulability:      w = sqrt(det J J^T) = |det J| = l1 l2 |sin t2|, maximal at t2 = +-pi/2.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from mobman._types import FloatArray
from mobman._validation import finite_float
from mobman.core.model import MobileManipulator
from mobman.errors import InputError, ModelError


@dataclass(frozen=True)
class PlanarTwoLinkArm:
    """A planar two-link arm.

    Attributes:
        l1, l2: link lengths [m].
        base_m: (x, y) of the first joint in the platform frame [m].
    """

    l1: float
    l2: float
    base_m: tuple[float, float] = (0.0, 0.0)

    def __post_init__(self) -> None:
        finite_float("l1", self.l1, positive=True)
        finite_float("l2", self.l2, positive=True)

    @classmethod
    def from_robot(cls, robot: MobileManipulator) -> PlanarTwoLinkArm:
        """Read l1, l2 and the arm base from a robot whose two arm joints turn about the vertical."""
        if robot.n_arm != 2:
            raise ModelError(f"a planar two-link arm needs 2 arm joints, {robot.name} has {robot.n_arm}")
        m = robot.model
        data = m.createData()
        q = pin.neutral(m)
        pin.forwardKinematics(m, data, q)
        pin.updateFramePlacements(m, data)
        j1, j2 = (m.getJointId(n) for n in robot.arm_joint_names)
        for jid in (j1, j2):
            oz = data.oMi[jid].rotation[:, 2]
            if m.joints[jid].shortname() != "JointModelRZ" or abs(oz[2]) < 1 - 1e-9:
                raise ModelError(f"arm joint '{m.names[jid]}' must be revolute about the vertical axis")
        p1, p2 = data.oMi[j1].translation, data.oMi[j2].translation
        pe = data.oMf[robot.end_effector_frame_id].translation
        return cls(
            l1=float(np.linalg.norm((p2 - p1)[:2])),
            l2=float(np.linalg.norm((pe - p2)[:2])),
            base_m=(float(p1[0]), float(p1[1])),
        )

    @property
    def reach_m(self) -> tuple[float, float]:
        """Interval of reachable distances from the first joint axis [m]."""
        return abs(self.l1 - self.l2), self.l1 + self.l2

    def forward(self, theta: FloatArray) -> FloatArray:
        """End-effector (x, y) in the arm base frame [m]."""
        t1, t12 = theta[0], theta[0] + theta[1]
        return np.array(
            [self.l1 * math.cos(t1) + self.l2 * math.cos(t12), self.l1 * math.sin(t1) + self.l2 * math.sin(t12)]
        )

    def jacobian(self, theta: FloatArray) -> FloatArray:
        """d p / d theta, (2, 2)."""
        t1, t12 = theta[0], theta[0] + theta[1]
        return np.array(
            [
                [-self.l1 * math.sin(t1) - self.l2 * math.sin(t12), -self.l2 * math.sin(t12)],
                [self.l1 * math.cos(t1) + self.l2 * math.cos(t12), self.l2 * math.cos(t12)],
            ]
        )

    def manipulability(self, theta: FloatArray) -> float:
        """w = l1 l2 |sin theta_2| [m^2]."""
        return self.l1 * self.l2 * abs(math.sin(theta[1]))

    @property
    def max_manipulability(self) -> float:
        """max w = l1 l2 [m^2], at theta_2 = +-pi/2."""
        return self.l1 * self.l2

    def inverse(self, target_m: FloatArray, elbow_sign: float) -> FloatArray | None:
        """Joint angles placing the end effector at ``target_m`` (arm base frame) on the given elbow branch.

        The branch is ``sign(theta_2) = elbow_sign``; ``None`` when the target is out of reach.
        """
        theta = self.inverse_xy(float(target_m[0]), float(target_m[1]), elbow_sign)
        return None if theta is None else np.array(theta)

    def inverse_xy(self, x: float, y: float, elbow_sign: float) -> tuple[float, float] | None:
        """:meth:`inverse` for a target (x, y) [m] in plain floats (for inner loops)."""
        l1, l2 = self.l1, self.l2
        cos_t2 = (x * x + y * y - l1 * l1 - l2 * l2) / (2.0 * l1 * l2)
        if not -1.0 <= cos_t2 <= 1.0:
            return None
        t2 = math.copysign(math.acos(cos_t2), elbow_sign)
        return math.atan2(y, x) - math.atan2(l2 * math.sin(t2), l1 + l2 * math.cos(t2)), t2

    def inverse_batch(self, targets_m: FloatArray, elbow_sign: float) -> FloatArray:
        """:meth:`inverse` for (N, 2) targets at once, (N, 2) angles.

        Targets out of reach by rounding only are put on the workspace boundary (callers check the reach first).
        """
        x, y = targets_m[:, 0], targets_m[:, 1]
        l1, l2 = self.l1, self.l2
        cos_t2 = np.clip((x * x + y * y - l1 * l1 - l2 * l2) / (2.0 * l1 * l2), -1.0, 1.0)
        t2 = np.copysign(np.arccos(cos_t2), elbow_sign)
        return np.column_stack([np.arctan2(y, x) - np.arctan2(l2 * np.sin(t2), l1 + l2 * np.cos(t2)), t2])

    def forward_batch(self, theta: FloatArray) -> FloatArray:
        """:meth:`forward` for (N, 2) angles, (N, 2) positions [m]."""
        t1, t12 = theta[:, 0], theta[:, 0] + theta[:, 1]
        return np.column_stack(
            [self.l1 * np.cos(t1) + self.l2 * np.cos(t12), self.l1 * np.sin(t1) + self.l2 * np.sin(t12)]
        )

    def joint_rates_batch(self, theta: FloatArray, ee_rates: FloatArray) -> FloatArray:
        """Joint rates theta' with J(theta) theta' = p' for (N, 2) angles and end-effector rates [m/s].

        Where the arm is singular (sin theta_2 = 0) they are the least-norm solution.
        """
        t1, t12 = theta[:, 0], theta[:, 0] + theta[:, 1]
        j00 = -self.l1 * np.sin(t1) - self.l2 * np.sin(t12)
        j01 = -self.l2 * np.sin(t12)
        j10 = self.l1 * np.cos(t1) + self.l2 * np.cos(t12)
        j11 = self.l2 * np.cos(t12)
        det = j00 * j11 - j01 * j10  # = l1 l2 sin theta_2
        px, py = ee_rates[:, 0], ee_rates[:, 1]
        regular = det != 0.0
        safe = np.where(regular, det, 1.0)
        rates = np.column_stack([(j11 * px - j01 * py) / safe, (j00 * py - j10 * px) / safe])
        for i in np.flatnonzero(~regular):
            jac = np.array([[j00[i], j01[i]], [j10[i], j11[i]]])
            rates[i] = np.linalg.lstsq(jac, ee_rates[i], rcond=None)[0]
        return rates

    def preferred_configuration(self, elbow_sign: float = -1.0) -> FloatArray:
        """The configuration of maximum manipulability with the first link straight ahead: (0, +-pi/2)."""
        if elbow_sign == 0:
            raise InputError("elbow_sign must be +1 or -1")
        return np.array([0.0, math.copysign(math.pi / 2.0, elbow_sign)])

    def preferred_point_m(self, elbow_sign: float = -1.0) -> FloatArray:
        """The end-effector position at :meth:`preferred_configuration`, in the platform frame [m]."""
        return np.asarray(self.base_m) + self.forward(self.preferred_configuration(elbow_sign))
