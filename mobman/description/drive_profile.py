"""A robot's joint drives as a real robot has them: rotor inertia, friction and the firmware's velocity loop.

A URDF describes the links; the drives that move them add what the links alone do not have. Per joint of nu (the
wheels, then the arm's joints), a :class:`JointDrive` holds

* ``armature`` a: the motor's rotor inertia reflected through the gear, J_m N^2 [kg m^2] (revolute) or [kg]
  (prismatic). In a geared drive it dominates the joint's own inertia on the wrist and decouples the joints: the
  joint-space inertia becomes H(q) + diag(a);
* ``damping`` b: viscous friction, tau_f = -b nu [N m s/rad] or [N s/m];
* ``friction`` c: Coulomb friction, |tau_f| <= c while the joint sticks, tau_f = -c sign(nu) while it slides [N m]
  or [N].

A :class:`DriveProfile` holds them by joint name with the velocity loop the drives' firmware closes on each joint
(bandwidth w_s [rad/s], damping ratio zeta; the PI of :class:`mobman.control.servo.VelocityServo`, one per joint:
:meth:`mobman.control.servo.VelocityServo.decentralized`). A joint's ``damping`` or ``friction`` not given in the
profile is the URDF's (its ``<dynamics damping friction>``, which Pinocchio reads into ``model.damping`` and
``model.friction``); a joint not named has the URDF's friction and no armature.

The MuJoCo plant builds its joints with them (:class:`mobman.sim.mujoco.MujocoOptions` ``drives``: MuJoCo's joint
``armature``, ``damping`` and ``frictionloss``); mobman's laws do not know them (the plant is not the model).

YAML (:func:`load_drive_profile`)::

    drives:
      velocity_loop: {bandwidth_rad_s: 40.0, damping_ratio: 1.0}
      joints:
        arm_1_joint: {armature: 0.1}                  # damping and friction: the URDF's
        wheel_right_joint: {armature: 0.01, damping: 0.0, friction: 0.0}

TIAGo's (:func:`tiago_drive_profile`) is shipped; its sources are in the file.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass
from importlib.resources import files
from pathlib import Path
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np

from mobman._types import FloatArray
from mobman.description.yaml_source import read_yaml
from mobman.errors import InputError

if TYPE_CHECKING:
    from mobman.core.model import MobileManipulator

_JOINT_KEYS = ("armature", "damping", "friction", "acceleration")
_LOOP_KEYS = ("bandwidth_rad_s", "damping_ratio")


def _nonnegative(name: str, value: Any) -> float:
    """``value`` as a finite float >= 0, else an InputError naming ``name``."""
    number = isinstance(value, (int, float, np.floating)) and not isinstance(value, bool)
    if not number or not (math.isfinite(value) and value >= 0.0):
        raise InputError(f"{name} must be a finite number >= 0, got {value!r}")
    return float(value)


@dataclass(frozen=True)
class JointDrive:
    """One joint's drive (module docstring). None: the URDF's value (armature: none).

    Attributes:
        armature: reflected rotor inertia [kg m^2] or [kg] (>= 0).
        damping: viscous friction [N m s/rad] or [N s/m] (>= 0).
        friction: Coulomb friction [N m] or [N] (>= 0).
        acceleration: the largest change of the joint's rate command per second [rad/s^2] or [m/s^2] (> 0; None: no
            limit); the velocity-level law ramps its commands by it
            (:mod:`mobman.control.rows.command_accelerations`).
    """

    armature: float | None = None
    damping: float | None = None
    friction: float | None = None
    acceleration: float | None = None

    def __post_init__(self) -> None:
        for key in _JOINT_KEYS:
            value = getattr(self, key)
            if value is not None:
                object.__setattr__(self, key, _nonnegative(key, value))
        if self.acceleration == 0.0:
            raise InputError("acceleration must be > 0 (leave it out for no limit), got 0")


class DriveArrays(NamedTuple):
    """A profile on one robot: per joint of nu (the order of nu), the URDF's values filled in.

    Attributes:
        armature: [kg m^2] or [kg], (n_nu,).
        damping: [N m s/rad] or [N s/m], (n_nu,).
        friction: [N m] or [N], (n_nu,).
        acceleration: the command acceleration limits [rad/s^2] or [m/s^2], inf where none, (n_nu,).
    """

    armature: FloatArray
    damping: FloatArray
    friction: FloatArray
    acceleration: FloatArray


@dataclass(frozen=True)
class DriveProfile:
    """The drives of a robot (module docstring).

    Attributes:
        joints: (joint name, :class:`JointDrive`) pairs, each name once (kept sorted by name; a mapping is taken too).
        bandwidth_rad_s: w_s of each joint's velocity loop [rad/s] (> 0).
        damping_ratio: zeta of each joint's velocity loop [1] (> 0).
        source: where the profile was read from.
    """

    joints: tuple[tuple[str, JointDrive], ...] = ()
    bandwidth_rad_s: float = 40.0
    damping_ratio: float = 1.0
    source: str = "given in code"

    def __post_init__(self) -> None:
        pairs = tuple(self.joints.items()) if isinstance(self.joints, Mapping) else tuple(self.joints)
        names = [name for name, _ in pairs]
        if len(set(names)) != len(names):
            raise InputError(f"the drive profile names a joint twice: {sorted(n for n in names if names.count(n) > 1)}")
        for name, drive in pairs:
            if not isinstance(name, str) or not isinstance(drive, JointDrive):
                raise InputError(f"the drive profile's joints must be (name, JointDrive) pairs, got {(name, drive)!r}")
        object.__setattr__(self, "joints", tuple(sorted(pairs)))  # by name: equal profiles compare equal
        for key in _LOOP_KEYS:
            value = _nonnegative(key, getattr(self, key))
            if value == 0.0:
                raise InputError(f"{key} must be > 0, got 0")
            object.__setattr__(self, key, value)

    def drive(self, joint: str) -> JointDrive:
        """The drive of ``joint`` (an empty one, the URDF's values, when it is not named)."""
        return dict(self.joints).get(joint, JointDrive())

    def scaled(self, armature: float) -> DriveProfile:
        """The profile with every armature times ``armature`` (>= 0), for a sensitivity study."""
        k = _nonnegative("armature scale", armature)
        joints = tuple(
            (n, dataclasses.replace(d, armature=None if d.armature is None else k * d.armature)) for n, d in self.joints
        )
        return dataclasses.replace(self, joints=joints, source=f"{self.source}, armature x{k:g}")

    def arrays(self, robot: MobileManipulator) -> DriveArrays:
        """Per joint of ``robot``'s nu: armature, damping, friction (the URDF's where not given) and acceleration.

        Raises:
            InputError: the profile names a joint that is not one of ``robot``'s nu.
        """
        nu_names = robot.nu_joint_names
        unknown = [name for name, _ in self.joints if name not in nu_names]
        if unknown:
            raise InputError(
                f"the drive profile ({self.source}) names {unknown[0]!r}, not an actuated joint of {robot.name} "
                f"(those are {', '.join(nu_names)})"
            )
        m = robot.model
        out = np.zeros((4, len(nu_names)))
        for i, name in enumerate(nu_names):
            v = m.joints[m.getJointId(name)].idx_v
            drive = self.drive(name)
            urdf = (0.0, float(m.damping[v]), float(m.friction[v]), math.inf)
            out[:, i] = [urdf[k] if getattr(drive, key) is None else getattr(drive, key) for k, key in
                         enumerate(_JOINT_KEYS)]  # fmt: skip
        return DriveArrays(out[0], out[1], out[2], out[3])

    def as_data(self) -> dict[str, Any]:
        """The profile as plain JSON data (:func:`drive_profile_from_data` reads it back), with its source."""
        joints = {name: {k: getattr(d, k) for k in _JOINT_KEYS if getattr(d, k) is not None} for name, d in self.joints}
        loop = {k: getattr(self, k) for k in _LOOP_KEYS}
        return {"drives": {"velocity_loop": loop, "joints": joints}, "source": self.source}


def drive_profile_from_data(data: Any, where: str = "the drive profile") -> DriveProfile:
    """The :class:`DriveProfile` of YAML data in the module docstring's layout."""
    if isinstance(data, Mapping) and set(data) == {"drives", "source"} and isinstance(data["source"], str):
        where, data = data["source"], {"drives": data["drives"]}  # as_data's: the profile's source kept
    if not isinstance(data, Mapping) or set(data) != {"drives"} or not isinstance(data["drives"], Mapping):
        raise InputError(f"{where} must be a YAML mapping with one key, drives (see mobman.description.drive_profile)")
    body = data["drives"]
    unknown = sorted(set(body) - {"velocity_loop", "joints"})
    if unknown:
        raise InputError(f"{where}: unknown key drives.{unknown[0]} (known: joints, velocity_loop)")
    loop = body.get("velocity_loop") or {}
    joints = body.get("joints") or {}
    if not isinstance(loop, Mapping) or not isinstance(joints, Mapping):
        raise InputError(f"{where}: drives.velocity_loop and drives.joints must be mappings")
    bad = sorted(set(loop) - set(_LOOP_KEYS))
    if bad:
        raise InputError(f"{where}: unknown key drives.velocity_loop.{bad[0]} (known: {', '.join(_LOOP_KEYS)})")
    pairs = []
    for name, values in joints.items():
        if not isinstance(values, Mapping):
            raise InputError(f"{where}: drives.joints.{name} must be a mapping of {', '.join(_JOINT_KEYS)}")
        bad = sorted(set(values) - set(_JOINT_KEYS))
        if bad:
            raise InputError(f"{where}: unknown key drives.joints.{name}.{bad[0]} (known: {', '.join(_JOINT_KEYS)})")
        try:
            pairs.append((str(name), JointDrive(**values)))
        except InputError as exc:
            raise InputError(f"{where}: drives.joints.{name}: {exc}") from None
    try:
        return DriveProfile(tuple(pairs), source=where, **loop)
    except InputError as exc:
        raise InputError(f"{where}: {exc}") from None


def load_drive_profile(path: str | Path) -> DriveProfile:
    """The drive profile of a YAML file (module docstring).

    Raises:
        InputError: the file cannot be read, is not YAML, or a key or value is unknown or malformed (both named).
    """
    return drive_profile_from_data(read_yaml(path, "the drive profile"), str(path))


def tiago_drive_profile() -> DriveProfile:
    """TIAGo's drives: ``tiago_drives.yaml`` in :mod:`mobman.urdf` (its sources in the file).

    Friction and damping are TIAGo's URDF's; the armatures are estimates (no public number), a parameter whose effect
    ``docs/velocity_interface.md`` measures.
    """
    resource = files("mobman.urdf").joinpath("tiago_drives.yaml")
    profile = load_drive_profile(Path(str(resource)))
    return dataclasses.replace(profile, source="TIAGo's drives (tiago_drives.yaml)")


__all__ = [
    "DriveArrays",
    "DriveProfile",
    "JointDrive",
    "drive_profile_from_data",
    "load_drive_profile",
    "tiago_drive_profile",
]
