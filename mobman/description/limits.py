"""Limits of a mobile manipulator: its joints' effort, velocity and position, and its platform's motion.

The joint limits are given for the joints of ``nu``, in ``nu``'s order: the right wheel, the left
wheel, then the arm joints (:attr:`mobman.core.model.MobileManipulator.arm_joint_names`). Units
follow the joint: revolute and continuous joints in [N m], [rad/s] and [rad], prismatic joints in
[N], [m/s] and [m]. ``None`` means "no limit" everywhere; a given value must be finite.

:func:`urdf_limits` reads the limits of the robot's URDF from its Pinocchio model
(``effortLimit``, ``velocityLimit``, ``lowerPositionLimit``, ``upperPositionLimit``), and lets the
user override them joint by joint. Pinocchio stores 0, ``inf`` or ``1.79e308`` where a URDF gives
no limit, and (-1.01, 1.01) as the position "limits" of the (cos, sin) pair of a continuous joint;
all of these are read as ``None``.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, fields
from typing import Any

import numpy as np

from mobman._types import FloatArray
from mobman._validation import finite_float
from mobman.core.model import MobileManipulator
from mobman.errors import InputError, MissingLimitWarning

#: Pinocchio's values beyond this magnitude stand for "no limit" (it uses 1.79e308 or inf).
_NO_LIMIT_ABOVE = 1e10


def _optional_value(joint: str, what: str, value: Any, *, positive: bool) -> float | None:
    """``value`` as a float (or None), or raise :class:`InputError` naming the joint and the field."""
    if value is None:
        return None
    name = f"{what} limit of joint '{joint}'"
    try:
        if isinstance(value, (bool, str, bytes)):  # float("10") would pass: a limit is a number, not text
            raise InputError(f"{name} must be a number, got {value!r}")
        return finite_float(name, value, positive=positive)
    except InputError as exc:
        raise InputError(f"{exc} (use None for no limit)") from None


def _as_tuple(what: str, value: Any, n: int, names: tuple[str, ...]) -> tuple[Any, ...]:
    """``value`` as a tuple of length ``n`` (one entry per joint of ``names``)."""
    if isinstance(value, (str, bytes)) or not isinstance(value, Sequence | np.ndarray):
        raise InputError(f"{what} must be a sequence with one entry per joint {list(names)}, got {value!r}")
    out = tuple(value)
    if len(out) != n:
        raise InputError(f"{what} has {len(out)} entries but there are {n} joints {list(names)}")
    return out


@dataclass(frozen=True)
class JointLimits:
    """Limits of the joints of nu, in nu's order (right wheel, left wheel, arm joints).

    Attributes:
        joint_names: the joints, in the order of ``nu``.
        effort: the largest torque [N m] (revolute, continuous) or force [N] (prismatic) per joint;
            None = no limit. Given values are > 0.
        velocity: the largest joint rate [rad/s] or [m/s] per joint; None = no limit. Given values
            are > 0.
        lower: the lowest joint position [rad] or [m]; None for continuous joints and unlimited ones.
        upper: the highest joint position [rad] or [m]; None as for ``lower``. Where both are given,
            lower <= upper.

    Raises:
        InputError: a tuple whose length does not match ``joint_names``, a repeated joint name, an
            effort or velocity <= 0, a NaN or infinite value (use None), or lower > upper; the
            message names the joint and the field.
    """

    joint_names: tuple[str, ...]
    effort: tuple[float | None, ...]
    velocity: tuple[float | None, ...]
    lower: tuple[float | None, ...]
    upper: tuple[float | None, ...]

    def __post_init__(self) -> None:
        if isinstance(self.joint_names, str) or not isinstance(self.joint_names, Sequence):
            raise InputError(f"joint_names must be a sequence of joint names, got {self.joint_names!r}")
        names = tuple(self.joint_names)
        bad = [n for n in names if not isinstance(n, str) or not n]
        if bad:
            raise InputError(f"joint_names must be non-empty strings, got {bad}")
        repeated = sorted({n for n in names if names.count(n) > 1})
        if repeated:
            raise InputError(f"joint_names lists joint(s) {repeated} more than once: {list(names)}")
        object.__setattr__(self, "joint_names", names)
        n = len(names)
        for what, positive in (("effort", True), ("velocity", True), ("lower", False), ("upper", False)):
            raw = _as_tuple(what, getattr(self, what), n, names)
            values = tuple(_optional_value(j, what, x, positive=positive) for j, x in zip(names, raw))
            object.__setattr__(self, what, values)
        for j, lo, hi in zip(names, self.lower, self.upper):
            if lo is not None and hi is not None and lo > hi:
                raise InputError(f"joint '{j}': lower position limit {lo} is above its upper limit {hi}")

    def arrays(self) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        """(effort, velocity, lower, upper) as float arrays in nu's order; units as the attributes.

        Where there is no limit the entry is +inf (-inf for lower).
        """

        def arr(values: tuple[float | None, ...], missing: float) -> FloatArray:
            return np.array([missing if x is None else x for x in values], dtype=float)

        return (
            arr(self.effort, math.inf),
            arr(self.velocity, math.inf),
            arr(self.lower, -math.inf),
            arr(self.upper, math.inf),
        )


@dataclass(frozen=True)
class PlatformLimits:
    """Optional limits of the platform's motion (P0, the axle midpoint; yaw).

    Attributes:
        linear_speed_m_s: the largest forward speed |v| of P0 [m/s].
        angular_speed_rad_s: the largest yaw rate |omega| [rad/s].
        linear_acceleration_m_s2: the largest forward acceleration |v'| of P0 [m/s^2].
        angular_acceleration_rad_s2: the largest yaw acceleration |omega'| [rad/s^2].

    None = no limit; a given value must be finite and > 0 (else :class:`InputError`).
    """

    linear_speed_m_s: float | None = None
    angular_speed_rad_s: float | None = None
    linear_acceleration_m_s2: float | None = None
    angular_acceleration_rad_s2: float | None = None

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if value is None:
                continue
            if isinstance(value, bool):
                raise InputError(f"platform limit {f.name} must be a number or None, got {value!r}")
            try:
                x = float(value)
            except (TypeError, ValueError):
                raise InputError(f"platform limit {f.name} must be a number or None, got {value!r}") from None
            if not math.isfinite(x) or not x > 0.0:
                raise InputError(f"platform limit {f.name} must be finite and > 0, got {x} (use None for no limit)")
            object.__setattr__(self, f.name, x)


@dataclass(frozen=True)
class RobotLimits:
    """The limits of a mobile manipulator: its joints (those of nu) and, optionally, its platform.

    Attributes:
        joints: the joint limits, in nu's order.
        platform: the limits of the platform's motion (default: none).
    """

    joints: JointLimits
    platform: PlatformLimits = PlatformLimits()

    def __post_init__(self) -> None:
        if not isinstance(self.joints, JointLimits):
            raise InputError(f"joints must be a JointLimits, got {type(self.joints).__name__}")
        if not isinstance(self.platform, PlatformLimits):
            raise InputError(f"platform must be a PlatformLimits, got {type(self.platform).__name__}")

    def as_metadata(self) -> dict[str, Any]:
        """The limits as plain JSON data, in the attributes' units.

        The data is ``{"joint_names": [...], "effort": [...], "velocity": [...], "lower": [...], "upper": [...],
        "platform": {"linear_speed_m_s": ..., ...}}``, with None (JSON null) where there is no limit.
        """
        j = self.joints
        return {
            "joint_names": list(j.joint_names),
            "effort": list(j.effort),
            "velocity": list(j.velocity),
            "lower": list(j.lower),
            "upper": list(j.upper),
            "platform": {f.name: getattr(self.platform, f.name) for f in fields(self.platform)},
        }


def _urdf_rate(value: float) -> float | None:
    """An effort or velocity limit of Pinocchio's model, None where it stands for "no limit"."""
    x = float(value)
    return x if math.isfinite(x) and 0.0 < x <= _NO_LIMIT_ABOVE else None


def _urdf_position(value: float) -> float | None:
    """A position limit of Pinocchio's model, None where it stands for "no limit"."""
    x = float(value)
    return x if math.isfinite(x) and abs(x) <= _NO_LIMIT_ABOVE else None


def _apply_overrides(
    what: str, values: list[float | None], names: tuple[str, ...], overrides: Mapping[str, float | None] | None
) -> None:
    """Replace ``values`` (in the order of ``names``) by the user's ``overrides``, by joint name."""
    if overrides is None:
        return
    if not isinstance(overrides, Mapping):
        raise InputError(f"{what} overrides must be a mapping joint name -> limit or None, got {overrides!r}")
    unknown = [n for n in overrides if n not in names]
    if unknown:
        raise InputError(f"{what} overrides name joint(s) {unknown} that are not joints of nu; they are {list(names)}")
    for name, value in overrides.items():
        values[names.index(name)] = value


def no_limits(robot: MobileManipulator) -> RobotLimits:
    """Limits with no entry at all for ``robot``'s nu (what the limited law takes when only clearances bind)."""
    names = robot.nu_joint_names
    none = (None,) * len(names)
    return RobotLimits(JointLimits(names, none, none, none, none))


def urdf_limits(
    robot: MobileManipulator,
    *,
    effort: Mapping[str, float | None] | None = None,
    velocity: Mapping[str, float | None] | None = None,
    lower: Mapping[str, float | None] | None = None,
    upper: Mapping[str, float | None] | None = None,
    platform: PlatformLimits | None = None,
) -> RobotLimits:
    """The limits in the robot's URDF for the joints of nu, with the user's overrides by joint name.

    The URDF's limits are read through its Pinocchio model (effortLimit, velocityLimit, lower/upperPositionLimit); an
    override's value replaces the URDF's, None removes the limit.

    Effort or velocity values of the model that are <= 0, not finite or above 1e10, and position
    limits that are not finite or above 1e10 in magnitude, are what Pinocchio stores where the URDF
    gives no limit: they are read as None. Continuous joints have no position limits.

    Args:
        robot: the mobile manipulator.
        effort: joint name -> effort limit [N m] or [N], or None to remove it.
        velocity: joint name -> velocity limit [rad/s] or [m/s], or None to remove it.
        lower: joint name -> lower position limit [rad] or [m], or None to remove it.
        upper: joint name -> upper position limit [rad] or [m], or None to remove it.
        platform: limits of the platform's motion (default: none).

    Returns:
        The limits, joints in nu's order (right wheel, left wheel, arm joints).

    Raises:
        InputError: an override names a joint that is not a joint of nu (the valid names are
            listed), or a resulting limit is invalid (see :class:`JointLimits`).
    """
    m = robot.model
    names = robot.nu_joint_names
    eff: list[float | None] = []
    vel: list[float | None] = []
    lo: list[float | None] = []
    hi: list[float | None] = []
    zero: list[str] = []  # "joint (effort)" of the URDF's limits of 0, read as no limit
    for name in names:
        j = m.joints[m.getJointId(name)]
        eff.append(_urdf_rate(m.effortLimit[j.idx_v]))
        vel.append(_urdf_rate(m.velocityLimit[j.idx_v]))
        urdf = (("effort", m.effortLimit[j.idx_v], effort), ("velocity", m.velocityLimit[j.idx_v], velocity))
        zero += [f"{name} ({what})" for what, value, given in urdf if float(value) == 0.0 and name not in (given or {})]
        if j.nq == 1:
            lo.append(_urdf_position(m.lowerPositionLimit[j.idx_q]))
            hi.append(_urdf_position(m.upperPositionLimit[j.idx_q]))
        else:  # continuous: (cos, sin) in q, no position limit
            lo.append(None)
            hi.append(None)
    if zero:
        warnings.warn(
            f"the URDF gives {', '.join(zero)} a limit of 0, read as no limit (urdfdom writes 0 where <limit> leaves "
            "it out); give urdf_limits(effort=..., velocity=...) a value to set one",
            MissingLimitWarning,
            stacklevel=2,
        )
    for what, values, overrides in (
        ("effort", eff, effort),
        ("velocity", vel, velocity),
        ("lower", lo, lower),
        ("upper", hi, upper),
    ):
        _apply_overrides(what, values, names, overrides)
    joints = JointLimits(joint_names=names, effort=tuple(eff), velocity=tuple(vel), lower=tuple(lo), upper=tuple(hi))
    return RobotLimits(joints=joints, platform=PlatformLimits() if platform is None else platform)


def top_speed_m_s(robot: MobileManipulator) -> float | None:
    """The platform's top speed driving straight [m/s]: r * the smaller wheel velocity limit; None without one."""
    velocity = urdf_limits(robot).joints.velocity[:2]
    if any(v is None for v in velocity):
        return None
    return robot.drive.wheel_radius_m * float(min(v for v in velocity if v is not None))


def top_acceleration_m_s2(robot: MobileManipulator) -> float | None:
    """An upper bound on the platform's forward acceleration [m/s^2]; None without effort limits.

    Both wheels at their effort limit, 2 tau / r, on the robot's whole mass (the wheels' and the arm's inertia only
    lower it).
    """
    effort = urdf_limits(robot).joints.effort[:2]
    if any(e is None for e in effort):
        return None
    mass = float(sum(inertia.mass for inertia in robot.model.inertias))
    return 2.0 * float(min(e for e in effort if e is not None)) / (robot.drive.wheel_radius_m * mass)
