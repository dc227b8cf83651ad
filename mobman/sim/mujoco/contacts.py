"""The MuJoCo model's ground contacts (:class:`ContactSphere`), read from the URDF's round shapes.

One sphere per driving wheel on its axle, and the platform's supports (its caster spheres and cylinders, else two by
:func:`rule_supports`), checked to hold the robot up.
"""

from __future__ import annotations

import math
import warnings
import xml.etree.ElementTree as ET
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from mobman._types import FloatArray
from mobman.core.model import MobileManipulator
from mobman.errors import ModelError

#: A wheel's collision radius may differ from ``robot.drive.wheel_radius_m`` by this much [m] unwarned.
RADIUS_TOL_M = 1e-6
#: A sphere of the platform whose lowest point is this close to the floor at rest is a support [m].
SUPPORT_GROUND_TOL_M = 1e-3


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


# ----------------------------------------------------------------------------- contacts
def _wheel_contact(
    robot: MobileManipulator,
    urdf_root: ET.Element,
    links: dict[str, tuple[int, pin.SE3]],
    joint: str,
    axis: FloatArray,
    body: str,
) -> ContactSphere:
    """The ground-contact sphere of wheel ``joint``, centred on the axle.

    The largest collision cylinder or sphere of the links it moves; ``axis``: the unit axis in the joint's frame,
    ``body``: its MuJoCo body.
    """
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
    """(centre in P [m], description) of the platform's round shapes that reach the floor.

    The spheres and horizontal cylinders of the platform's links (``tag``: collision or visual) whose lowest point is
    within :data:`SUPPORT_GROUND_TOL_M` of the floor.
    """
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
    """Supports for a platform without caster shapes: two spheres of radius r / 2 on the platform's centre line.

    One half-track b ahead of P0 and one behind it (P0: the axle midpoint; r, b from ``robot.drive``), so that the
    contacts make a square, with the wheels at its two other corners. Returns (centre in P [m], description) for each.
    """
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
    """Warn when the robot's mass centre at its neutral configuration is outside its contacts' polygon.

    The polygon of the contact centres ``points`` ((n, 2) in P [m]).
    """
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
