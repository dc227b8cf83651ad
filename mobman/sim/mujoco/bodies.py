"""The MuJoCo model's body tree, and how numbers, rotations and placements are written as MJCF attributes.

One body per Pinocchio joint, named after the URDF link it moves, placed in its parent's body, with its hinge or slide
joint and Pinocchio's lumped inertia.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from typing import Any

import numpy as np
import pinocchio as pin

from mobman._types import FloatArray
from mobman.core.model import ROOT_JOINT_NAME, MobileManipulator
from mobman.description.limits import urdf_limits
from mobman.errors import ModelError
from mobman.sim.mujoco.options import MujocoOptions

_REVOLUTE = {
    "JointModelRX",
    "JointModelRY",
    "JointModelRZ",
    "JointModelRevoluteUnaligned",
    "JointModelRUBX",
    "JointModelRUBY",
    "JointModelRUBZ",
    "JointModelRevoluteUnboundedUnaligned",
}
_PRISMATIC = {"JointModelPX", "JointModelPY", "JointModelPZ", "JointModelPrismaticUnaligned"}


# ----------------------------------------------------------------------------- number formatting
def _num(x: float) -> str:
    return repr(float(x)) if x != 0.0 else "0"


def _vec(xs: Any) -> str:
    return " ".join(_num(float(x)) for x in xs)


def _quat(rotation: FloatArray) -> str:
    """MuJoCo's (w, x, y, z) for a rotation matrix."""
    q = pin.Quaternion(np.asarray(rotation, dtype=float))
    return _vec((q.w, q.x, q.y, q.z))


def _placement_attributes(placement: pin.SE3) -> dict[str, str]:
    attrs = {"pos": _vec(placement.translation)}
    if not np.array_equal(placement.rotation, np.eye(3)):
        attrs["quat"] = _quat(placement.rotation)
    return attrs


# ----------------------------------------------------------------------------- joints
def joint_axes(model: pin.Model) -> dict[int, tuple[str, FloatArray]]:
    """For each Pinocchio joint j >= 2: (MuJoCo joint type ``"hinge"`` or ``"slide"``, unit axis in the joint's frame).

    From the joint's motion subspace.

    Raises:
        ModelError: a joint that is neither revolute, continuous nor prismatic, naming it and its type.
    """
    data = model.createData()
    pin.forwardKinematics(model, data, pin.neutral(model))
    out = {}
    for jid in range(2, model.njoints):
        kind = model.joints[jid].shortname()
        if kind not in _REVOLUTE and kind not in _PRISMATIC:
            raise ModelError(
                f"joint '{model.names[jid]}' has type {kind}; the MuJoCo model supports revolute, continuous "
                "and prismatic joints above the planar root"
            )
        s = np.asarray(data.joints[jid].S, dtype=float).reshape(6)
        axis = s[3:] if kind in _REVOLUTE else s[:3]
        out[jid] = ("hinge" if kind in _REVOLUTE else "slide", axis / np.linalg.norm(axis))
    return out


# ----------------------------------------------------------------------------- bodies
def body_names(robot: MobileManipulator, urdf_root: ET.Element) -> list[str]:
    """A MuJoCo body name per Pinocchio joint 1, 2, ...: the URDF link the joint moves.

    For the platform, the root link.
    """
    child_of = {}
    for j in urdf_root.findall("joint"):
        child = j.find("child")
        if child is not None:
            child_of[j.get("name", "")] = child.get("link", "")
    children = set(child_of.values())
    roots = [lk.get("name", "") for lk in urdf_root.findall("link") if lk.get("name") not in children]
    m = robot.model
    names = [roots[0] if len(roots) == 1 else "platform"]
    names += [child_of.get(m.names[j], m.names[j]) for j in range(2, m.njoints)]
    if len(set(names)) != len(names):
        names = [f"{m.names[j]}_body" for j in range(1, m.njoints)]
    return names


def _inertial(element: ET.Element, inertia: pin.Inertia, joint: str) -> None:
    """An ``<inertial>``: mass [kg], centre of mass [m] and full inertia about it [kg m^2], in the body frame.

    Raises:
        ModelError: the body of ``joint`` has no mass or a singular inertia (MuJoCo needs both in
            every moving body).
    """
    i = np.asarray(inertia.inertia, dtype=float)
    if not (inertia.mass > 0.0 and np.linalg.eigvalsh(i).min() > 0.0):
        raise ModelError(
            f"the body moved by joint '{joint}' has mass {inertia.mass:.3g} kg and inertia eigenvalues "
            f"{np.round(np.linalg.eigvalsh(i), 9).tolist()} kg m^2; MuJoCo needs mass and a positive definite "
            "inertia in every moving body (give its links an <inertial>)"
        )
    ET.SubElement(
        element,
        "inertial",
        {
            "pos": _vec(inertia.lever),
            "mass": _num(inertia.mass),
            "fullinertia": _vec((i[0, 0], i[1, 1], i[2, 2], i[0, 1], i[0, 2], i[1, 2])),
        },
    )


def _joint_ranges(robot: MobileManipulator, options: MujocoOptions) -> dict[str, tuple[float, float]]:
    """Joint name -> (lower, upper) [rad or m] for the arm joints with both URDF limits, when limits are on."""
    if not options.joint_limits:
        return {}
    lim = urdf_limits(robot).joints
    out = {}
    for name, lo, hi in zip(lim.joint_names, lim.lower, lim.upper):
        if name in robot.arm_joint_names and lo is not None and hi is not None:
            out[name] = (float(lo), float(hi))
    return out


def _bodies(
    robot: MobileManipulator,
    worldbody: ET.Element,
    names: list[str],
    axes: dict[int, tuple[str, FloatArray]],
    options: MujocoOptions,
) -> dict[int, ET.Element]:
    """The body tree under ``worldbody``: Pinocchio joint id -> its ``<body>``."""
    m = robot.model
    if not m.jointPlacements[1].isIdentity():
        raise ModelError("the planar root joint must be placed at the world origin (identity placement)")
    root = ET.SubElement(worldbody, "body", {"name": names[0], "pos": "0 0 0"})
    ET.SubElement(root, "freejoint", {"name": ROOT_JOINT_NAME})
    _inertial(root, m.inertias[1], ROOT_JOINT_NAME)
    elements = {1: root}
    ranges = _joint_ranges(robot, options)
    drives: dict[str, tuple[float, float, float]] = {}
    if options.drives is not None:
        a = options.drives.arrays(robot)
        drives = {n: (a.armature[i], a.damping[i], a.friction[i]) for i, n in enumerate(robot.nu_joint_names)}
    for jid in range(2, m.njoints):
        body = ET.SubElement(elements[int(m.parents[jid])], "body", {"name": names[jid - 1]})
        body.attrib.update(_placement_attributes(m.jointPlacements[jid]))
        kind, axis = axes[jid]
        name = m.names[jid]
        attrs = {"name": name, "type": kind, "axis": _vec(axis)}
        if name in ranges:
            attrs["range"] = _vec(ranges[name])
        armature = float(m.armature[m.joints[jid].idx_v])
        if armature != 0.0:
            attrs["armature"] = _num(armature)
        if name in drives:  # the drive profile's armature, viscous and Coulomb friction
            for key, value in zip(("armature", "damping", "frictionloss"), drives[name]):
                if value != 0.0:
                    attrs[key] = _num(value)
        ET.SubElement(body, "joint", attrs)
        _inertial(body, m.inertias[jid], name)
        elements[jid] = body
    return elements
