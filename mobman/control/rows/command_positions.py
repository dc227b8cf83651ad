"""Command-position rows of the velocity-level QP: a first-order barrier on each joint's distance to its limits.

For h = q_max - q >= 0 (and q - q_min) the rows

    k (q_min - q) <= nu_cmd <= k (q_max - q)

make h' >= -k h: a joint approaches its limit no faster than exp(-k t), so a robot whose joints follow their
commands never passes it. k [1/s] is ``position_rate`` of :class:`mobman.control.constrained.LimitOptions` (the rate
of the torque law's second-order barrier); the limits are narrowed by ``position_margin`` on each side.
Continuous joints and prismatic joints without limits have no rows.
"""

from __future__ import annotations

import numpy as np

from mobman.control.rows.base import Bounds, Level, MatrixRows, RowState, selector
from mobman.core.model import MobileManipulator
from mobman.description.limits import RobotLimits


class CommandPositionRows(MatrixRows):
    """The barrier rows of every joint of nu with a finite position limit, on the rate command.

    Args:
        robot: the robot (where each joint of nu is in the minimal coordinates).
        limits: its limits, per joint of nu.
        rate: k [1/s], > 0.
        margin: the distance kept from each limit [rad or m], >= 0.

    Attributes:
        joints: indices in nu of the rows' joints.
        coords: their indices in the minimal coordinates.
        lower_m, upper_m: their limits, narrowed by the margin [rad or m] (-inf, +inf on a side without one).
        rate: k [1/s].
    """

    name = "command positions"
    level = Level.SOFT
    counts_binding = False

    def __init__(self, robot: MobileManipulator, limits: RobotLimits, *, rate: float, margin: float):
        _, _, lower, upper = limits.joints.arrays()
        self.joints = np.flatnonzero(np.isfinite(lower) | np.isfinite(upper))
        self.coords = np.asarray(robot.nu_v_indices, dtype=int)[self.joints]
        self.lower_m = lower[self.joints] + margin  # -inf stays -inf: no row on that side
        self.upper_m = upper[self.joints] - margin
        self.rate = float(rate)
        self._rows = selector(self.joints)
        self._coords = selector(self.coords)
        super().__init__(np.eye(robot.n_nu)[self.joints])

    def bounds(self, state: RowState) -> Bounds:
        """The unconstrained command's entries and k (q_min - q), k (q_max - q)."""
        q = state.coords[self._coords]
        return Bounds(state.u_star[self._rows], self.rate * (self.lower_m - q), self.rate * (self.upper_m - q))
