"""The bounds of a plan's motion: the base controller's profile where it gives them, else the URDF's wheels."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from mobman._validation import finite_float
from mobman.core.model import MobileManipulator
from mobman.description.base_profile import BaseProfile
from mobman.description.limits import top_acceleration_m_s2, top_speed_m_s
from mobman.errors import InputError


@dataclass(frozen=True)
class MotionLimits:
    """The bounds of the plan's motion (module docstring); each [lower, upper].

    Attributes:
        speed_m_s: v's range [m/s] (the base profile's, the reverse limit included).
        acceleration_m_s2: a's range [m/s^2].
        yaw_rate_rad_s: omega's range [rad/s].
        yaw_acceleration_rad_s2: alpha's range [rad/s^2].
        wheel_speed_m_s: r w_max, the fastest a wheel's rim may move [m/s]; inf without a limit.
        half_track_m: b, half the wheels' separation [m].
    """

    speed_m_s: tuple[float, float]
    acceleration_m_s2: tuple[float, float]
    yaw_rate_rad_s: tuple[float, float]
    yaw_acceleration_rad_s2: tuple[float, float]
    wheel_speed_m_s: float
    half_track_m: float

    def __post_init__(self) -> None:
        for name in ("speed_m_s", "acceleration_m_s2", "yaw_rate_rad_s", "yaw_acceleration_rad_s2"):
            low, high = getattr(self, name)
            if not (math.isfinite(low) and math.isfinite(high)) or not low <= 0.0 <= high or low == high:
                raise InputError(f"the plan's {name} range must be finite and hold 0, got [{low}, {high}]")
        if not self.wheel_speed_m_s > 0.0:
            raise InputError(f"the plan's wheel_speed_m_s must be > 0, got {self.wheel_speed_m_s}")
        finite_float("the plan's half_track_m", self.half_track_m, positive=True)


def motion_limits(robot: MobileManipulator, profile: BaseProfile | None) -> MotionLimits:
    """The plan's bounds for ``robot``: its base controller's ``profile`` where it gives them, else the URDF's.

    v's and omega's ranges from the profile's velocity limits; a's and alpha's from its acceleration limits, the
    range every sign case of the limiter allows (:class:`mobman.description.base_profile.AxisProfile`). Without a
    profile (or a group of it): v within the wheels' rim speed r w_max, omega within r w_max / b, a and alpha within
    the wheels' effort bound (:func:`mobman.description.limits.top_acceleration_m_s2`; alpha that over b).
    :class:`InputError` when the URDF gives neither.
    """
    drive = robot.drive
    rim, top = top_speed_m_s(robot), top_acceleration_m_s2(robot)
    b = drive.half_track_m

    def axis(
        profile_axis: Any, speed: float | None, acceleration: float | None, name: str
    ) -> tuple[tuple[float, float], tuple[float, float]]:
        v = profile_axis.velocity_bounds() if profile_axis is not None else (-math.inf, math.inf)
        if not all(map(math.isfinite, v)):
            if speed is None:
                raise InputError(
                    f"a plan needs {name}'s speed limits: give a base profile or the wheels' velocity limits"
                )
            v = (-speed, speed)
        if profile_axis is not None and profile_axis.max_acceleration is not None:
            a = profile_axis
            lo = max(a.max_deceleration, a.max_acceleration_reverse)
            hi = min(a.max_acceleration, a.max_deceleration_reverse)
            return v, (lo, hi)
        if acceleration is None:
            raise InputError(f"a plan needs {name}'s acceleration limits: give a base profile or the wheels' efforts")
        return v, (-acceleration, acceleration)

    linear, angular = (None, None) if profile is None else (profile.linear, profile.angular)
    v, a = axis(linear, rim, top, "v")
    w, alpha = axis(angular, None if rim is None else rim / b, None if top is None else top / b, "omega")
    return MotionLimits(v, a, w, alpha, math.inf if rim is None else rim, b)
