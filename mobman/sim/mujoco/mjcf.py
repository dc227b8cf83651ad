"""The MuJoCo model (MJCF) of a loaded :class:`mobman.core.model.MobileManipulator`.

:func:`mjcf_model` writes the MJCF from the robot's Pinocchio model and its URDF, compiles it and
checks it against Pinocchio. Frames: W is the world (z up, the floor is z = 0); P is the platform
frame (the URDF root link: x forward, y left, z up, origin on the ground); every other frame is a
Pinocchio joint frame.

* **Bodies.** The platform (Pinocchio's joint 1, ``root_joint``) is a body with a free joint, so it
  can roll, pitch and sink on its contacts; its x, y and yaw are mobman's planar coordinates. Every
  further Pinocchio joint is a child body placed at ``model.jointPlacements[j]`` in its parent
  joint's body, with a hinge (revolute, continuous) or slide (prismatic) joint along the joint's
  axis in its own frame (read from Pinocchio's motion subspace). The URDF joints that Pinocchio
  locked are not there: their links' inertias are lumped into the joint bodies already, and each
  body's ``<inertial>`` is ``model.inertias[j]`` (mass, centre of mass, full inertia about it).
  Nothing else adds mass: ``inertiafromgeom`` is off and the compiler's mass and inertia bounds are 0.
* **Wheels.** Each driving wheel touches the ground through one sphere of the radius of the wheel
  link's URDF collision cylinder (or sphere), centred on the wheel axle: a single contact point
  under the wheel centre, with sliding friction only (``condim`` 3), as in mobman's point-contact
  rolling constraint, which has no torsional resistance. MuJoCo's own cylinder would touch the floor
  along a line (several contact points across the tyre): turning on the spot would scrub and the
  yaw would meet a friction torque that mobman's model does not have.
* **Supports (casters).** The platform's other contacts come from spheres of links fixed to the
  platform body (neither wheels nor arm) whose lowest point is within
  :data:`SUPPORT_GROUND_TOL_M` of the floor at rest; a horizontal cylinder (a caster wheel) counts as
  a sphere of its radius at its centre. The URDF's collision shapes are searched first, then its
  visual shapes; when neither has one, :func:`rule_supports` adds two. Each becomes a frictionless
  sphere (``condim`` 1) whose radius is its centre's height, so it touches the floor at rest: the
  casters only keep the platform level, as the planar root joint does in mobman.
* **Contacts.** Only wheel and support spheres collide, and only with the floor plane: every other
  geom has ``contype = conaffinity = 0`` (no self-collision). The wheel and support geoms have
  priority 1, so their ``condim`` and friction set the contact's; contact softness is MuJoCo's
  default (``solref`` (0.02 s, 1), ``solimp`` (0.9, 0.95, 1 mm, 0.5, 2)) unless
  :class:`MujocoOptions` says otherwise: it is what MuJoCo is tuned and documented for, and its
  0.02 s time constant is well above the 2 time steps MuJoCo needs at 1 kHz.
* **Actuators.** One ``motor`` (gear 1, no control limit: the caller clips at the efforts) per
  joint of nu: right wheel, left wheel, then the arm joints (:attr:`MujocoModel.actuated_joints`).
* **Gravity** is Pinocchio's ``model.gravity`` (-9.81 m/s^2 along z for a loaded URDF).
* **Also in the model:** a site :data:`END_EFFECTOR_SITE` at the end-effector frame; one inactive
  equality constraint per joint (``hold_<joint>``), which :class:`mobman.sim.mujoco.plant.MujocoPlant`
  switches on only while the robot settles in ``reset``; with ``joint_limits``, the arm joints'
  URDF position limits as joint ranges; MuJoCo's automatic reset on a bad acceleration is off, so
  that a diverging state reaches the plant's check.

The build-time check (:func:`check_inertias`) compares every body's mass, centre of mass and
inertia about it in the compiled model with Pinocchio's, to :data:`INERTIA_RTOL` of the body's
largest value (at least :data:`INERTIA_ATOL`), and the total mass.

This module writes the MJCF and compiles it; the options are :mod:`mobman.sim.mujoco.options`, the body tree
:mod:`mobman.sim.mujoco.bodies` and the wheel and support spheres :mod:`mobman.sim.mujoco.contacts`.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from mobman._types import IntArray
from mobman.core.model import MobileManipulator
from mobman.description.urdf_source import parse_urdf_xml
from mobman.errors import ModelError
from mobman.sim.mujoco.bodies import _bodies, _num, _placement_attributes, _vec, body_names, joint_axes
from mobman.sim.mujoco.contacts import ContactSphere, _contacts
from mobman.sim.mujoco.options import MujocoOptions, mujoco_module

#: Relative tolerance [1] of the build-time comparison of masses, centres of mass and inertias.
INERTIA_RTOL = 1e-9
#: Absolute floor [kg, m, kg m^2] of that comparison, for bodies whose values are all near zero.
INERTIA_ATOL = 1e-12
#: Name of the end-effector site (at the robot's end-effector frame).
END_EFFECTOR_SITE = "end_effector"
FLOOR_GEOM = "floor"
#: Prefix of the inactive equality constraints that lock each joint (``hold_<joint name>``).
HOLD_PREFIX = "hold_"


@dataclass(frozen=True, eq=False)
class MujocoModel:
    """A robot's compiled MuJoCo model and the maps between mobman's coordinates and MuJoCo's.

    mobman's ``coords`` are (x, y, heading of P in W, then one value per joint in Pinocchio's
    velocity order); MuJoCo's ``qpos`` starts with the platform's free joint (position of P in W
    [m], quaternion (w, x, y, z) of P in W), ``qvel`` with its linear velocity in W [m/s] and its
    angular velocity in P [rad/s]; the joints follow.

    Attributes:
        xml: the MJCF text.
        model: the compiled ``mujoco.MjModel``.
        options: the options it was built with.
        bodies: the MuJoCo body of each Pinocchio joint 1, 2, ... (index j - 1 for joint j).
        actuated_joints: the joints of the actuators, in the order of nu (and of ``ctrl``).
        contacts: the wheel and support spheres.
        root_body: the platform body's id.
        end_effector_site: the id of the site at the end-effector frame.
        joint_qpos: for coords[3:], their ``qpos`` addresses.
        joint_dof: for v[3:] (Pinocchio's joint rates), their ``qvel`` addresses.
        nu_qpos: the ``qpos`` address of each joint of nu.
        nu_dof: the ``qvel`` address of each joint of nu.
        joint_holds: for coords[3:], the id of the (inactive) equality constraint that can lock the
            joint at a value: ``eq_data[id, 0]`` is that value minus the joint's ``qpos0``.
    """

    xml: str
    model: Any
    options: MujocoOptions
    bodies: tuple[str, ...]
    actuated_joints: tuple[str, ...]
    contacts: tuple[ContactSphere, ...]
    root_body: int
    end_effector_site: int
    joint_qpos: IntArray = field(repr=False)
    joint_dof: IntArray = field(repr=False)
    nu_qpos: IntArray = field(repr=False)
    nu_dof: IntArray = field(repr=False)
    joint_holds: IntArray = field(repr=False)


def _contact_geoms(elements: dict[str, ET.Element], contacts: list[ContactSphere], options: MujocoOptions) -> None:
    """The wheel and support spheres in their bodies (``elements``: body name -> ``<body>``).

    They collide with the floor only (contype 1, conaffinity 0), and their priority 1 makes their ``condim`` and
    friction the contact's.
    """
    for c in contacts:
        mu = options.wheel_friction if c.kind == "wheel" else options.caster_friction
        attrs = {
            "name": c.name,
            "type": "sphere",
            "size": _num(c.radius_m),
            "pos": _vec(c.centre_m),
            "contype": "1",
            "conaffinity": "0",
            "priority": "1",
            "condim": "3" if mu > 0.0 else "1",
            "friction": f"{_num(mu)} 0 0",
        }
        if options.contact_solref is not None:
            attrs["solref"] = _vec(options.contact_solref)
        if options.contact_solimp is not None:
            attrs["solimp"] = _vec(options.contact_solimp)
        ET.SubElement(elements[c.body], "geom", attrs)


def _header(robot: MobileManipulator, options: MujocoOptions) -> ET.Element:
    """``<mujoco>`` with the compiler settings that keep Pinocchio's inertias and the physics options."""
    top = ET.Element("mujoco", {"model": robot.name})
    ET.SubElement(
        top,
        "compiler",
        {
            "angle": "radian",
            "autolimits": "true",
            "inertiafromgeom": "false",
            "balanceinertia": "false",
            "boundmass": "0",
            "boundinertia": "0",
        },
    )
    option = ET.SubElement(
        top,
        "option",
        {
            "timestep": _num(options.timestep_s),
            "integrator": options.integrator,
            "gravity": _vec(robot.model.gravity.linear),
            "cone": options.cone,
            "impratio": _num(options.impratio),
        },
    )
    # a diverging state must stay visible to the plant's check, not be silently reset by MuJoCo
    ET.SubElement(option, "flag", {"autoreset": "disable"})
    default = ET.SubElement(top, "default")
    ET.SubElement(default, "geom", {"contype": "0", "conaffinity": "0"})
    return top


def _floor(worldbody: ET.Element, options: MujocoOptions) -> None:
    """The floor: the plane z = 0 of W, with the wheels' friction (the contact geoms' priority decides)."""
    attrs = {
        "name": FLOOR_GEOM,
        "type": "plane",
        "size": "0 0 1",
        "contype": "0",
        "conaffinity": "1",
        "condim": "1",
        "friction": f"{_num(options.wheel_friction)} 0 0",
    }
    ET.SubElement(worldbody, "geom", attrs)


def mjcf_text(robot: MobileManipulator, options: MujocoOptions | None = None) -> tuple[str, list[ContactSphere]]:
    """The MJCF text of ``robot`` (see the module docstring) and its ground contacts, not compiled.

    Raises:
        ModelError: an unsupported joint type, a wheel link without a collision cylinder or sphere,
            a moving body without mass or with a singular inertia.
    """
    opts = options if options is not None else MujocoOptions()
    m = robot.model
    urdf_root = parse_urdf_xml(robot.urdf_xml, f"URDF of {robot.name}")
    names = body_names(robot, urdf_root)
    axes = joint_axes(m)
    top = _header(robot, opts)
    worldbody = ET.SubElement(top, "worldbody")
    _floor(worldbody, opts)
    elements = _bodies(robot, worldbody, names, axes, opts)
    contacts = _contacts(robot, urdf_root, names, axes)
    _contact_geoms({names[jid - 1]: el for jid, el in elements.items()}, contacts, opts)
    ee = m.frames[robot.end_effector_frame_id]
    site = {"name": END_EFFECTOR_SITE, "size": "0.01"} | _placement_attributes(ee.placement)
    ET.SubElement(elements[int(ee.parentJoint)], "site", site)
    actuators = ET.SubElement(top, "actuator")
    for joint in robot.nu_joint_names:
        ET.SubElement(actuators, "motor", {"name": joint, "joint": joint, "gear": "1"})
    equality = ET.SubElement(top, "equality")
    for jid in range(2, m.njoints):  # inactive joint locks: MujocoPlant.reset settles the platform with them
        attrs = {"name": f"{HOLD_PREFIX}{m.names[jid]}", "joint1": m.names[jid], "polycoef": "0 0 0 0 0"}
        ET.SubElement(equality, "joint", attrs | {"active": "false"})
    ET.indent(top)
    return ET.tostring(top, encoding="unicode") + "\n", contacts


def check_inertias(robot: MobileManipulator, model: Any, bodies: tuple[str, ...]) -> None:
    """Compare the compiled model's body masses, centres of mass and inertias about them with Pinocchio's.

    Each MuJoCo body's inertia about its centre of mass in its frame is rebuilt as
    R diag(``body_inertia``) R^T, R the rotation of ``body_iquat``; mass, ``body_ipos`` and that
    tensor must equal Pinocchio's ``model.inertias[j]`` to :data:`INERTIA_RTOL` of the body's
    largest value (at least :data:`INERTIA_ATOL`); so must the total mass.

    Raises:
        ModelError: naming the first body that differs.
    """
    mj = mujoco_module()
    pm = robot.model
    rot = np.empty(9)
    for jid, name in enumerate(bodies, start=1):
        bid = mj.mj_name2id(model, mj.mjtObj.mjOBJ_BODY, name)
        ref = pm.inertias[jid]
        mj.mju_quat2Mat(rot, model.body_iquat[bid])
        r = rot.reshape(3, 3)
        tensor = r @ np.diag(model.body_inertia[bid]) @ r.T
        pairs = (
            ("mass", float(model.body_mass[bid]), float(ref.mass)),
            ("centre of mass", np.asarray(model.body_ipos[bid]), np.asarray(ref.lever)),
            ("inertia", tensor, np.asarray(ref.inertia)),
        )
        for what, got, want in pairs:
            tol = max(INERTIA_RTOL * float(np.max(np.abs(want))), INERTIA_ATOL)
            if float(np.max(np.abs(np.asarray(got) - want))) > tol:
                raise ModelError(
                    f"MuJoCo body '{name}' (joint '{pm.names[jid]}') has a {what} that differs from Pinocchio's "
                    f"by {float(np.max(np.abs(np.asarray(got) - want))):.3g} (tolerance {tol:.3g})"
                )
    total, want = float(np.sum(model.body_mass)), float(sum(pm.inertias[j].mass for j in range(1, pm.njoints)))
    if abs(total - want) > max(INERTIA_RTOL * want, INERTIA_ATOL):
        raise ModelError(f"the MuJoCo model's total mass {total!r} kg differs from Pinocchio's {want!r} kg")


def _addresses(robot: MobileManipulator, model: Any) -> dict[str, IntArray]:
    """The qpos / qvel addresses of coords[3:], v[3:] and nu, and the joint locks (see :class:`MujocoModel`)."""
    mj = mujoco_module()
    pm = robot.model
    joint_qpos = np.zeros(pm.nv - 3, dtype=np.intp)
    joint_dof = np.zeros(pm.nv - 3, dtype=np.intp)
    holds = np.zeros(pm.nv - 3, dtype=np.intp)
    for jid in range(2, pm.njoints):
        k = pm.joints[jid].idx_v - 3
        mj_id = mj.mj_name2id(model, mj.mjtObj.mjOBJ_JOINT, pm.names[jid])
        joint_qpos[k], joint_dof[k] = model.jnt_qposadr[mj_id], model.jnt_dofadr[mj_id]
        holds[k] = mj.mj_name2id(model, mj.mjtObj.mjOBJ_EQUALITY, f"{HOLD_PREFIX}{pm.names[jid]}")
    nu_k = robot.nu_v_indices - 3
    return {
        "joint_qpos": joint_qpos,
        "joint_dof": joint_dof,
        "nu_qpos": joint_qpos[nu_k].copy(),
        "nu_dof": joint_dof[nu_k].copy(),
        "joint_holds": holds,
    }


def mjcf_model(robot: MobileManipulator, options: MujocoOptions | None = None) -> MujocoModel:
    """The compiled MuJoCo model of ``robot``, checked against Pinocchio (:func:`check_inertias`).

    The module docstring says how it is built.

    Args:
        robot: the robot as simulated (e.g. with a payload already in its Pinocchio model).
        options: how to build it (default :class:`MujocoOptions`).

    Raises:
        DependencyError: MuJoCo is not installed.
        ModelError: an unsupported joint type, a wheel link without a collision cylinder or sphere,
            a moving body without mass or with a singular inertia, MuJoCo refusing the model, or a
            body whose mass or inertia differs from Pinocchio's.

    Warns:
        UserWarning: a wheel's collision radius differs from ``robot.drive.wheel_radius_m`` by more
            than :data:`RADIUS_TOL_M` (the collision radius is used: it is the robot's physical
            wheel); the robot's mass centre at rest lies outside its contacts' polygon.
    """
    mj = mujoco_module()
    opts = options if options is not None else MujocoOptions()
    xml, contacts = mjcf_text(robot, opts)
    try:
        model = mj.MjModel.from_xml_string(xml)
    except ValueError as exc:
        message = " ".join(str(exc).split())
        raise ModelError(f"MuJoCo cannot compile the model of {robot.name}: {message}") from None
    bodies = tuple(body_names(robot, parse_urdf_xml(robot.urdf_xml, f"URDF of {robot.name}")))
    check_inertias(robot, model, bodies)
    root_body = mj.mj_name2id(model, mj.mjtObj.mjOBJ_BODY, bodies[0])
    site = mj.mj_name2id(model, mj.mjtObj.mjOBJ_SITE, END_EFFECTOR_SITE)
    return MujocoModel(
        xml=xml,
        model=model,
        options=opts,
        bodies=bodies,
        actuated_joints=robot.nu_joint_names,
        contacts=tuple(contacts),
        root_body=int(root_body),
        end_effector_site=int(site),
        **_addresses(robot, model),
    )
