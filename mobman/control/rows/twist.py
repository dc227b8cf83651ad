"""Twist rows: the platform's twist kept inside its base controller's profile, at velocity or torque level.

The twist (v, omega) = T (w_r, w_l) (P0's forward speed [m/s], the yaw rate [rad/s];
:func:`mobman.control.velocity.twist_from_wheels`) is limited per axis by a
:class:`mobman.description.base_profile.AxisProfile`: a range [v_min, v_max] and, after a command v0, a change
within [dv_lo(v0), dv_hi(v0)] per period dt (the forward and reverse accelerations and decelerations).

Velocity level (the unknown is the rate command nu_cmd): with v0 the previous twist command, one row per axis

    max(v_min, v0 + dv_lo(v0)) + eps <= T nu_cmd[:2] <= min(v_max, v0 + dv_hi(v0)) - eps

so that the base controller's limiter, which applies the same limits to the same commands, has nothing to change
(eps = :data:`COMMAND_MARGIN`, the QP's rounding). The law tells the rows each command it sends
(:meth:`TwistRows.accept`); a run starts from rest (v0 = 0). These rows are hard (:class:`Level` HARD): where the
others cannot all be met, the QP relaxes them and never these, which the robot's own limiter would enforce anyway
(the interval is never empty: v0 lies inside [v_min, v_max] and a change of 0 is always allowed).

Torque level (the unknown is u = nu'; the base controller is not in the loop, the profile bounds the motion): with v
the measured twist, two rows per axis

    (v_min - v) / dt <= T u[:2] <= (v_max - v) / dt        the speed after the next period
    dv_lo(v) / dt    <= T u[:2] <= dv_hi(v) / dt           the acceleration, by the direction of motion

The profile's jerk limits are not rows (they bound the change of the change, which the controller limits only while
it grows); a drive that emulates the controller counts what they change.
"""

from __future__ import annotations

from typing import Literal

import numpy as np

from mobman._types import FloatArray
from mobman.control.rows.base import Bounds, Level, MatrixRows, RowState
from mobman.description.base_profile import BaseProfile

#: What the velocity-level rows keep from each bound [m/s or rad/s]: room for the QP's rounding, so that commands
#: the law sends are inside the profile, not on it.
COMMAND_MARGIN = 1e-6


class TwistRows(MatrixRows):
    """The rows of a base profile on the wheel rates (module docstring).

    Args:
        profile: the base controller's profile.
        twist_from_wheels: T, (2, 2): (v, omega) per wheel rate (right, left).
        n_nu: the number of inputs (the wheels first).
        dt_s: the control period [s].
        interface: "velocity" (rows on the rate command) or "torque" (rows on u = nu').

    Attributes:
        profile, dt_s, interface: as given.
        previous: the last twist command the law sent, (v, omega) (velocity level).
    """

    name = "twist"
    level = Level.SOFT
    counts_binding = False

    def __init__(
        self,
        profile: BaseProfile,
        twist_from_wheels: FloatArray,
        n_nu: int,
        *,
        dt_s: float,
        interface: Literal["velocity", "torque"] = "velocity",
    ):
        self.profile, self.dt_s, self.interface = profile, float(dt_s), interface
        if interface == "velocity":  # the base's own limiter would clip a relaxed row: never relaxed
            self.level = Level.HARD
        self._t = np.asarray(twist_from_wheels, dtype=float)
        rows = np.zeros((2, n_nu))
        rows[:, :2] = self._t
        self.previous = (0.0, 0.0)
        super().__init__(rows if interface == "velocity" else np.vstack([rows, rows]))

    def reset(self) -> None:
        """A run starts from rest."""
        self.previous = (0.0, 0.0)

    def accept(self, twist: FloatArray) -> None:
        """Take ``twist`` (v [m/s], omega [rad/s]) as the command sent this period."""
        self.previous = (float(twist[0]), float(twist[1]))

    def bounds(self, state: RowState) -> Bounds:
        """T times the unknown's wheels at the unconstrained solution, and the bounds of the module docstring."""
        values = self._matrix.dot(state.u_star)
        axes = (self.profile.linear, self.profile.angular)
        dt = self.dt_s
        if self.interface == "velocity":
            lower, upper = np.empty(2), np.empty(2)
            for i, (axis, v0) in enumerate(zip(axes, self.previous)):
                v_lo, v_hi = axis.velocity_bounds()
                dv_lo, dv_hi = axis.change_bounds(v0, dt)
                lower[i] = max(v_lo, v0 + dv_lo) + COMMAND_MARGIN
                upper[i] = min(v_hi, v0 + dv_hi) - COMMAND_MARGIN
            return Bounds(values, np.minimum(lower, upper), np.maximum(lower, upper))
        now = self._t.dot(state.nu[:2])
        speed = [axis.velocity_bounds() for axis in axes]
        change = [axis.change_bounds(float(v), dt) for axis, v in zip(axes, now)]
        lo = [(speed[i][0] - now[i]) / dt for i in (0, 1)] + [change[i][0] / dt for i in (0, 1)]
        hi = [(speed[i][1] - now[i]) / dt for i in (0, 1)] + [change[i][1] / dt for i in (0, 1)]
        return Bounds(values, np.array(lo), np.array(hi))
