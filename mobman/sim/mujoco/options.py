"""How the MuJoCo model is built (:class:`MujocoOptions`), and the ``mujoco`` package, imported on first use.

The options: time step, integrator, contact friction and softness, friction cone, joint ranges. The package:
:func:`mujoco_module`.
"""

from __future__ import annotations

import importlib
import math
from dataclasses import dataclass
from typing import Any

from mobman._validation import finite_float
from mobman.description.drive_profile import DriveProfile
from mobman.errors import DependencyError, InputError

INTEGRATORS = ("Euler", "RK4", "implicit", "implicitfast")
CONES = ("pyramidal", "elliptic")


def mujoco_module() -> Any:
    """The ``mujoco`` package, imported on first use.

    Raises:
        DependencyError: MuJoCo is not installed.
    """
    try:
        return importlib.import_module("mujoco")
    except ImportError:
        raise DependencyError("MuJoCo is not installed: pip install 'mobman[mujoco]'") from None


def _finite_tuple(name: str, value: Any, n: int) -> tuple[float, ...]:
    try:
        out = tuple(float(x) for x in value)
    except (TypeError, ValueError):
        raise InputError(f"{name} must be {n} numbers, got {value!r}") from None
    if len(out) != n or not all(math.isfinite(x) for x in out):
        raise InputError(f"{name} must be {n} finite numbers, got {value!r}")
    return out


@dataclass(frozen=True)
class MujocoOptions:
    """How the MuJoCo model is built.

    Attributes:
        timestep_s: MuJoCo's time step [s] (> 0). A loop with control period dt and n substeps
            builds the model with dt / n.
        integrator: one of :data:`INTEGRATORS`. Default ``"implicitfast"``: it treats the
            velocity-dependent forces (joint damping, actuator gains, the contacts' damping)
            implicitly, at the cost of the semi-implicit Euler, and is the integrator MuJoCo
            recommends for most models; ``"RK4"`` costs four evaluations per step for no benefit on
            contacts, which are resolved by the constraint solver at each step anyway.
        wheel_friction: sliding friction coefficient [1] (>= 0) of the wheel-floor contacts: 1.0,
            rubber tyres on a hard floor. It bounds the traction: a wheel slides when its
            horizontal force exceeds this times its normal load.
        caster_friction: sliding friction coefficient [1] (>= 0) of the support contacts; 0 (the
            default) makes them frictionless, ``condim`` 1: casters that swivel freely.
        contact_solref: MuJoCo's ``solref`` (time constant [s], damping ratio [1]) of every
            contact; None: MuJoCo's default (0.02, 1).
        contact_solimp: MuJoCo's ``solimp`` (dmin, dmax, width [m], midpoint, power) of every
            contact; None: MuJoCo's default (0.9, 0.95, 0.001, 0.5, 2).
        cone: friction cone, ``"pyramidal"`` (MuJoCo's default) or ``"elliptic"``.
        impratio: ratio [1] (> 0) of the frictional to the normal constraint impedance; above 1
            the contacts resist sliding more stiffly (MuJoCo advises it with elliptic cones).
        joint_limits: True: the URDF position limits of the arm joints are MuJoCo joint ranges,
            soft limit constraints that push back; False: the joints move freely.
        drives: the joints' drives (:class:`mobman.description.drive_profile.DriveProfile`): each actuated joint
            gets its armature, viscous damping and Coulomb friction (MuJoCo's ``armature``, ``damping`` and
            ``frictionloss``); None (default): the URDF's links alone.
    """

    timestep_s: float = 1e-3
    integrator: str = "implicitfast"
    wheel_friction: float = 1.0
    caster_friction: float = 0.0
    contact_solref: tuple[float, float] | None = None
    contact_solimp: tuple[float, float, float, float, float] | None = None
    cone: str = "pyramidal"
    impratio: float = 1.0
    joint_limits: bool = True
    drives: DriveProfile | None = None

    def __post_init__(self) -> None:
        finite_float("timestep_s", self.timestep_s, positive=True)
        if self.integrator not in INTEGRATORS:
            raise InputError(f"integrator must be one of {INTEGRATORS}, got {self.integrator!r}")
        finite_float("wheel_friction", self.wheel_friction, nonnegative=True)
        finite_float("caster_friction", self.caster_friction, nonnegative=True)
        if self.contact_solref is not None:
            object.__setattr__(self, "contact_solref", _finite_tuple("contact_solref", self.contact_solref, 2))
        if self.contact_solimp is not None:
            object.__setattr__(self, "contact_solimp", _finite_tuple("contact_solimp", self.contact_solimp, 5))
        if self.cone not in CONES:
            raise InputError(f"cone must be one of {CONES}, got {self.cone!r}")
        finite_float("impratio", self.impratio, positive=True)
        if not isinstance(self.joint_limits, bool):
            raise InputError(f"joint_limits must be True or False, got {self.joint_limits!r}")
        if self.drives is not None and not isinstance(self.drives, DriveProfile):
            raise InputError(f"drives must be a mobman.description.drive_profile.DriveProfile, got {self.drives!r}")
