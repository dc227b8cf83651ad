"""Command-position rows of the velocity-level QP: a first-order barrier on each joint's distance to its limits.

For h = q_max - q >= 0 (and q - q_min) the rows

    k (q_min - q) <= nu_cmd <= k (q_max - q)

make h' >= -k h: a joint approaches its limit no faster than exp(-k t), so a robot whose joints follow their
commands never passes it. k [1/s] is ``position_rate`` of :class:`mobman.control.constrained.LimitOptions` (the rate
of the torque law's second-order barrier); the limits are narrowed by ``position_margin`` on each side.
Continuous joints and prismatic joints without limits have no rows.

With a command acceleration limit a [rad/s^2 or m/s^2] on a joint (:mod:`mobman.control.rows.command_accelerations`)
its barrier is also a braking curve: for h > 0

    nu_cmd <= min(k h, sqrt(c h)),   c = a / 2

(and the mirror for the lower limit). Along sqrt(c h) the command falls at c / 2 as the joint comes in, and along
k h at k^2 h <= c where k h is the smaller (h <= c / k^2): the barrier never asks a joint to brake faster than
a / 2, so the acceleration rows always leave it room (without this, a joint coming in fast asks for k |nu| of
deceleration, beyond a, and the rows cannot all be met). Beyond a limit (h < 0) the row is k h as before, and where
it asks for more than the other side's braking curve allows the two bounds are swapped (their interval is never
empty: a row with lower > upper cannot be met even when it is soft).
"""

from __future__ import annotations

import numpy as np

from mobman._types import FloatArray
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
        accelerations: the command acceleration limit a per joint of nu [rad/s^2 or m/s^2] (inf: none), for the
            braking curves of the module docstring; None: none.

    Attributes:
        joints: indices in nu of the rows' joints.
        coords: their indices in the minimal coordinates.
        lower_m, upper_m: their limits, narrowed by the margin [rad or m] (-inf, +inf on a side without one).
        rate: k [1/s].
        braking: c = a / 2 per row [rad/s^2 or m/s^2] (None: no braking curves).
    """

    name = "command positions"
    level = Level.SOFT_LAST  # physical stops: softened last, with the clearances, after rates and the platform
    counts_binding = False

    def __init__(
        self,
        robot: MobileManipulator,
        limits: RobotLimits,
        *,
        rate: float,
        margin: float,
        accelerations: FloatArray | None = None,
    ):
        _, _, lower, upper = limits.joints.arrays()
        self.joints = np.flatnonzero(np.isfinite(lower) | np.isfinite(upper))
        self.coords = np.asarray(robot.nu_v_indices, dtype=int)[self.joints]
        self.lower_m = lower[self.joints] + margin  # -inf stays -inf: no row on that side
        self.upper_m = upper[self.joints] - margin
        self.rate = float(rate)
        self.braking = None if accelerations is None else 0.5 * np.asarray(accelerations, dtype=float)[self.joints]
        self._rows = selector(self.joints)
        self._coords = selector(self.coords)
        super().__init__(np.eye(robot.n_nu)[self.joints])

    def bounds(self, state: RowState) -> Bounds:
        """The unconstrained command's entries and k (q_min - q), k (q_max - q)."""
        q = state.coords[self._coords]
        up, down = self.upper_m - q, q - self.lower_m  # the distances to the limits, h
        upper, lower = self.rate * up, -self.rate * down
        if self.braking is not None:  # the braking curves sqrt(c h) where h > 0 (module docstring)
            c = self.braking
            upper = np.where(up > 0.0, np.minimum(upper, np.sqrt(c * np.maximum(up, 0.0))), upper)
            lower = np.where(down > 0.0, np.maximum(lower, -np.sqrt(c * np.maximum(down, 0.0))), lower)
            # a joint beyond one limit is pushed back faster than the braking curve of the other may allow
            lower, upper = np.minimum(lower, upper), np.maximum(lower, upper)
        return Bounds(state.u_star[self._rows], lower, upper)
