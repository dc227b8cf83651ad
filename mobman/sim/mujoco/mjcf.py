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
"""

from __future__ import annotations

import importlib
import math
import warnings
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pinocchio as pin

from mobman._types import FloatArray, IntArray
from mobman._validation import finite_float
from mobman.core.model import ROOT_JOINT_NAME, MobileManipulator
from mobman.description.limits import urdf_limits
from mobman.description.urdf_source import parse_urdf_xml
from mobman.errors import DependencyError, InputError, ModelError

INTEGRATORS = ("Euler", "RK4", "implicit", "implicitfast")
CONES = ("pyramidal", "elliptic")
#: Relative tolerance [1] of the build-time comparison of masses, centres of mass and inertias.
INERTIA_RTOL = 1e-9
#: Absolute floor [kg, m, kg m^2] of that comparison, for bodies whose values are all near zero.
INERTIA_ATOL = 1e-12
#: A wheel's collision radius may differ from ``robot.drive.wheel_radius_m`` by this much [m] unwarned.
RADIUS_TOL_M = 1e-6
#: A sphere of the platform whose lowest point is this close to the floor at rest is a support [m].
SUPPORT_GROUND_TOL_M = 1e-3
#: Name of the end-effector site (at the robot's end-effector frame).
END_EFFECTOR_SITE = "end_effector"
FLOOR_GEOM = "floor"
#: Prefix of the inactive equality constraints that lock each joint (``hold_<joint name>``).
HOLD_PREFIX = "hold_"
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


@dataclass(frozen=True)
class ContactSphere:
    """One ground contact of the MuJoCo model.

    Attributes:
        name: the MuJoCo geom's name.
        kind: ``"wheel"`` or ``"support"``.
        body: the MuJoCo body that carries it (a wheel's body, or the platform's).
        centre_m: its centre in that body's frame (the Pinocchio joint frame) [m].
        radius_m: its radius [m].
        source: where it comes from (the URDF link and shape, or the rule).
    """

    name: str
    kind: str
    body: str
    centre_m: tuple[float, float, float]
    radius_m: float
    source: str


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


# ----------------------------------------------------------------------------- URDF shapes
@dataclass(frozen=True)
class _RoundShape:
    """A sphere or cylinder of a URDF link, placed in its link's frame."""

    link: str
    tag: str
    kind: str
    radius_m: float
    placement: pin.SE3


def _urdf_number(link: str, what: str, raw: str | None) -> float:
    try:
        x = float(raw if raw is not None else "")
    except ValueError:
        raise ModelError(f"link '{link}': {what} {raw!r} is not a number") from None
    if not math.isfinite(x):
        raise ModelError(f"link '{link}': {what} {raw!r} is not finite")
    return x


def _origin(link: str, elem: ET.Element) -> pin.SE3:
    origin = elem.find("origin")
    if origin is None:
        return pin.SE3.Identity()
    xyz = [_urdf_number(link, "origin xyz", s) for s in origin.get("xyz", "0 0 0").split()]
    rpy = [_urdf_number(link, "origin rpy", s) for s in origin.get("rpy", "0 0 0").split()]
    if len(xyz) != 3 or len(rpy) != 3:
        raise ModelError(f"link '{link}': an <origin> needs three numbers in xyz and in rpy")
    return pin.SE3(pin.rpy.rpyToMatrix(*rpy), np.array(xyz))


def _round_shapes(urdf_root: ET.Element, link: str, tag: str) -> list[_RoundShape]:
    """The spheres and cylinders of ``link``'s ``<collision>`` (or ``<visual>``, ``tag``) elements."""
    out = []
    for lk in urdf_root.findall("link"):
        if lk.get("name") != link:
            continue
        for elem in lk.findall(tag):
            for kind in ("sphere", "cylinder"):
                shape = elem.find(f"geometry/{kind}")
                if shape is not None:
                    r = _urdf_number(link, f"<{tag}> {kind} radius", shape.get("radius"))
                    out.append(_RoundShape(link, tag, kind, r, _origin(link, elem)))
    return out


def _link_frames(model: pin.Model) -> dict[str, tuple[int, pin.SE3]]:
    """URDF link name -> (the Pinocchio joint that carries it, the link frame in that joint's frame)."""
    return {f.name: (int(f.parentJoint), f.placement) for f in model.frames if f.type == pin.FrameType.BODY}


# ----------------------------------------------------------------------------- joints
def joint_axes(model: pin.Model) -> dict[int, tuple[str, FloatArray]]:
    """For each Pinocchio joint j >= 2: (MuJoCo joint type ``"hinge"`` or ``"slide"``, unit axis in
    the joint's frame), from the joint's motion subspace.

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


# ----------------------------------------------------------------------------- contacts
def _wheel_contact(
    robot: MobileManipulator,
    urdf_root: ET.Element,
    links: dict[str, tuple[int, pin.SE3]],
    joint: str,
    axis: FloatArray,
    body: str,
) -> ContactSphere:
    """The ground-contact sphere of wheel ``joint`` (unit ``axis`` in its frame, MuJoCo ``body``): the
    largest collision cylinder or sphere of the links it moves, centred on the axle."""
    jid = robot.model.getJointId(joint)
    moved = [name for name, (j, _) in links.items() if j == jid]
    shapes = [s for link in moved for s in _round_shapes(urdf_root, link, "collision")]
    if not shapes:
        raise ModelError(
            f"wheel link '{moved[0] if moved else joint}' has no collision cylinder or sphere; the MuJoCo model "
            "needs one for the wheel's ground contact"
        )
    shape = max(shapes, key=lambda s: s.radius_m)
    centre = (links[shape.link][1] * shape.placement).translation
    along = float(centre @ axis) * axis
    if np.linalg.norm(centre - along) > RADIUS_TOL_M:
        raise ModelError(
            f"the collision {shape.kind} of wheel link '{shape.link}' is centred "
            f"{np.linalg.norm(centre - along):.3g} m off the axle of '{joint}'"
        )
    r_drive = robot.drive.wheel_radius_m
    if abs(shape.radius_m - r_drive) > RADIUS_TOL_M:
        warnings.warn(
            f"wheel link '{shape.link}': collision radius {shape.radius_m:.6g} m, drive radius {r_drive:.6g} m; "
            "the MuJoCo wheel uses the collision radius",
            stacklevel=5,
        )
    side = "right" if joint == robot.drive.right_joint else "left"
    return ContactSphere(
        name=f"wheel_{side}_contact",
        kind="wheel",
        body=body,
        centre_m=(float(along[0]), float(along[1]), float(along[2])),
        radius_m=shape.radius_m,
        source=f"collision {shape.kind} of {shape.link}",
    )


def _support_candidates(
    urdf_root: ET.Element, links: dict[str, tuple[int, pin.SE3]], tag: str
) -> list[tuple[FloatArray, str]]:
    """(centre in P [m], description) of the spheres and horizontal cylinders of the platform's links
    (``tag``: collision or visual) whose lowest point is within :data:`SUPPORT_GROUND_TOL_M` of the floor."""
    found = []
    for link in sorted(name for name, (j, _) in links.items() if j == 1):
        for shape in _round_shapes(urdf_root, link, tag):
            placed = links[link][1] * shape.placement
            if shape.kind == "cylinder" and abs(placed.rotation[2, 2]) > RADIUS_TOL_M:
                continue  # a cylinder that does not roll on its side is no caster wheel
            centre = placed.translation
            if abs(centre[2] - shape.radius_m) <= SUPPORT_GROUND_TOL_M and centre[2] > 0.0:
                found.append((centre.copy(), f"{tag} {shape.kind} of {shape.link}"))
    return found


def rule_supports(robot: MobileManipulator) -> list[tuple[FloatArray, str]]:
    """Supports for a platform without caster shapes: two spheres of radius r / 2 on the platform's
    centre line, one half-track b ahead of P0 and one behind it (P0: the axle midpoint; r, b from
    ``robot.drive``), so that the contacts make a square, with the wheels at its two other corners.
    Returns (centre in P [m], description) for each."""
    d = robot.drive
    x0, y0 = d.axle_midpoint_m
    r, b = d.wheel_radius_m, d.half_track_m
    return [(np.array([x0 + s * b, y0, r / 2.0]), "rule: r / 2 sphere, b from P0 on the centre line") for s in (1, -1)]


def _support_contacts(
    robot: MobileManipulator, urdf_root: ET.Element, links: dict[str, tuple[int, pin.SE3]], root_body: str
) -> list[ContactSphere]:
    """The platform's support spheres: from its collision shapes, else its visual shapes, else the rule."""
    found = _support_candidates(urdf_root, links, "collision") or _support_candidates(urdf_root, links, "visual")
    if not found:
        found = rule_supports(robot)
    return [
        ContactSphere(
            name=f"support_{k}",
            kind="support",
            body=root_body,
            centre_m=(float(c[0]), float(c[1]), float(c[2])),
            radius_m=float(c[2]),
            source=source,
        )
        for k, (c, source) in enumerate(found)
    ]


def _check_support_polygon(robot: MobileManipulator, points: FloatArray) -> None:
    """Warn when the robot's mass centre at its neutral configuration is outside the polygon of its
    contact centres ``points`` ((n, 2) in P [m])."""
    from scipy.spatial import ConvexHull, QhullError

    m = robot.model
    com = pin.centerOfMass(m, m.createData(), pin.neutral(m))[:2]
    try:
        hull = ConvexHull(points)
        inside = bool(np.all(hull.equations[:, :2] @ com + hull.equations[:, 2] <= 1e-9))
    except QhullError:  # all contacts on one line
        inside = False
    if not inside:
        warnings.warn(
            f"{robot.name}: the mass centre at the neutral configuration, ({com[0]:.4g}, {com[1]:.4g}) m in P, "
            "lies outside the polygon of its ground contacts; the MuJoCo platform will tip",
            stacklevel=5,
        )


# ----------------------------------------------------------------------------- bodies
def body_names(robot: MobileManipulator, urdf_root: ET.Element) -> list[str]:
    """A MuJoCo body name per Pinocchio joint 1, 2, ...: the URDF link the joint moves (the root link
    for the platform)."""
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
        ET.SubElement(body, "joint", attrs)
        _inertial(body, m.inertias[jid], name)
        elements[jid] = body
    return elements


def _contact_geoms(elements: dict[str, ET.Element], contacts: list[ContactSphere], options: MujocoOptions) -> None:
    """The wheel and support spheres in their bodies (``elements``: body name -> ``<body>``): they
    collide with the floor only (contype 1, conaffinity 0), and their priority 1 makes their
    ``condim`` and friction the contact's."""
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


def _contacts(
    robot: MobileManipulator, urdf_root: ET.Element, names: list[str], axes: dict[int, tuple[str, FloatArray]]
) -> list[ContactSphere]:
    """The two wheel spheres (right, left) then the supports, after checking that they hold the robot up."""
    m = robot.model
    links = _link_frames(m)
    wheels = []
    points = []
    for joint in (robot.drive.right_joint, robot.drive.left_joint):
        jid = m.getJointId(joint)
        wheel = _wheel_contact(robot, urdf_root, links, joint, axes[jid][1], names[jid - 1])
        wheels.append(wheel)
        points.append((m.jointPlacements[jid] * pin.SE3(np.eye(3), np.array(wheel.centre_m))).translation[:2])
    supports = _support_contacts(robot, urdf_root, links, names[0])
    points += [np.array(c.centre_m[:2]) for c in supports]
    _check_support_polygon(robot, np.array(points))
    return wheels + supports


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
    """The compiled MuJoCo model of ``robot`` (the module docstring says how it is built), checked
    against Pinocchio (:func:`check_inertias`).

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
