"""Platform rows: the speed and acceleration limits of the platform's reference point P0 and of its yaw.

For P0's forward velocity v = g_v . (w_r, w_l) and the yaw rate omega = g_w . (w_r, w_l) (per wheel rate, from
the rolling constraints' G: g_v = G_x - p0_y G_omega, g_w = G_omega; P0 the wheel axle's midpoint), each limit
given is one row on u:

    |v + a_v dt| <= v_max          speed over the next control period: (-+v_max - v) / dt <= g_v . u_wheels
    |a_v| <= a_max                 acceleration:                         -+a_max          <= g_v . u_wheels

and the same for the yaw with omega_max and alpha_max.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from mobman._types import FloatArray
from mobman.control.rows.base import Bounds, Level, MatrixRows, RowState
from mobman.description.limits import RobotLimits

#: Row kinds: a speed over the next period, or an acceleration.
SPEED, ACCELERATION = 0, 1


class PlatformRows(MatrixRows):
    """One row per platform limit given in ``limits.platform``.

    Args:
        limits: the robot's limits.
        base_from_wheels: G, the platform-frame (forward, lateral, yaw) rates per wheel rate, (3, 2).
        axle_midpoint_m: P0 in the platform frame [m], (2,).
        n_nu: the number of inputs.
        dt_s: the control period [s].

    Attributes:
        rows: the rows' matrix on u, (k, n_nu) (zero on the arm).
        kinds: :data:`SPEED` or :data:`ACCELERATION` per row.
        bound: v_max, omega_max [m/s, rad/s] or a_max, alpha_max [m/s^2, rad/s^2] per row.
        dt_s: the control period [s].
    """

    name = "platform"
    level = Level.SOFT
    counts_binding = False

    def __init__(
        self, limits: RobotLimits, base_from_wheels: FloatArray, axle_midpoint_m: ArrayLike, n_nu: int, *, dt_s: float
    ):
        g = np.asarray(base_from_wheels, dtype=float)
        forward = np.zeros(n_nu)
        p0_y = float(np.asarray(axle_midpoint_m, dtype=float)[1])
        forward[:2] = g[0] - p0_y * g[2]  # P0's forward velocity per wheel rate
        yaw = np.zeros(n_nu)
        yaw[:2] = g[2]
        p = limits.platform
        given = [
            (value, row, kind)
            for value, row, kind in (
                (p.linear_speed_m_s, forward, SPEED),
                (p.angular_speed_rad_s, yaw, SPEED),
                (p.linear_acceleration_m_s2, forward, ACCELERATION),
                (p.angular_acceleration_rad_s2, yaw, ACCELERATION),
            )
            if value is not None
        ]
        self.rows = np.array([row for _, row, _ in given]).reshape(len(given), n_nu)
        self.kinds = np.array([kind for _, _, kind in given], dtype=int)
        self.bound = np.array([float(value) for value, _, _ in given])
        self.dt_s = float(dt_s)
        speed = self.kinds == SPEED
        # the bounds' change per unit of the row's value now, and the bounds at rest
        self.rate_per_s = np.where(speed, 1.0 / self.dt_s, 0.0)
        self.upper_at_rest = np.where(speed, self.bound / self.dt_s, self.bound)
        self._lower_at_rest = -self.upper_at_rest
        super().__init__(self.rows)

    def bounds(self, state: RowState) -> Bounds:
        """The rows at u* and their bounds: (-+bound - now) / dt for a speed, -+bound for an acceleration."""
        now = self.rows.dot(state.nu)
        now *= self.rate_per_s
        return Bounds(
            self.rows.dot(state.u_star), np.subtract(self._lower_at_rest, now), np.subtract(self.upper_at_rest, now)
        )
