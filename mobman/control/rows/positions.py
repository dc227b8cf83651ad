"""Position rows: a second-order barrier at each joint's position limits.

On h = q_max - q >= 0 (and q - q_min) the row h'' + 2 k h' + k^2 h >= 0 keeps h >= 0 for a joint that does not
approach its limit faster than k h:

    u_j <= k^2 (q_max - q_j) - 2 k qd_j,      u_j >= k^2 (q_min - q_j) - 2 k qd_j

with k the barrier rate (``position_rate``) and the limits moved inside by ``position_margin`` (the torques are
held over a control period, so the joint's mean acceleration differs from u by some d and the barrier settles d / k^2
beyond its aim; :class:`mobman.control.constrained.LimitOptions`).
"""

from __future__ import annotations

import numpy as np

from mobman.control.rows.base import Bounds, Level, MatrixRows, RowState, selector
from mobman.core.model import MobileManipulator
from mobman.description.limits import RobotLimits


class PositionRows(MatrixRows):
    """The barrier rows of every finite upper position limit, then of every finite lower one.

    Args:
        robot: the robot (where the joints of nu sit in the minimal coordinates).
        limits: its limits, per joint of nu (wheels have no position limit).
        rate: k [1/s] (> 0).
        margin: how far inside each limit the barrier aims [rad or m].

    Attributes:
        upper_joints, lower_joints: indices in nu of the joints with an upper (lower) limit.
        upper, lower: those limits moved inside by the margin [rad or m].
        upper_coords, lower_coords: the same joints' indices in the minimal coordinates.
        rate: k [1/s].
    """

    name = "positions"
    level = Level.SOFT_LAST  # physical stops: softened last, with the clearances, after rates and the platform
    counts_binding = False

    def __init__(self, robot: MobileManipulator, limits: RobotLimits, *, rate: float, margin: float):
        _, _, lower, upper = limits.joints.arrays()
        coord_index = np.asarray(robot.nu_v_indices, dtype=int)
        self.upper_joints = np.flatnonzero(np.isfinite(upper))
        self.lower_joints = np.flatnonzero(np.isfinite(lower))
        self.upper = upper[self.upper_joints] - margin
        self.lower = lower[self.lower_joints] + margin
        self.upper_coords = coord_index[self.upper_joints]
        self.lower_coords = coord_index[self.lower_joints]
        self.rate = float(rate)
        # both sides at once: the barrier k^2 (limit - q) - 2 k qd of every row, then a lower row's upper side and an
        # upper row's lower side pushed to infinity (adding 0 leaves a bound exactly as it is)
        n_up, n_lo = len(self.upper_joints), len(self.lower_joints)
        self._joints = np.concatenate([self.upper_joints, self.lower_joints])
        self._limit = np.concatenate([self.upper, self.lower])
        self._q, self._qd = selector(np.concatenate([self.upper_coords, self.lower_coords])), selector(self._joints)
        self._to_lower = np.concatenate([np.full(n_up, -np.inf), np.zeros(n_lo)])
        self._to_upper = np.concatenate([np.zeros(n_up), np.full(n_lo, np.inf)])
        self._k_squared, self._two_k = self.rate * self.rate, 2.0 * self.rate
        super().__init__(np.eye(robot.n_nu)[self._joints])

    def bounds(self, state: RowState) -> Bounds:
        """u*'s entries of the upper rows, then of the lower ones, and k^2 (q_lim - q) - 2 k qd."""
        barrier = self._limit - state.coords[self._q]
        barrier *= self._k_squared
        barrier -= self._two_k * state.nu[self._qd]
        return Bounds(state.u_star[self._qd], barrier + self._to_lower, barrier + self._to_upper)
