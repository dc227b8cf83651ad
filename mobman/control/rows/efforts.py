"""Effort rows: each actuator within its effort limit (eq. 18).

    -tau_max <= H u + S^T h <= tau_max

The values at u* are the unconstrained law's torques tau* = H u* + S^T h; the matrix is H's rows, formed only
when the QP is solved. The rows are hard: with H positive definite they can always be met.
"""

from __future__ import annotations

import numpy as np

from mobman._types import FloatArray
from mobman.control.rows.base import Bounds, Level, RowState, selector
from mobman.description.limits import RobotLimits


class EffortRows:
    """The effort rows of every joint of nu with a finite effort limit.

    Args:
        limits: the robot's limits (:func:`mobman.description.limits.urdf_limits`), per joint of nu.

    Attributes:
        joints: indices in nu of the rows' joints.
        effort: their effort limits tau_max [N m or N].
    """

    name = "efforts"
    level = Level.HARD
    counts_binding = False

    def __init__(self, limits: RobotLimits):
        effort = limits.joints.arrays()[0]
        self.joints = np.flatnonzero(np.isfinite(effort))
        self.effort = effort[self.joints]
        self._rows = selector(self.joints)
        self._lower = -self.effort

    def bounds(self, state: RowState) -> Bounds:
        """tau*'s entries and their limits, -tau_max and tau_max."""
        return Bounds(state.tau_star[self._rows], self._lower, self.effort)

    def matrix(self, state: RowState) -> FloatArray:
        """H's rows of the limited joints (dtau / du)."""
        inertia: FloatArray = state.inertia()[self._rows]
        return inertia

    def clip(self, tau: FloatArray) -> None:
        """Clip ``tau`` in place at the limits (the solver's rounding may leave it a hair outside)."""
        rows = self._rows
        tau[rows] = np.minimum(np.maximum(tau[rows], self._lower), self.effort)
