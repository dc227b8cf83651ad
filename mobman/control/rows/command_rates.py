"""Command-rate rows of the velocity-level QP: each commanded joint rate within its limit, less a margin.

    -(1 - m) nud_max <= nu_cmd <= (1 - m) nud_max

The velocity-level QP's unknown is the rate command nu_cmd itself (:mod:`mobman.control.velocity_qp`), so the rows
select it; m is the share of each limit kept free for the drives' tracking error (``rate_margin`` of
:class:`mobman.control.constrained.LimitOptions`).
"""

from __future__ import annotations

import numpy as np

from mobman.control.rows.base import Bounds, Level, MatrixRows, RowState, selector
from mobman.description.limits import RobotLimits


class CommandRateRows(MatrixRows):
    """The rate rows of every joint of nu with a finite velocity limit, on the rate command.

    Args:
        limits: the robot's limits, per joint of nu.
        margin: m, the share of each limit kept free [1], in [0, 1).

    Attributes:
        joints: indices in nu of the rows' joints.
        rate: their limits less the margin, (1 - m) nud_max [rad/s or m/s].
    """

    name = "command rates"
    level = Level.SOFT
    counts_binding = False

    def __init__(self, limits: RobotLimits, *, margin: float):
        velocity = limits.joints.arrays()[1]
        self.joints = np.flatnonzero(np.isfinite(velocity))
        self.rate = (1.0 - margin) * velocity[self.joints]
        self._neg_rate = -self.rate
        self._rows = selector(self.joints)
        super().__init__(np.eye(len(velocity))[self.joints])

    def bounds(self, state: RowState) -> Bounds:
        """The unconstrained command's entries (``state.u_star``) and -+(1 - m) nud_max."""
        return Bounds(state.u_star[self._rows], self._neg_rate, self.rate)
