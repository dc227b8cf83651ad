"""Checks that make a loaded robot the robot in its URDF file, or a clear refusal.

:func:`mobman.description.loader.load_urdf` runs them in this order:

1. :func:`read_numbers` reads every number the model depends on strictly, before Pinocchio sees the
   file: masses, inertias, origins, axes, limits, the sizes of the visual and collision shapes, and
   the joints' dynamics, mimic, calibration and safety numbers. A number that is not a plain decimal,
   not finite, beyond +-1e6 (:data:`MAX_MAGNITUDE`, an absurd length [m], mass [kg] or inertia
   [kg m^2] for a robot) or missing where the URDF format requires it is a
   :class:`mobman.errors.ModelError` that names the link or joint, the element and the attribute. So
   are a negative mass, a negative size or limit, a zero-length axis or an ``<axis>`` without
   ``xyz`` (urdfdom reads it as a zero axis, yourdfpy as 1 0 0), duplicate elements a URDF
   parser would silently skip, unknown joint types, and joints that do not form one tree.
2. :class:`mobman.description.urdf_output.ParserOutput` captures what Pinocchio's C++ URDF parser
   (urdfdom) prints on the file descriptors 1 and 2, so that it becomes part of an error or a warning
   instead of console noise.
3. :func:`mobman.description.urdf_crosscheck.cross_check` compares the model Pinocchio built, after
   the locked joints are merged, with an independent reading of the same text by yourdfpy (see its
   docstring for what is compared and why the tolerance is :data:`CROSS_CHECK_RTOL`).
4. :func:`check_inertias` refuses link inertias no rigid body can have: not positive semi-definite,
   or principal moments that violate the triangle inequality.
"""

from __future__ import annotations

import contextlib
import math
import xml.etree.ElementTree as ET
from collections import defaultdict
from collections.abc import Mapping, Sequence
from typing import NoReturn

import numpy as np
import pinocchio as pin

from mobman._types import FloatArray
from mobman.errors import ModelError

#: The largest magnitude a URDF number may have: lengths [m], masses [kg], inertias [kg m^2], angles,
#: limits. 1e6 m or 1e6 kg is no robot; larger numbers are typos or exporter failures (1e308).
MAX_MAGNITUDE = 1e6
#: Relative tolerance of :func:`cross_check` (see there).
CROSS_CHECK_RTOL = 1e-9
#: Relative tolerance of :func:`check_inertias`, against the largest principal moment of the body
#: the link is welded into (see there).
INERTIA_RTOL = 1e-6
#: The joint types of the URDF format.
URDF_JOINT_TYPES = ("revolute", "continuous", "prismatic", "fixed", "floating", "planar")
_AXIS_TYPES = {"revolute", "continuous", "prismatic", "planar"}
_MIN_AXIS_NORM = 1e-9
_INERTIA_ATTRIBUTES = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")
#: Optional numbers of a joint, by element (urdfdom requires k_velocity in a <safety_controller>).
_JOINT_EXTRAS = {
    "dynamics": (("damping", False), ("friction", False)),
    "mimic": (("multiplier", False), ("offset", False)),
    "calibration": (("rising", False), ("falling", False)),
    "safety_controller": (
        ("soft_lower_limit", False),
        ("soft_upper_limit", False),
        ("k_position", False),
        ("k_velocity", True),
    ),
}

#: A link's mass [kg] and its inertia matrix about its mass centre in the <inertial> frame [kg m^2].
LinkInertia = tuple[float, FloatArray]


# ----------------------------------------------------------------------------------- strict numbers
class _Reader:
    """Reads the numbers of one link or joint; every refusal names it, the element and the attribute."""

    __slots__ = ("owner",)

    def __init__(self, owner: str):
        self.owner = owner

    def fail(self, path: str, text: str) -> NoReturn:
        raise ModelError(f"{self.owner}: {path} {text}" if path else f"{self.owner} {text}")

    def child(self, elem: ET.Element, tag: str, path: str, *, required: bool = False) -> ET.Element | None:
        found = elem.findall(tag)
        if len(found) > 1:
            self.fail(path, f"has {len(found)} <{tag}> elements; URDF parsers silently use the first one")
        if not found:
            if required:
                self.fail(path, f"has no <{tag}> element")
            return None
        return found[0]

    def token(self, path: str, where: str, tok: str, *, single: bool) -> float:
        """One number, as urdfdom and yourdfpy both read it: a plain decimal, finite, within +-1e6.

        ``where`` is 'attribute a="..."'; messages quote the token too when it is one of several.
        """
        what = where if single else f"{where}: {tok}"
        if tok.isascii() and "_" not in tok:  # float() also takes '1_0' and non-ASCII digits; urdfdom does not
            try:
                x = float(tok)
            except ValueError:
                pass
            else:
                if abs(x) <= MAX_MAGNITUDE:
                    return x
                if math.isfinite(x):
                    self.fail(path, f"{what} is beyond +-1e6, an absurd value for a robot")
                self.fail(path, f"{what} is not finite")
        self.fail(path, f"{where} is empty" if not tok else f"{what} is not a number")

    def number(
        self, elem: ET.Element, path: str, attr: str, *, default: float | None = None, nonnegative: bool = False
    ) -> float:
        """The attribute ``attr`` as one number; missing is an error when there is no ``default``."""
        raw = elem.get(attr)
        if raw is None:
            if default is None:
                self.fail(path, f"has no attribute {attr}")
            return default
        try:  # the common case, checked as token() would: plain ASCII decimal, no trailing space, within range
            x = float(raw)
        except ValueError:
            x = math.nan
        if not (abs(x) <= MAX_MAGNITUDE and raw.isascii() and "_" not in raw and not raw[-1:].isspace()):
            where = f'attribute {attr}="{raw}"'
            if raw != raw.rstrip():
                self.fail(path, f"{where} ends with a space, which urdfdom (Pinocchio's URDF parser) does not read")
            x = self.token(path, where, raw.strip(), single=True)
        if nonnegative and x < 0.0:
            self.fail(path, f'attribute {attr}="{raw}" is negative')
        return x

    def vector(
        self, elem: ET.Element, path: str, attr: str, *, required: bool = False, nonnegative: bool = False
    ) -> tuple[float, ...] | None:
        """The attribute ``attr`` as three numbers, or None when it is absent (and not ``required``)."""
        raw = elem.get(attr)
        if raw is None:
            if required:
                self.fail(path, f"has no attribute {attr}")
            return None
        tokens = raw.split()
        a = b = c = math.nan
        if len(tokens) == 3:
            with contextlib.suppress(ValueError):  # the common case, as in number()
                a, b, c = float(tokens[0]), float(tokens[1]), float(tokens[2])
        values: tuple[float, ...] = (a, b, c)
        where = f'attribute {attr}="{raw}"'
        if not (abs(a) <= MAX_MAGNITUDE and abs(b) <= MAX_MAGNITUDE and abs(c) <= MAX_MAGNITUDE) or not (
            raw.isascii() and "_" not in raw
        ):
            if len(tokens) != 3:
                self.fail(path, f"{where} has {len(tokens)} numbers, not 3")
            values = tuple(self.token(path, where, t, single=False) for t in tokens)
        if nonnegative and min(values) < 0.0:
            self.fail(path, f"{where} has a negative entry")
        return values

    def origin(self, elem: ET.Element, path: str) -> None:
        origin = self.child(elem, "origin", path)
        if origin is not None:
            where = f"{path}/<origin>" if path else "<origin>"
            self.vector(origin, where, "xyz")
            self.vector(origin, where, "rpy")


def _read_link(link: ET.Element, name: str) -> LinkInertia | None:
    r = _Reader(f"link '{name}'")
    inertia: LinkInertia | None = None
    inertial = r.child(link, "inertial", "")
    if inertial is not None:
        r.origin(inertial, "<inertial>")
        mass_elem = r.child(inertial, "mass", "<inertial>", required=True)
        assert mass_elem is not None
        mass = r.number(mass_elem, "<inertial>/<mass>", "value")
        if mass < 0.0:
            r.fail(
                "<inertial>/<mass>", f'attribute value="{mass_elem.get("value")}" is a negative mass; a mass is >= 0 kg'
            )
        inertia_elem = r.child(inertial, "inertia", "<inertial>", required=True)
        assert inertia_elem is not None
        ixx, ixy, ixz, iyy, iyz, izz = (r.number(inertia_elem, "<inertial>/<inertia>", a) for a in _INERTIA_ATTRIBUTES)
        inertia = (mass, np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]]))
    for tag in ("visual", "collision"):
        elems = link.findall(tag)
        for k, elem in enumerate(elems):
            path = f"<{tag}>" if len(elems) == 1 else f"<{tag}> #{k + 1}"
            r.origin(elem, path)
            geometry = r.child(elem, "geometry", path, required=True)
            assert geometry is not None
            shapes = list(geometry)
            if not shapes:
                r.fail(f"{path}/<geometry>", "has no shape (box, cylinder, sphere or mesh)")
            for shape in shapes:
                where = f"{path}/<geometry>/<{shape.tag}>"
                if shape.tag == "box":
                    r.vector(shape, where, "size", required=True, nonnegative=True)
                elif shape.tag in ("cylinder", "sphere"):
                    r.number(shape, where, "radius", nonnegative=True)
                    if shape.tag == "cylinder":
                        r.number(shape, where, "length", nonnegative=True)
                elif shape.tag == "mesh":
                    if not shape.get("filename"):
                        r.fail(where, "has no attribute filename")
                    r.vector(shape, where, "scale")
    return inertia


def _read_joint(joint: ET.Element, name: str, links: set[str]) -> tuple[str, str]:
    """Check one joint's numbers; return its (parent, child) links."""
    r = _Reader(f"joint '{name}'")
    kind = joint.get("type")
    if kind is None:
        r.fail("", f"has no attribute type (one of {', '.join(URDF_JOINT_TYPES)})")
    if kind not in URDF_JOINT_TYPES:
        r.fail("", f"has type {kind!r}; a URDF joint is one of {', '.join(URDF_JOINT_TYPES)}")
    ends = []
    for tag in ("parent", "child"):
        elem = r.child(joint, tag, "", required=True)
        assert elem is not None
        link = elem.get("link")
        if not link:
            r.fail(f"<{tag}>", "has no attribute link")
        if link not in links:
            r.fail(f"<{tag}>", f"names link '{link}', which the URDF does not define")
        ends.append(link)
    r.origin(joint, "")
    axis = r.child(joint, "axis", "")
    if axis is not None:
        if kind in _AXIS_TYPES and axis.get("xyz") is None:  # urdfdom reads a zero axis, yourdfpy (1, 0, 0)
            r.fail("<axis>", "has no attribute xyz (omit the <axis> element for the default axis 1 0 0)")
        xyz = r.vector(axis, "<axis>", "xyz")
        if xyz is not None and kind in _AXIS_TYPES and math.hypot(*xyz) < _MIN_AXIS_NORM:
            r.fail("<axis>", f'attribute xyz="{axis.get("xyz")}" has zero length; a joint axis is a direction')
    limit = r.child(joint, "limit", "")
    if limit is None and kind in ("revolute", "prismatic"):
        r.fail("", f"has type {kind} but no <limit> element (with effort, velocity, lower and upper)")
    if limit is not None:
        lower = r.number(limit, "<limit>", "lower", default=0.0)
        upper = r.number(limit, "<limit>", "upper", default=0.0)
        r.number(limit, "<limit>", "effort", nonnegative=True)
        r.number(limit, "<limit>", "velocity", nonnegative=True)
        if kind in ("revolute", "prismatic") and lower > upper:
            r.fail("<limit>", f"has lower={lower:g} above upper={upper:g}")
    for tag, attributes in _JOINT_EXTRAS.items():
        elem = r.child(joint, tag, "")
        if elem is not None:
            for attr, required in attributes:
                r.number(elem, f"<{tag}>", attr, default=None if required else 0.0)
    return ends[0], ends[1]


def _check_tree(links: Sequence[str], edges: Sequence[tuple[str, str, str]]) -> None:
    """One tree: each link the child of at most one joint, one root, every link reachable from it."""
    parent_joint: dict[str, str] = {}
    children: dict[str, list[str]] = defaultdict(list)
    for joint, parent, child in edges:
        if child in parent_joint:
            raise ModelError(
                f"link '{child}' is the child of two joints, '{parent_joint[child]}' and '{joint}'; a URDF is a tree"
            )
        if parent == child:
            raise ModelError(f"joint '{joint}' connects link '{child}' to itself")
        parent_joint[child] = joint
        children[parent].append(child)
    roots = [n for n in links if n not in parent_joint]
    if len(roots) != 1:
        if not roots:
            raise ModelError("the URDF has no root link: its joints form a cycle")
        raise ModelError(f"the URDF has {len(roots)} root links {roots[:6]}; a URDF is one tree with one root link")
    seen = {roots[0]}
    stack = [roots[0]]
    while stack:
        for child in children[stack.pop()]:
            if child not in seen:
                seen.add(child)
                stack.append(child)
    if len(seen) != len(links):
        lost = sorted(set(links) - seen)
        raise ModelError(
            f"link(s) {lost[:6]} are not connected to the root link '{roots[0]}': their joints form a cycle"
        )


def read_numbers(root: ET.Element) -> dict[str, LinkInertia]:
    """Read every number of the ``<robot>`` element ``root`` strictly; return each link's inertia.

    Raises :class:`ModelError` naming the link or joint, the element and the attribute for a number
    that is not a plain decimal (``1_0``, ``0x10`` and ``1,5`` are not), not finite, beyond
    +-:data:`MAX_MAGNITUDE`, or missing where the URDF format requires it (``<mass value>``, the six
    ``<inertia>`` entries, a ``<limit>``'s effort and velocity, a shape's sizes); for a negative mass,
    size, effort or velocity; a zero-length axis; a revolute or prismatic joint without ``<limit>``;
    lower above upper; duplicate ``<inertial>``, ``<mass>``, ``<origin>``, ... elements; unknown joint
    types; joints naming undefined links; and joints that do not form one tree. Single numbers may
    not end with a space (urdfdom would drop the element and carry on).

    The returned map holds, for each link with an ``<inertial>``, its mass [kg] and its inertia
    matrix [kg m^2], for :func:`check_inertias`.
    """
    link_elems = root.findall("link")
    if not link_elems:
        raise ModelError("the URDF defines no <link>")
    names = []
    inertias: dict[str, LinkInertia] = {}
    for link in link_elems:
        name = link.get("name")
        if not name:
            raise ModelError("the URDF has a <link> without a name")
        names.append(name)
        inertia = _read_link(link, name)
        if inertia is not None:
            inertias[name] = inertia
    known = set(names)
    edges = []
    for joint in root.findall("joint"):
        name = joint.get("name") or "?"
        parent, child = _read_joint(joint, name, known)
        edges.append((name, parent, child))
    _check_tree(names, edges)
    return inertias


# ----------------------------------------------------------------------------------- inertia validity
def check_inertias(model: pin.Model, inertias: Mapping[str, LinkInertia], body: Mapping[str, str]) -> None:
    """Refuse a link inertia that no rigid body has: not positive semi-definite, or against the triangle inequality.

    For each link of ``inertias`` (:func:`read_numbers`), the principal moments I1 <= I2 <= I3 of its
    inertia matrix must satisfy I1 >= 0 (positive semi-definite) and I1 + I2 >= I3 (the triangle
    inequality of every mass distribution), each up to :data:`INERTIA_RTOL` = 1e-6 times the largest
    principal moment of the link or of the body it is welded into in ``model`` (``body``: link ->
    joint, from :func:`cross_check`), whichever is larger. The model's dynamics see only the body, so
    a violation below a millionth of the body's inertia is round-off of printed numbers, or a part
    too small to matter: TIAGo's 1 mg antennas have principal moments (-3.5e-8, 3.5e-8, 9.1e-8)
    kg m^2 on a base body a million times larger, and load as they did before.
    """
    if not inertias:
        return
    names = list(inertias)
    moments = np.linalg.eigvalsh(np.stack([inertias[n][1] for n in names]))
    body_moments = np.linalg.eigvalsh(np.stack([model.inertias[j].inertia for j in range(model.njoints)]))
    jid_of = {n: i for i, n in enumerate(model.names)}
    scale = np.array([max(moments[k, 2], body_moments[jid_of[body[n]], 2], 0.0) for k, n in enumerate(names)])
    tol = INERTIA_RTOL * scale
    negative = np.flatnonzero(moments[:, 0] < -tol)
    if negative.size:
        k = int(negative[0])
        raise ModelError(
            f"link '{names[k]}': the matrix of <inertial>/<inertia> is not positive semi-definite: its principal "
            f"moments are {_principal(moments[k])} kg m^2, and no body has a negative moment of inertia"
        )
    violated = np.flatnonzero(moments[:, 0] + moments[:, 1] < moments[:, 2] - tol)
    if violated.size:
        k = int(violated[0])
        i1, i2, i3 = moments[k]
        raise ModelError(
            f"link '{names[k]}': the principal moments {_principal(moments[k])} kg m^2 of <inertial>/<inertia> "
            f"violate the triangle inequality I1 + I2 >= I3 ({i1 + i2:.6g} < {i3:.6g}); no rigid body has this inertia"
        )


def _principal(values: FloatArray) -> str:
    return "(" + ", ".join(f"{v:.6g}" for v in values) + ")"
