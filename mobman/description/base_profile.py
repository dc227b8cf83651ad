"""A differential-drive base as its base controller takes commands: limits, command timeout and wheel geometry.

A stock mobile base is commanded by a twist (v, omega): P0's forward speed [m/s] and the yaw rate [rad/s].
ros2_control's ``diff_drive_controller`` passes each command through a speed limiter before it turns it into wheel
rates; a :class:`BaseProfile` holds that limiter's parameters, read from the controller's YAML file in its own
parameter names (:func:`load_base_profile`), and :meth:`AxisProfile.limited` does what the limiter does, so that a
law can keep its twist inside the profile and a simulation can count the commands the robot's own limiter would have
changed.

Per axis (``linear.x``: v; ``angular.z``: omega), with v0 and v1 the last two commands the limiter let through and dt
the period, the limiter applies, in this order:

    jerk          only while the command's change grows:  min_jerk dt^2 <= (v - v0) - (v0 - v1) <= max_jerk dt^2
    acceleration  v0 > 0:  max_deceleration dt         <= v - v0 <= max_acceleration dt
                  v0 < 0:  max_acceleration_reverse dt <= v - v0 <= max_deceleration_reverse dt
                  v0 = 0:  max_acceleration_reverse dt <= v - v0 <= max_acceleration dt
    velocity      min_velocity <= v <= max_velocity

Signs as the controller takes them: ``max_acceleration``, ``max_deceleration_reverse`` and ``max_jerk`` >= 0,
``max_deceleration``, ``max_acceleration_reverse`` and ``min_jerk`` <= 0. A limit not given is, as in the controller:
``min_velocity`` = -``max_velocity``; ``max_acceleration_reverse`` = -``max_acceleration``; ``max_deceleration`` =
``max_acceleration_reverse``; ``max_deceleration_reverse`` = ``max_acceleration``; ``min_jerk`` = -``max_jerk``; a
group whose maximum is not given is off. The older names are read too: ``min_acceleration`` (both the forward
deceleration and the reverse acceleration) and the ``has_velocity_limits``, ``has_acceleration_limits`` and
``has_jerk_limits`` switches (a group switched off is off; without a switch a group is on when its maximum is given).
``cmd_vel_timeout`` [s]: the base stops when the last command is older. ``wheel_radius``, ``wheel_separation`` [m]: the
geometry the controller converts with (:meth:`BaseProfile.check_robot` compares it with the robot's model).
"""

from __future__ import annotations

import dataclasses
import math
import warnings
from collections.abc import Mapping
from dataclasses import dataclass, field
from importlib.resources import files
from pathlib import Path
from typing import Any

from mobman.description.yaml_source import read_yaml
from mobman.errors import BaseProfileWarning, InputError

#: The per-axis parameters, in diff_drive_controller's names.
AXIS_KEYS = (
    "min_velocity", "max_velocity", "max_acceleration", "max_deceleration", "max_acceleration_reverse",
    "max_deceleration_reverse", "min_jerk", "max_jerk",
)  # fmt: skip
_SWITCHES = ("has_velocity_limits", "has_acceleration_limits", "has_jerk_limits")
_SIGNS = {
    "max_velocity": None, "min_velocity": None, "max_acceleration": 1, "max_deceleration_reverse": 1, "max_jerk": 1,
    "max_deceleration": -1, "max_acceleration_reverse": -1, "min_jerk": -1,
}  # fmt: skip
#: Relative difference between a profile's wheel geometry and the robot's above which :meth:`check_robot` warns.
GEOMETRY_TOLERANCE = 0.01


@dataclass(frozen=True)
class AxisProfile:
    """The limiter of one axis of the twist (module docstring); every field in diff_drive_controller's name.

    Attributes:
        min_velocity, max_velocity: the command's range [m/s or rad/s].
        max_acceleration: the largest increase while moving forward or from rest [m/s^2 or rad/s^2], >= 0.
        max_deceleration: the largest decrease while moving forward (<= 0).
        max_acceleration_reverse: the largest decrease while moving backward or from rest (<= 0).
        max_deceleration_reverse: the largest increase while moving backward (>= 0).
        min_jerk, max_jerk: the change of the command's change per period squared [m/s^3 or rad/s^3].

    Missing limits are filled in as the controller fills them (module docstring); None: the group is off.
    """

    min_velocity: float | None = None
    max_velocity: float | None = None
    max_acceleration: float | None = None
    max_deceleration: float | None = None
    max_acceleration_reverse: float | None = None
    max_deceleration_reverse: float | None = None
    min_jerk: float | None = None
    max_jerk: float | None = None

    def __post_init__(self) -> None:
        for key in AXIS_KEYS:
            value = getattr(self, key)
            if value is None:
                continue
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
                raise InputError(f"base profile {key} must be a finite number, got {value!r}")
            sign = _SIGNS[key]
            if sign is not None and value * sign < 0:
                raise InputError(f"base profile {key} must be {'>=' if sign > 0 else '<='} 0, got {value}")
            object.__setattr__(self, key, float(value))
        self._fill()
        if self.max_velocity is not None and self.min_velocity is not None and self.min_velocity > self.max_velocity:
            raise InputError(f"base profile min_velocity {self.min_velocity} is above max_velocity {self.max_velocity}")

    def _fill(self) -> None:
        """The limits not given, filled in as the controller does; a group without its maximum switched off."""
        fill = object.__setattr__
        if self.max_velocity is None:
            fill(self, "min_velocity", None)
        elif self.min_velocity is None:
            fill(self, "min_velocity", -self.max_velocity)
        if self.max_acceleration is None:
            for key in ("max_deceleration", "max_acceleration_reverse", "max_deceleration_reverse"):
                fill(self, key, None)
        else:
            if self.max_acceleration_reverse is None:
                fill(self, "max_acceleration_reverse", -self.max_acceleration)
            if self.max_deceleration is None:
                fill(self, "max_deceleration", self.max_acceleration_reverse)
            if self.max_deceleration_reverse is None:
                fill(self, "max_deceleration_reverse", self.max_acceleration)
        if self.max_jerk is None:
            fill(self, "min_jerk", None)
        elif self.min_jerk is None:
            fill(self, "min_jerk", -self.max_jerk)

    def velocity_bounds(self) -> tuple[float, float]:
        """(lowest, highest) command [m/s or rad/s]; infinite without velocity limits."""
        if self.max_velocity is None or self.min_velocity is None:
            return -math.inf, math.inf
        return self.min_velocity, self.max_velocity

    def deceleration_limit(self) -> float | None:
        """How fast the limiter lets a motion of either sign be braked [m/s^2 or rad/s^2].

        The smaller of -``max_deceleration`` and ``max_deceleration_reverse``; None without acceleration limits.
        """
        if self.max_deceleration is None or self.max_deceleration_reverse is None:
            return None
        return min(-self.max_deceleration, self.max_deceleration_reverse)

    def change_bounds(self, previous: float, dt_s: float) -> tuple[float, float]:
        """(lowest, highest) change of the command over one period ``dt_s`` after ``previous`` [m/s or rad/s]."""
        if self.max_acceleration is None:
            return -math.inf, math.inf
        assert self.max_deceleration is not None and self.max_acceleration_reverse is not None
        assert self.max_deceleration_reverse is not None
        if previous > 0.0:
            return self.max_deceleration * dt_s, self.max_acceleration * dt_s
        if previous < 0.0:
            return self.max_acceleration_reverse * dt_s, self.max_deceleration_reverse * dt_s
        return self.max_acceleration_reverse * dt_s, self.max_acceleration * dt_s

    def limited(self, command: float, previous: float, before_previous: float, dt_s: float) -> float:
        """The command the controller's limiter lets through: jerk, then acceleration, then velocity.

        The limits are those of the module docstring; ``previous`` and ``before_previous`` are the last two commands
        the limiter let through [m/s or rad/s], ``dt_s`` the period [s].
        """
        v = float(command)
        if self.max_jerk is not None and self.min_jerk is not None:
            dv, dv0 = v - previous, previous - before_previous
            if (dv - dv0) * dv > 0.0:  # the change grows: jerk limited
                dt2 = dt_s * dt_s
                v = previous + dv0 + min(max(dv - dv0, self.min_jerk * dt2), self.max_jerk * dt2)
        lo, hi = self.change_bounds(previous, dt_s)
        v = previous + min(max(v - previous, lo), hi)
        lo, hi = self.velocity_bounds()
        return min(max(v, lo), hi)


@dataclass(frozen=True)
class BaseProfile:
    """A differential-drive base controller's parameters (module docstring).

    Attributes:
        linear: the limiter of P0's forward speed v (``linear.x``) [m/s, m/s^2, m/s^3].
        angular: the limiter of the yaw rate omega (``angular.z``) [rad/s, rad/s^2, rad/s^3].
        cmd_vel_timeout_s: the base stops when its last command is older than this [s] (None: never).
        wheel_radius_m, wheel_separation_m: the geometry the controller converts a twist with [m] (None: not given).
        source: where the profile was read from.
    """

    linear: AxisProfile = field(default_factory=AxisProfile)
    angular: AxisProfile = field(default_factory=AxisProfile)
    cmd_vel_timeout_s: float | None = None
    wheel_radius_m: float | None = None
    wheel_separation_m: float | None = None
    source: str = "given in code"

    def __post_init__(self) -> None:
        for name in ("linear", "angular"):
            if not isinstance(getattr(self, name), AxisProfile):
                raise InputError(f"base profile {name} must be an AxisProfile, got {getattr(self, name)!r}")
        for name in ("cmd_vel_timeout_s", "wheel_radius_m", "wheel_separation_m"):
            value = getattr(self, name)
            if value is None:
                continue
            number = isinstance(value, (int, float)) and not isinstance(value, bool)
            if not number or not (math.isfinite(value) and value > 0):
                raise InputError(f"base profile {name} must be a finite number > 0, got {value!r}")
            object.__setattr__(self, name, float(value))

    def deceleration_limits(self) -> tuple[float, float] | None:
        """(v's, omega's) :meth:`AxisProfile.deceleration_limit`, or None when either axis has none."""
        v, w = self.linear.deceleration_limit(), self.angular.deceleration_limit()
        return None if v is None or w is None else (v, w)

    def check_robot(self, wheel_radius_m: float, wheel_separation_m: float, robot_name: str = "the robot") -> None:
        """Warn when the profile's wheel geometry differs from the robot's model.

        A :class:`mobman.errors.BaseProfileWarning` is issued when the wheel radius or separation [m] differs by more
        than :data:`GEOMETRY_TOLERANCE` (relative): the base would then turn twists into other wheel rates than the
        law expects.
        """
        for what, given, model in (
            ("wheel_radius", self.wheel_radius_m, wheel_radius_m),
            ("wheel_separation", self.wheel_separation_m, wheel_separation_m),
        ):
            if given is not None and abs(given - model) > GEOMETRY_TOLERANCE * model:
                warnings.warn(
                    f"the base profile ({self.source}) has {what} {given:g} m, {robot_name}'s model {model:g} m: "
                    "the base controller will turn twists into other wheel rates than the law expects",
                    BaseProfileWarning,
                    stacklevel=2,
                )


def _flatten(data: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """Nested mappings as dotted keys ({"linear": {"x": {"max_velocity": 1}}} -> {"linear.x.max_velocity": 1})."""
    out: dict[str, Any] = {}
    for key, value in data.items():
        name = f"{prefix}{key}"
        if isinstance(value, Mapping):
            out.update(_flatten(value, f"{name}."))
        else:
            out[name] = value
    return out


def _parameters(data: Any, where: str) -> dict[str, Any]:
    """The controller's parameters, flattened: under ``<controller>: ros__parameters:`` or at the top level."""
    if not isinstance(data, Mapping):
        raise InputError(f"{where} is not a YAML mapping of diff_drive_controller parameters")
    if len(data) == 1:
        (inner,) = data.values()
        if isinstance(inner, Mapping) and "ros__parameters" in inner:
            data = inner["ros__parameters"]
    elif "ros__parameters" in data:
        data = data["ros__parameters"]
    if not isinstance(data, Mapping):
        raise InputError(f"{where}: ros__parameters is not a mapping")
    return _flatten(data)


def _axis(params: dict[str, Any], axis: str, where: str) -> AxisProfile:
    """One axis's limiter from the flattened parameters under ``axis`` ("linear.x" or "angular.z")."""
    mine = {k[len(axis) + 1 :]: v for k, v in params.items() if k.startswith(axis + ".")}
    known = {*AXIS_KEYS, *_SWITCHES, "min_acceleration"}
    unknown = sorted(set(mine) - known)
    if unknown:
        raise InputError(f"{where}: unknown parameter {axis}.{unknown[0]} (known: {', '.join(sorted(known))})")
    for switch in _SWITCHES:
        if switch in mine and not isinstance(mine[switch], bool):
            raise InputError(f"{where}: {axis}.{switch} must be true or false, got {mine[switch]!r}")
    values = {k: mine.get(k) for k in AXIS_KEYS}
    if "min_acceleration" in mine:  # the older name: the forward deceleration and the reverse acceleration
        for key in ("max_deceleration", "max_acceleration_reverse"):
            if values[key] is None:
                values[key] = mine["min_acceleration"]
    groups = {
        "has_velocity_limits": ("min_velocity", "max_velocity"),
        "has_acceleration_limits": tuple(k for k in AXIS_KEYS if "acceleration" in k or "deceleration" in k),
        "has_jerk_limits": ("min_jerk", "max_jerk"),
    }
    for switch, keys in groups.items():
        if mine.get(switch) is False:
            values.update(dict.fromkeys(keys))
    try:
        return AxisProfile(**values)
    except InputError as exc:
        raise InputError(f"{where}: {axis}: {exc}") from None


def base_profile_from_data(data: Any, where: str = "the base profile") -> BaseProfile:
    """The :class:`BaseProfile` of YAML data in diff_drive_controller's parameter names (module docstring)."""
    params = _parameters(data, where)
    scalars = {}
    for key, name in (
        ("cmd_vel_timeout", "cmd_vel_timeout_s"),
        ("wheel_radius", "wheel_radius_m"),
        ("wheel_separation", "wheel_separation_m"),
    ):
        scalars[name] = params.get(key)
    try:
        return BaseProfile(_axis(params, "linear.x", where), _axis(params, "angular.z", where), source=where, **scalars)
    except InputError as exc:
        if str(exc).startswith(where):
            raise
        raise InputError(f"{where}: {exc}") from None


def load_base_profile(path: str | Path) -> BaseProfile:
    """The base profile of a diff_drive_controller YAML file (module docstring).

    Raises:
        InputError: the file cannot be read, is not YAML, or a parameter is unknown or malformed (both named).
    """
    data = read_yaml(path, "the base profile")
    return base_profile_from_data(data, str(path))


def tiago_base_profile() -> BaseProfile:
    """TIAGo's base controller: the profile shipped with mobman.

    It is ``tiago_base_profile.yaml`` in :mod:`mobman.urdf`, with the values of PAL Robotics' configuration (cited
    in the file): v in [-0.2, 1.0] m/s, |v'| <= 1.0 m/s^2, |omega| <= 2.09 rad/s, |omega'| <= 2.09 rad/s^2,
    timeout 0.25 s.
    """
    resource = files("mobman.urdf").joinpath("tiago_base_profile.yaml")
    profile = load_base_profile(Path(str(resource)))
    return dataclasses.replace(profile, source="TIAGo's base controller (tiago_base_profile.yaml)")
