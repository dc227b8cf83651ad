"""The differential drive of a URDF: the two driving wheel joints, their axle checks, the wheel radius, the geometry.

The wheel joints are given, or found by name; the checks are that they make one axle (carried by the platform body,
coaxial, along the platform's y axis, of one radius); the wheel radius is given, or read off the wheels' cylinders or
the axle's height; and they give the :class:`mobman.core.model.DriveGeometry`.
"""

from __future__ import annotations

import math
import warnings
import xml.etree.ElementTree as ET
from collections.abc import Mapping, Sequence

import numpy as np
import pinocchio as pin

from mobman._types import FloatArray
from mobman.core.model import ROOT_JOINT_NAME, DriveGeometry
from mobman.description.urdf_source import _MOVABLE
from mobman.errors import ModelError

_TOL_GEOMETRY = 1e-6  # [m] or [1]: URDF numbers are typed by hand to ~1e-9; 1e-6 accepts round-off only


def _cylinder_radius(root: ET.Element, link_name: str) -> float | None:
    link = next((lk for lk in root.findall("link") if lk.get("name") == link_name), None)
    if link is None:
        return None
    for tag in ("collision", "visual"):
        for elem in link.findall(tag):
            cyl = elem.find("geometry/cylinder")
            if cyl is not None and cyl.get("radius") is not None:
                raw = cyl.get("radius", "")
                try:  # read_numbers has checked it already; this guards direct callers
                    r = float(raw)
                except ValueError:
                    raise ModelError(f"link '{link_name}': <{tag}> cylinder radius {raw!r} is not a number") from None
                if not math.isfinite(r):
                    raise ModelError(f"link '{link_name}': <{tag}> cylinder radius {raw!r} is not finite")
                return r
    return None


def _looks_like_wheel(name: str, joint: ET.Element) -> bool:
    """A revolute/continuous joint named '*wheel*' that is not a passive caster."""
    low = name.lower()
    return "wheel" in low and "caster" not in low and joint.get("type") in ("revolute", "continuous")


def _find_wheels(joints: Mapping[str, ET.Element], given: Sequence[str] | None) -> list[str]:
    movable = {n: j for n, j in joints.items() if j.get("type") in _MOVABLE}
    if given is not None:
        names = list(given)
        if len(names) != 2:
            raise ModelError(
                f"{{wheel_joints}} must name exactly two joints (right, left), got {names}",
                options={"wheel_joints": None},
            )
        for n in names:
            if n not in joints:
                raise ModelError(f"wheel joint '{n}' is not in the URDF; its movable joints are {sorted(movable)}")
            if joints[n].get("type") not in ("revolute", "continuous"):
                raise ModelError(
                    f"wheel joint '{n}' has type {joints[n].get('type')!r}; a wheel must be continuous or revolute"
                )
        others = sorted(n for n, j in movable.items() if _looks_like_wheel(n, j) and n not in names)
        if others:
            raise ModelError(
                f"not a differential drive: besides the driving wheels {names} the URDF has wheel joint(s) "
                f"{others}, whose rolling constraints mobman would ignore; a differential drive has two wheels "
                "(name passive casters 'caster')"
            )
        return names
    found = sorted(n for n, j in movable.items() if _looks_like_wheel(n, j))
    if len(found) != 2:
        if not found:
            why = "no joint whose name contains 'wheel'"
        elif len(found) == 1:
            why = f"one wheel joint only ({found[0]})"
        else:
            why = f"{len(found)} wheel joints ({', '.join(found)}), as on an omnidirectional or four-wheel base"
        raise ModelError(
            f"not a differential drive: found {why}; mobman needs exactly two driving wheels on one axle. "
            f"Pass {{wheel_joints}} if they are named otherwise. Movable joints: {sorted(movable)}",
            options={"wheel_joints": ("right", "left")},
        )
    return found


_Wheel = tuple[str, FloatArray, FloatArray]  # joint name, centre and unit axle in the root frame


def _wheel_axles(model: pin.Model, wheels: Sequence[str]) -> list[_Wheel]:
    """Each wheel's centre and unit axle in the root frame, at the neutral configuration."""
    data = model.createData()
    q0 = pin.neutral(model)
    pin.forwardKinematics(model, data, q0)
    pin.computeJointJacobians(model, data, q0)
    info = []
    for name in wheels:
        jid = model.getJointId(name)
        if model.parents[jid] != model.getJointId(ROOT_JOINT_NAME):
            raise ModelError(
                f"wheel joint '{name}' is carried by joint '{model.names[model.parents[jid]]}'; the driving wheels "
                "must be mounted on the platform body itself"
            )
        centre = data.oMi[jid].translation.copy()
        jac = pin.getJointJacobian(model, data, jid, pin.LOCAL_WORLD_ALIGNED)
        axis = jac[3:, model.joints[jid].idx_v].copy()
        norm = float(np.linalg.norm(axis))
        if not (np.all(np.isfinite(centre)) and math.isfinite(norm) and norm > 0.0):
            raise ModelError(f"wheel joint '{name}' has no finite rotation axis or centre (axis {axis.tolist()})")
        info.append((name, centre, axis / norm))
    return info


def _check_coaxial(info: Sequence[_Wheel]) -> None:
    """Two horizontal, coaxial axles along the root's y axis: a differential drive."""
    (n0, p0, a0), (n1, p1, a1) = info
    for n, a in ((n0, a0), (n1, a1)):
        if not abs(a[2]) <= _TOL_GEOMETRY:  # written so that NaN fails the check
            raise ModelError(
                f"wheel '{n}' axle is not horizontal (axis {np.round(a, 6).tolist()} in the platform frame)"
            )
    baseline = p1 - p0
    if not np.linalg.norm(baseline[:2]) >= _TOL_GEOMETRY:
        raise ModelError(f"wheels '{n0}' and '{n1}' have the same centre; they cannot form an axle")
    u = baseline / np.linalg.norm(baseline)
    for n, a in ((n0, a0), (n1, a1)):
        if not (np.linalg.norm(np.cross(a, u)) <= _TOL_GEOMETRY and abs(u[2]) <= _TOL_GEOMETRY):
            raise ModelError(
                f"wheels '{n0}' and '{n1}' are not coaxial: the line through their centres "
                f"{np.round(u, 6).tolist()} is not along the axle of '{n}' {np.round(a, 6).tolist()}; "
                "the no-slip constraints of non-coaxial wheels leave no two-dimensional motion "
                "(not a differential drive)"
            )
    if not abs(abs(u[1]) - 1.0) <= _TOL_GEOMETRY:
        raise ModelError(
            f"the wheel axle points along {np.round(u, 6).tolist()} in the root frame; mobman needs the root "
            "link's x axis forward and the axle along its y axis"
        )


def _right_then_left(info: Sequence[_Wheel], explicit_order: bool) -> tuple[_Wheel, _Wheel]:
    """(right, left): the right wheel at negative y; a user's explicit order is checked, not changed."""
    if explicit_order:
        right, left = info
        if right[1][1] > left[1][1]:
            raise ModelError(
                f"{{wheel_joints}} must be (right, left), but '{right[0]}' is at y > 0",
                options={"wheel_joints": (right[0], left[0])},
            )
        return right, left
    right, left = sorted(info, key=lambda item: item[1][1])
    return right, left


def _wheel_radius(
    urdf_root: ET.Element,
    joints: Mapping[str, ET.Element],
    right: _Wheel,
    left: _Wheel,
    wheel_radius: float | None,
) -> float:
    """The radius [m]: the user's, else the wheels' collision cylinders, else the axle's height."""
    (rn, rp, _), (ln, lp, _) = right, left
    radii: dict[str, float | None] = {}
    for n in (rn, ln):
        child = joints[n].find("child")
        link = child.get("link") if child is not None else None
        radii[n] = _cylinder_radius(urdf_root, link) if link else None
    if wheel_radius is not None:
        r = float(wheel_radius)
        if not (math.isfinite(r) and r > 0):
            raise ModelError(
                f"{{wheel_radius}} must be a positive finite number [m], got {wheel_radius!r}",
                options={"wheel_radius": None},
            )
    elif (r_right := radii[rn]) is not None and (r_left := radii[ln]) is not None:
        if not abs(r_right - r_left) <= _TOL_GEOMETRY:  # NaN fails too
            raise ModelError(
                f"driving wheels of different radii: '{rn}' r = {r_right} m, '{ln}' r = {r_left} m; "
                "mobman models one radius for both"
            )
        r = float(r_right)
    elif rp[2] > 0 and abs(rp[2] - lp[2]) < _TOL_GEOMETRY:
        r = float(rp[2])
    else:
        raise ModelError(
            "cannot find the wheel radius in the URDF (no wheel cylinder, axle not above the root); "
            "pass {wheel_radius}",
            options={"wheel_radius": "r"},
        )
    if not (math.isfinite(r) and r > 0):
        raise ModelError(f"wheel radius read from the URDF is {r}; it must be positive")
    if abs(rp[2] - r) > 1e-3 or abs(lp[2] - r) > 1e-3:
        warnings.warn(
            f"wheel centres are {rp[2]:.4g} m and {lp[2]:.4g} m above the root frame but the radius is {r:.4g} m; "
            "the root frame is assumed to lie on the ground",
            stacklevel=4,
        )
    return r


def _drive_geometry(
    model: pin.Model,
    urdf_root: ET.Element,
    joints: Mapping[str, ET.Element],
    wheels: Sequence[str],
    wheel_radius: float | None,
    explicit_order: bool,
) -> DriveGeometry:
    info = _wheel_axles(model, wheels)
    _check_coaxial(info)
    right, left = _right_then_left(info, explicit_order)
    r = _wheel_radius(urdf_root, joints, right, left, wheel_radius)
    # Forward sign: with the contact point at -r z, a rate w about axis a moves the platform by -w r (a x (-z))
    fwd = [float(np.sign(-np.cross(a, np.array([0.0, 0.0, -1.0]))[0])) for a in (right[2], left[2])]
    rp, lp = right[1], left[1]
    mid = 0.5 * (rp + lp)
    return DriveGeometry(
        right_joint=right[0],
        left_joint=left[0],
        wheel_radius_m=r,
        half_track_m=float(0.5 * np.linalg.norm((lp - rp)[:2])),
        axle_midpoint_m=(float(mid[0]), float(mid[1])),
        forward_sign=(fwd[0], fwd[1]),
    )
