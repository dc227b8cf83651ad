"""Rate rows: each joint rate stays within its limit, approached no faster than with a time constant.

    -(1 - m) nud_max <= nu + u T <= (1 - m) nud_max

with T = max(dt, rate_horizon_s) and m the share of each limit kept free (``rate_margin`` of
:class:`mobman.control.constrained.LimitOptions`): a first-order barrier, so a rate at its limit needs no braking
beyond what holds it there; the torques are held over a control period while the acceleration drifts with the
state, so the rows aim below the limit.
"""

from __future__ import annotations

import numpy as np

from mobman.control.rows.base import Bounds, Level, MatrixRows, RowState, selector
from mobman.description.limits import RobotLimits


class RateRows(MatrixRows):
    """The rate rows of every joint of nu with a finite velocity limit.

    Args:
        limits: the robot's limits, per joint of nu.
        horizon_s: T [s] (the caller takes max(dt, rate_horizon_s)).
        margin: m, the share of each limit kept free [1], in [0, 1).

    Attributes:
        joints: indices in nu of the rows' joints.
        rate: their limits less the margin, (1 - m) nud_max [rad/s or m/s].
        horizon_s: T [s].
    """

    name = "rates"
    level = Level.SOFT
    counts_binding = False

    def __init__(self, limits: RobotLimits, *, horizon_s: float, margin: float):
        velocity = limits.joints.arrays()[1]
        self.joints = np.flatnonzero(np.isfinite(velocity))
        self.rate = (1.0 - margin) * velocity[self.joints]
        self.horizon_s = float(horizon_s)
        self._neg_rate = -self.rate
        self._rows = selector(self.joints)
        super().__init__(np.eye(len(velocity))[self.joints])

    def bounds(self, state: RowState) -> Bounds:
        """u*'s entries and ((-+(1 - m) nud_max) - nu) / T."""
        rows = self._rows
        nu_rows = state.nu[rows]
        lower = np.subtract(self._neg_rate, nu_rows)
        lower /= self.horizon_s
        upper = np.subtract(self.rate, nu_rows)
        upper /= self.horizon_s
        return Bounds(state.u_star[rows], lower, upper)
