"""Bring your own robot: turn a differential-drive URDF into a :class:`MobileManipulator`.

What :func:`load_urdf` does, in order:

1. reads the URDF (a path or the XML text); DOCTYPE and entity declarations are
   refused, never expanded; every number the model depends on is read strictly
   (:func:`mobman.description.urdf_checks.read_numbers`): a non-numeric, non-finite,
   absurd or missing value is refused, naming the link or joint, element and attribute;
2. builds a Pinocchio model with a planar root joint (x, y, heading) on the
   URDF's root link, which becomes the platform frame (x forward, z up, origin
   on the ground); what Pinocchio's C++ URDF parser prints is captured and becomes
   part of the error, or a warning, never console output;
3. finds the two driving wheel joints (given, or every revolute/continuous
   joint whose name contains "wheel" and not "caster") and checks that they
   make a differential drive: both carried directly by the platform body,
   coaxial, the axle along the platform's y axis, equal radii;
4. takes the wheel radius from the wheel link's cylinder (collision, else
   visual) or, failing that, the axle height above the root frame;
5. keeps the driving wheels and the arm joints (given, those from the platform to the given
   end effector, or the one serial chain from the platform to a tip: see :func:`load_urdf`)
   and locks every other joint at a reference value (passive casters included: their inertia joins the platform
   body, their rolling is not modelled because they carry no modelled load);
   joints with several coordinates (planar, floating, spherical) at their neutral
   configuration;
6. compares the model with an independent reading of the file by yourdfpy
   (:func:`mobman.description.urdf_crosscheck.cross_check`) and refuses link inertias
   no rigid body has (:func:`mobman.description.urdf_checks.check_inertias`).

Step 6 runs right after step 5, so the drive geometry of steps 3 and 4 is read from a checked model.

This module holds :func:`load_urdf`, the locking of step 5 and :func:`mount_arm_urdf`; the reading of step 1 is
:mod:`mobman.description.urdf_source`, the drive of steps 3 and 4 :mod:`mobman.description.urdf_drive`, and the
choice of the arm chain and its tip :mod:`mobman.description.urdf_arm`.
"""

from __future__ import annotations

import math
import warnings
import xml.etree.ElementTree as ET
from collections.abc import Mapping, Sequence
from pathlib import Path

import pinocchio as pin

from mobman.core.model import ROOT_JOINT_NAME, MobileManipulator
from mobman.description.urdf_arm import _arm_joints, _no_arm, _Tree
from mobman.description.urdf_checks import check_inertias, read_numbers
from mobman.description.urdf_crosscheck import cross_check
from mobman.description.urdf_drive import _drive_geometry, _find_wheels
from mobman.description.urdf_output import ParserOutput, one_line
from mobman.description.urdf_source import (
    _urdf_joints,
    check_mesh_paths,
    found_package_dirs,
    parse_urdf_xml,
    read_urdf_text,
)
from mobman.errors import LockedJointWarning, ModelError


def load_urdf(
    source: str | Path,
    *,
    wheel_joints: Sequence[str] | None = None,
    arm_joints: Sequence[str] | None = None,
    end_effector_frame: str | None = None,
    wheel_radius: float | None = None,
    locked_configuration: Mapping[str, float] | None = None,
    package_dirs: Sequence[str | Path] = (),
    name: str | None = None,
) -> MobileManipulator:
    """Load a differential-drive mobile manipulator from a URDF file or text.

    Args:
        source: path to a ``.urdf`` file or the URDF XML text.
        wheel_joints: (right, left) driving wheel joint names; found by name if omitted.
        arm_joints: the arm joints to control, in order. By default the movable joints from the platform
            to ``end_effector_frame`` when it is given, else the one candidate arm chain (below).
        end_effector_frame: frame (link) of the end effector; by default the tip link of the arm chain.
        wheel_radius: override the wheel radius read from the URDF [m].
        locked_configuration: values for the joints held fixed (default 0, or
            the middle of the joint's limits when 0 is outside them).
        package_dirs: directories that hold ``package://`` mesh paths; by default, for a URDF file, those found
            above it (:func:`mobman.description.urdf_source.found_package_dirs`: a URDF inside its package, as
            example-robot-data's are, finds its meshes by itself).
        name: label for the robot (default: the URDF's robot name).

    The arm chain, when neither ``arm_joints`` nor ``end_effector_frame`` is given: "movable" joints are
    revolute, continuous or prismatic ones other than the wheels and the casters (joints named "caster"),
    and the platform is the root link with every link joined to it rigidly. A chain starts at a movable joint
    on the platform and follows the movable joints below it while there is one. Where several follow (a
    fork), the chain ends before the fork when every branch is a serial chain shorter than the chain (the
    fingers of a hand: a gripper ends the arm), and splits into one candidate per branch otherwise (a torso
    that carries an arm and another arm, say). Joints whose branch ends in sensor frames only (a pan-tilt
    camera head: links named with a word of :data:`SENSOR_WORDS`) are no branch. With one candidate, it is
    the arm; with several, a :class:`ModelError` lists them, each with its tip. The tip link of a chain is,
    among the leaf links (links without child joints) of the rigid body moved by its last joint, the one
    farthest from that joint's origin that is not a sensor frame (its child link when there is none): the
    default end effector, never a camera frame.

    Raises:
        ModelError: malformed URDF, a number that is not a plain finite decimal within +-1e6 or is
            missing, a negative mass, an impossible inertia, a model that differs from an independent
            reading of the file, missing joints, a base that is not a differential drive, or several
            candidate arm chains (the message says which check failed, on one line, and which option
            fixes it).

    Warns:
        UserWarning: when Pinocchio's URDF parser printed something but the model still equals the
            file (for example a visual shape urdfdom does not know), with what it printed.
    """
    xml, where = read_urdf_text(source)
    root = parse_urdf_xml(xml, where)
    joints = _urdf_joints(root)
    inertias = read_numbers(root)
    if not package_dirs and where != "URDF text":  # a URDF inside its package: the root is above it
        package_dirs = found_package_dirs(root, Path(where))
    check_mesh_paths(root, package_dirs, Path(where).parent if where != "URDF text" else None)
    wheels = _find_wheels(joints, wheel_joints)
    output = ParserOutput()
    failure: Exception | None = None
    with output.capture():
        try:
            full = pin.buildModelFromXML(xml, pin.JointModelPlanar())
        except (RuntimeError, ValueError) as exc:
            failure = exc
    if failure is not None:
        said = f"; its URDF parser reported: {output.text()}" if output.text() else ""
        raise ModelError(f"Pinocchio cannot build a model from {where}: {one_line(failure)}{said}")
    if full.njoints < 2 or full.names[1] != ROOT_JOINT_NAME:
        raise ModelError(f"{where}: Pinocchio did not attach the planar root joint")
    movable = [full.names[j] for j in range(2, full.njoints)]
    if ROOT_JOINT_NAME in movable:
        raise ModelError(f"the URDF has a movable joint named '{ROOT_JOINT_NAME}', mobman's name for the planar root")
    tree = _Tree(root, joints, [*wheels, *(n for n in joints if "caster" in n.lower())])
    arm = _arm_joints(tree, movable, wheels, arm_joints, end_effector_frame)
    kept = [*wheels, *arm]
    with output.capture():
        model, locked = _lock_joints(full, movable, kept, locked_configuration or {})
    link_body = cross_check(model, xml, kept, locked, where=where, parser_output=output.text(), root=root)
    check_inertias(model, inertias, link_body)
    if output.text():
        warnings.warn(f"Pinocchio's URDF parser reported on {where}: {output.text()}", stacklevel=2)
    drive = _drive_geometry(model, root, joints, wheels, wheel_radius, explicit_order=wheel_joints is not None)
    if end_effector_frame is None:  # after the drive's checks: a wheel on a suspension is the first thing to say
        end_effector_frame = tree.tip(arm[-1]) if arm else _no_arm(tree, given=arm_joints is not None)
    _check_masses(model, wheels)
    com = model.inertias[1].lever
    return MobileManipulator(
        name=name or root.get("name") or "robot",
        model=model,
        drive=drive,
        arm_joint_names=tuple(arm),
        end_effector_frame=end_effector_frame,
        urdf_xml=xml,
        package_dirs=tuple(str(p) for p in package_dirs),
        locked_joints=locked,
        platform_com_m=(float(com[0]), float(com[1])),
        source=where,
    )


def _lock_joints(
    full: pin.Model, movable: Sequence[str], kept: Sequence[str], values: Mapping[str, float]
) -> tuple[pin.Model, dict[str, float]]:
    """The model with every movable joint not in ``kept`` locked, and the locked values.

    A joint with one coordinate (revolute, prismatic) is locked at ``values[name]``, by default 0, or
    the middle of its limits when 0 is outside them; a continuous joint (coordinates cos, sin) at the
    angle ``values[name]``, default 0. A joint with more coordinates (planar, floating, spherical, ...)
    is locked at Pinocchio's neutral configuration (zero position, identity quaternion or rotation);
    one value cannot say more, so giving one is an error. Its locked value is reported as 0.0.
    """
    unknown = [n for n in values if n not in movable]
    if unknown:
        raise ModelError(f"locked_configuration names unknown joint(s) {unknown}; movable joints are {movable}")
    q_ref = pin.neutral(full)
    locked: dict[str, float] = {}
    lock_ids = []
    several: list[str] = []  # the joints of several coordinates, locked at their neutral configuration
    for n in movable:
        if n in kept:
            continue
        jid = full.getJointId(n)
        j = full.joints[jid]
        if n in values:
            try:
                given = float(values[n])
            except (TypeError, ValueError):
                raise ModelError(f"locked_configuration['{n}'] must be a number, got {values[n]!r}") from None
            if not math.isfinite(given):
                raise ModelError(f"locked_configuration['{n}'] must be finite, got {given}")
        if j.nq == 1:
            lo, hi = full.lowerPositionLimit[j.idx_q], full.upperPositionLimit[j.idx_q]
            default = 0.0 if lo <= 0.0 <= hi else 0.5 * (lo + hi)
            value = float(values.get(n, default))
            q_ref[j.idx_q] = value
        elif j.nq == 2 and j.nv == 1:  # continuous: the angle as (cos, sin)
            value = float(values.get(n, 0.0))
            q_ref[j.idx_q : j.idx_q + 2] = (math.cos(value), math.sin(value))
        else:  # planar, floating, spherical, ...: q_ref holds Pinocchio's neutral configuration already
            if n in values:
                raise ModelError(
                    f"locked_configuration gives one value for joint '{n}' ({j.shortname()}, {j.nq} coordinates); "
                    "mobman locks such joints at their neutral configuration only"
                )
            value = 0.0
            several.append(f"'{n}' ({j.shortname()}, {j.nq} coordinates)")
        locked[n] = value
        lock_ids.append(jid)
    if several:
        warnings.warn(
            f"joint(s) {', '.join(several)} locked at their neutral configuration: mobman moves revolute, continuous "
            "and prismatic joints only, so the model leaves them out",
            LockedJointWarning,
            stacklevel=3,
        )
    return (pin.buildReducedModel(full, lock_ids, q_ref) if lock_ids else full), locked


def _check_masses(model: pin.Model, wheels: Sequence[str]) -> None:
    for n in wheels:
        if model.inertias[model.getJointId(n)].mass <= 0.0:
            raise ModelError(f"driving wheel '{n}' has zero mass; give the wheel link an <inertial>")
    if model.inertias[1].mass <= 0.0:
        raise ModelError("the platform body has zero mass; give the root links an <inertial>")


def mount_arm_urdf(
    platform_xml: str,
    arm_xml: str,
    *,
    parent_link: str,
    xyz: Sequence[float] = (0.0, 0.0, 0.0),
    rpy: Sequence[float] = (0.0, 0.0, 0.0),
    name: str | None = None,
) -> str:
    """Return one URDF with the arm of ``arm_xml`` fixed on ``parent_link`` of the platform.

    Links, joints and materials of both are kept (names must not collide);
    the arm's root link is attached with a fixed joint at ``xyz`` [m] /
    ``rpy`` [rad] in ``parent_link``'s frame.
    """
    plat = parse_urdf_xml(platform_xml, "platform URDF")
    arm = parse_urdf_xml(arm_xml, "arm URDF")
    plat_links = {lk.get("name", "") for lk in plat.findall("link")}
    if parent_link not in plat_links:
        raise ModelError(f"parent_link '{parent_link}' is not a link of the platform; links are {sorted(plat_links)}")
    arm_links = [lk.get("name", "") for lk in arm.findall("link")]
    clash = sorted(plat_links & set(arm_links))
    if clash:
        raise ModelError(f"platform and arm both define link(s) {clash}")
    children = {c.get("link") for j in arm.findall("joint") if (c := j.find("child")) is not None}
    roots = [n for n in arm_links if n not in children]
    if len(roots) != 1:
        raise ModelError(f"arm URDF must have one root link, found {roots}")
    merged = ET.Element("robot", {"name": name or f"{plat.get('name')}_with_{arm.get('name')}"})
    have_materials = set()
    for elem in list(plat) + list(arm):
        if elem.tag == "material":
            if elem.get("name") in have_materials:
                continue
            have_materials.add(elem.get("name"))
        if elem.tag in ("link", "joint", "material"):
            merged.append(elem)
    mount = ET.SubElement(merged, "joint", {"name": f"{roots[0]}_mount_joint", "type": "fixed"})
    ET.SubElement(mount, "parent", {"link": parent_link})
    ET.SubElement(mount, "child", {"link": roots[0]})
    ET.SubElement(
        mount, "origin", {"xyz": " ".join(repr(float(v)) for v in xyz), "rpy": " ".join(repr(float(v)) for v in rpy)}
    )
    ET.indent(merged)
    return '<?xml version="1.0"?>\n' + ET.tostring(merged, encoding="unicode") + "\n"
