"""Parameters of the paper's mobile manipulator (seed section 2; the defaults of docs/model.md).

All lengths in metres [m], masses in kilograms [kg], inertias in [kg m^2],
angles in radians [rad]. The dataclasses are frozen and validated at
construction: a non-positive or non-finite value raises :class:`InputError`.

Frames: the platform frame has its origin at P0 (the midpoint of the driving
wheel axle, on the ground), x forward along the axis of symmetry, y to the
left, z up. The chassis mass centre Pc lies ``d`` ahead of P0.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

from mobman._validation import finite_float


def _check_fields(obj: object, *, positive: tuple[str, ...] = (), nonnegative: tuple[str, ...] = ()) -> None:
    cls = type(obj).__name__
    for name in positive:
        finite_float(f"{cls}.{name}", getattr(obj, name), positive=True)
    for name in nonnegative:
        finite_float(f"{cls}.{name}", getattr(obj, name), nonnegative=True)


@dataclass(frozen=True)
class PlatformParameters:
    """Differential-drive platform of the seed (its notation; the defaults of docs/model.md).

    Attributes:
        m_c: mass of the chassis without wheels and motor rotors [kg].
        m_w: mass of each driving wheel plus its motor rotor [kg].
        r: driving wheel radius [m].
        b: half-track, distance from each driving wheel to the axis of symmetry [m].
        d: distance from P0 forward to the chassis mass centre Pc [m] (may be 0 or negative).
        I_c: yaw inertia of the chassis about the vertical axis through Pc [kg m^2].
        I_w: inertia of each wheel plus rotor about the wheel axle [kg m^2].
        I_m: inertia of each wheel plus rotor about a wheel diameter [kg m^2].
        chassis_length: length of the chassis box along x, for drawing and caster placement [m].
        chassis_width: width of the chassis box along y [m].
        chassis_height: height of the chassis box [m].
        wheel_width: width of each driving wheel [m].
    """

    m_c: float = 30.0
    m_w: float = 1.0
    r: float = 0.15
    b: float = 0.75
    d: float = 0.3
    I_c: float = 15.625
    I_w: float = 0.005
    I_m: float = 0.0025
    chassis_length: float = 2.0
    chassis_width: float = 1.3
    chassis_height: float = 0.2
    wheel_width: float = 0.08

    def __post_init__(self) -> None:
        _check_fields(
            self,
            positive=(
                "m_c",
                "m_w",
                "r",
                "b",
                "I_c",
                "I_w",
                "I_m",
                "chassis_length",
                "chassis_width",
                "chassis_height",
                "wheel_width",
            ),
        )
        finite_float("PlatformParameters.d", self.d)

    @property
    def c(self) -> float:
        """The seed's constant c = r / (2 b) [1]."""
        return self.r / (2.0 * self.b)

    @property
    def total_mass(self) -> float:
        """m = m_c + 2 m_w [kg] (seed eq. 12)."""
        return self.m_c + 2.0 * self.m_w

    @property
    def yaw_inertia_about_pc(self) -> float:
        """I = I_c + 2 m_w (d^2 + b^2) + 2 I_m [kg m^2], the platform's yaw inertia about Pc."""
        return self.I_c + 2.0 * self.m_w * (self.d**2 + self.b**2) + 2.0 * self.I_m


@dataclass(frozen=True)
class PlanarArmParameters:
    """The seed's planar two-link arm, joints revolute about the vertical axis.

    The links are modelled as uniform slender rods (inertia m l^2 / 12 about
    their centre, perpendicular to the rod).

    Attributes:
        l1, l2: link lengths [m].
        m1, m2: link masses [kg].
        mount_x: x of the first joint ahead of Pc, in the platform frame [m].
        mount_height: height of the arm plane above the chassis top [m].
    """

    l1: float = 0.5
    l2: float = 0.5
    m1: float = 2.0
    m2: float = 1.0
    mount_x: float = 0.3
    mount_height: float = 0.05
    link_radius: float = 0.025

    def __post_init__(self) -> None:
        _check_fields(self, positive=("l1", "l2", "m1", "m2", "link_radius"), nonnegative=("mount_height",))
        finite_float("PlanarArmParameters.mount_x", self.mount_x)

    @property
    def preferred_elbow_rad(self) -> float:
        """theta_2 of maximum manipulability w = l1 l2 |sin theta_2| on the elbow-right branch [rad]."""
        return -math.pi / 2.0


@dataclass(frozen=True)
class PaperRobotParameters:
    """The whole robot of the seed: platform plus planar arm."""

    platform: PlatformParameters = field(default_factory=PlatformParameters)
    arm: PlanarArmParameters = field(default_factory=PlanarArmParameters)

    def replace(self, **changes: float) -> PaperRobotParameters:
        """Return a copy with platform or arm fields changed, e.g. ``replace(d=0.1, l1=0.6)``."""
        plat = {k: v for k, v in changes.items() if k in {f.name for f in dataclasses.fields(PlatformParameters)}}
        arm = {k: v for k, v in changes.items() if k in {f.name for f in dataclasses.fields(PlanarArmParameters)}}
        unknown = set(changes) - set(plat) - set(arm)
        if unknown:
            from mobman.errors import InputError

            raise InputError(f"unknown robot parameter(s) {sorted(unknown)}")
        return PaperRobotParameters(
            platform=dataclasses.replace(self.platform, **plat), arm=dataclasses.replace(self.arm, **arm)
        )
