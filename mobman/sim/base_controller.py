"""An emulation of ros2_control's ``diff_drive_controller`` between a velocity law and the wheel drives.

The base takes a twist (v [m/s], omega [rad/s]); the controller passes it through its speed limiter (the base
profile's limits, :mod:`mobman.description.base_profile`), turns it into wheel rates and, when its last command is
older than its ``cmd_vel_timeout``, stops the base. :class:`BaseLimiter` does that on the law's wheel rates, and
counts what it changes and how long it stopped the base. Its odometry is mobman's wheel odometry
(:mod:`mobman.sim.sensing`, the same integration of the wheel encoders).
"""

from __future__ import annotations

import numpy as np

from mobman._types import FloatArray
from mobman.description.base_profile import BaseProfile

#: A change of the commanded twist by the emulated base controller counts above this [m/s or rad/s].
LIMITER_TOLERANCE = 1e-9


class BaseLimiter:
    """An emulation of a diff-drive base controller between the law's wheel rates and the wheel drives.

    The wheel rates (right, left) are turned into the twist (v, omega) = T (w_r, w_l), each axis goes through the
    profile's limiter (:meth:`mobman.description.base_profile.AxisProfile.limited`, on the last two commands it let
    through), and the limited twist back into wheel rates. :attr:`changed` counts the commands it changed by more
    than :data:`LIMITER_TOLERANCE` (a law that keeps its twist inside the profile leaves it at 0). A period without a
    new command (:meth:`idle`; commands lost on their way, :class:`mobman.sim.faults.Faults`) holds the last one until
    it is older than the profile's ``cmd_vel_timeout``; then the controller commands a stop, through its limiter (the
    base decelerates at its limits), and :attr:`stopped` counts those periods.

    Args:
        profile: the base controller's profile.
        twist_from_wheels: T, (2, 2).
        dt_s: the control period [s].
    """

    def __init__(self, profile: BaseProfile, twist_from_wheels: FloatArray, dt_s: float):
        self.profile, self.dt_s = profile, float(dt_s)
        self._t = np.asarray(twist_from_wheels, dtype=float)
        self._t_inv = np.linalg.inv(self._t)
        self.reset()

    def reset(self) -> None:
        """Start from rest: the last commands are zero, none changed."""
        self._history = [(0.0, 0.0), (0.0, 0.0)]  # the last two twists let through, the latest first
        self.changed = 0
        self.last_changed = False
        self.stopped = 0
        self._age_s = 0.0  # the age of the last command received

    def wheels(self, wheel_rates: FloatArray) -> FloatArray:
        """The wheel rates the controller sends to the drives for the law's ``wheel_rates`` [rad/s], (2,)."""
        self._age_s = 0.0
        wheels = self._limited(self._t.dot(wheel_rates))
        self.changed += self.last_changed  # the law's commands only (not the stops of idle)
        return wheels

    def idle(self) -> FloatArray | None:
        """One period without a new command: the wheel rates the controller sends now, or None while it holds.

        It holds the last command while that is at most ``cmd_vel_timeout`` old (no timeout: always); after that it
        commands the stop (0, 0) through its limiter.
        """
        self._age_s += self.dt_s
        timeout = self.profile.cmd_vel_timeout_s
        if timeout is None or self._age_s <= timeout * (1.0 + 1e-9):  # a sum of periods: not older by rounding
            return None
        self.stopped += 1
        return self._limited(np.zeros(2))

    def _limited(self, asked: FloatArray) -> FloatArray:
        """The twist ``asked`` (v, omega) through the limiter, as wheel rates; the limiter's history advances."""
        (v0, w0), (v1, w1) = self._history
        v = self.profile.linear.limited(float(asked[0]), v0, v1, self.dt_s)
        w = self.profile.angular.limited(float(asked[1]), w0, w1, self.dt_s)
        self._history = [(v, w), (v0, w0)]
        self.last_changed = abs(v - asked[0]) > LIMITER_TOLERANCE or abs(w - asked[1]) > LIMITER_TOLERANCE
        return np.asarray(self._t_inv.dot((v, w)), dtype=float)


__all__ = ["LIMITER_TOLERANCE", "BaseLimiter"]
