"""Rolling constraints A(q) v = 0 of the differential drive and their null-space basis S.

The constraint rows come from Pinocchio kinematics, not from formulas for one
robot: for each driving wheel, the material point of the wheel touching the
ground has zero velocity. With the wheel centre o, its spatial velocity
(v_o, omega) and the contact point at rho = -r z below it,

    v_contact = v_o + omega x rho = (J_lin - [rho]_x J_ang) v .

Stacking the horizontal components of both wheels gives four rows of rank three:
the two lateral rows coincide for wheels on one axle. mobman keeps an
independent set, in the order of the seed's eq. (7):

    row 0: lateral velocity of the axle (no side slip, seed eq. 3),
    row 1: forward velocity of the right wheel's contact point (eq. 4),
    row 2: forward velocity of the left wheel's contact point (eq. 5).

Null-space basis (seed eq. 14, ``v = S nu``): Pinocchio's planar root velocity
is expressed in the platform frame, where the wheel geometry is fixed, so the
map from wheel rates to platform velocity is one constant 3 x 2 block G and

    S = [[G, 0], [I_2, 0], [0, I_arm]]     (rows permuted to Pinocchio's v order)

is constant: Sdot nu = 0 exactly in these coordinates (the drift appears only
in world coordinates such as the seed's, see :mod:`mobman.core.paper_coordinates`).
G is computed once from A at the neutral configuration with a rank check.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pinocchio as pin

from mobman._types import FloatArray
from mobman.core.model import MobileManipulator
from mobman.errors import ConstraintError

_RANK_TOL = 1e-9  # relative singular-value threshold; A is built from unit-scale geometry


class RollingConstraints:
    """The rolling constraints of ``robot`` and the constant null-space basis ``S``.

    Attributes:
        S: (nv, n_nu) basis with A(q) S = 0 for every q; ``v = S nu``.
        base_from_wheels: G, (3, 2), platform-frame (forward [m/s], lateral
            [m/s], yaw [rad/s]) per unit (right, left) wheel rate [rad/s].
    """

    def __init__(self, robot: MobileManipulator):
        self.robot = robot
        self._data: Any = robot.create_data()
        m = robot.model
        self._wheel_ids = [m.getJointId(robot.drive.right_joint), m.getJointId(robot.drive.left_joint)]
        a4 = self.stacked_no_slip_matrix(pin.neutral(m))
        sv: FloatArray = np.linalg.svd(a4, compute_uv=False)
        rank = int(np.sum(sv > _RANK_TOL * sv[0]))
        if rank != 3:
            raise ConstraintError(
                f"the no-slip rows of the two wheels have rank {rank}, expected 3 for a differential drive "
                f"(singular values {np.round(sv, 9).tolist()})"
            )
        a_base, a_wheels = a4[:, :3], a4[:, robot.wheel_v_indices]
        if np.linalg.matrix_rank(a_base, tol=_RANK_TOL * float(sv[0])) != 3:
            raise ConstraintError("the wheel constraints do not determine the platform velocity from the wheel rates")
        g: FloatArray = -np.linalg.lstsq(a_base, a_wheels, rcond=None)[0]
        residual = np.linalg.norm(a_base @ g + a_wheels)
        if residual > 1e-10 * max(1.0, float(np.linalg.norm(a4))):
            raise ConstraintError(f"no platform velocity satisfies the wheel constraints (residual {residual:.3g})")
        g[np.abs(g) < 1e-15] = 0.0
        self.base_from_wheels = g
        s = np.zeros((robot.nv, robot.n_nu))
        s[:3, :2] = g
        s[robot.nu_v_indices, np.arange(robot.n_nu)] = 1.0
        self.S: FloatArray = s
        self.S.setflags(write=False)

    def contact_point_jacobians(self, q: FloatArray) -> FloatArray:
        """(2, 3, nv): world-frame velocity Jacobian of each wheel's contact point (right, left)."""
        m, data = self.robot.model, self._data
        pin.computeJointJacobians(m, data, q)
        r = self.robot.drive.wheel_radius_m
        rho = np.array([0.0, 0.0, -r])
        skew = np.array([[0.0, -rho[2], rho[1]], [rho[2], 0.0, -rho[0]], [-rho[1], rho[0], 0.0]])
        out = np.empty((2, 3, m.nv))
        for k, jid in enumerate(self._wheel_ids):
            jac = pin.getJointJacobian(m, data, jid, pin.LOCAL_WORLD_ALIGNED)
            out[k] = jac[:3] - skew @ jac[3:]
        return out

    def stacked_no_slip_matrix(self, q: FloatArray) -> FloatArray:
        """(4, nv): horizontal contact-point velocity rows (right x, right y, left x, left y), rank 3."""
        jc = self.contact_point_jacobians(q)
        return np.vstack([jc[0, :2], jc[1, :2]])

    def matrix(self, q: FloatArray) -> FloatArray:
        """A(q), (3, nv): the independent rows (lateral, right rolling, left rolling), seed eq. (6)-(7)."""
        jc = self.contact_point_jacobians(q)
        c, s = q[2], q[3]
        forward, lateral = np.array([c, s]), np.array([-s, c])
        return np.vstack([lateral @ jc[0, :2], forward @ jc[0, :2], forward @ jc[1, :2]])

    def velocity(self, nu: FloatArray) -> FloatArray:
        """Pinocchio velocity v = S nu (seed eq. 14)."""
        return self.S @ nu

    def drift(self, q: FloatArray, nu: FloatArray) -> FloatArray:
        """Sdot(q, nu) nu in Pinocchio's velocity coordinates: zero, since S is constant there."""
        return np.zeros(self.robot.nv)
