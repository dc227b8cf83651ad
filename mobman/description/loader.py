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
"""

from __future__ import annotations

import math
import os
import re
import warnings
import xml.etree.ElementTree as ET
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
import pinocchio as pin

from mobman._types import FloatArray
from mobman.core.model import ROOT_JOINT_NAME, DriveGeometry, MobileManipulator
from mobman.description.urdf_checks import check_inertias, read_numbers
from mobman.description.urdf_crosscheck import cross_check
from mobman.description.urdf_output import ParserOutput, one_line
from mobman.errors import ModelError

_MOVABLE = {"revolute", "continuous", "prismatic"}
_TOL_GEOMETRY = 1e-6  # [m] or [1]: URDF numbers are typed by hand to ~1e-9; 1e-6 accepts round-off only


def read_urdf_text(source: str | Path) -> tuple[str, str]:
    """Return (xml_text, description) for a URDF path or an XML string."""
    if isinstance(source, str) and not source.strip():
        raise ModelError("URDF is empty")
    if isinstance(source, Path) or (isinstance(source, str) and "<" not in source):
        path = Path(source)
        if not path.is_file():
            raise ModelError(f"URDF file not found: {path}")
        try:
            return path.read_text(encoding="utf-8"), str(path)
        except (OSError, UnicodeDecodeError) as exc:
            raise ModelError(f"cannot read URDF file {path}: {exc}") from None
    return str(source), "URDF text"


def parse_urdf_xml(xml: str, what: str = "URDF") -> ET.Element:
    """Parse URDF text into its ``<robot>`` element, refusing entities and malformed XML."""
    if not xml.strip():
        raise ModelError(f"{what} is empty")
    if re.search(r"<!(DOCTYPE|ENTITY)", xml):
        raise ModelError(
            f"{what} declares a DOCTYPE or XML entities; mobman does not expand entities or external "
            "includes (expand xacro/entities beforehand)"
        )
    try:
        root = ET.fromstring(xml)
    except ET.ParseError as exc:
        raise ModelError(f"{what} is not well-formed XML: {exc}") from None
    if root.tag != "robot":
        raise ModelError(f"{what} must have <robot> as its root element, found <{root.tag}>")
    includes = [e.get("filename", "?") for e in root.iter() if str(e.tag).rsplit("}", 1)[-1] == "include"]
    if includes:
        raise ModelError(
            f"{what} includes other files ({', '.join(includes)}); mobman does not expand includes (run xacro first)"
        )
    return root


def check_mesh_paths(root: ET.Element, package_dirs: Sequence[str | Path], base_dir: Path | None) -> None:
    """Refuse mesh file names that resolve outside the package roots (or the URDF's directory).

    ``package://name/rest`` must stay inside ``<package_dir>/name`` after normalisation; a relative
    file name inside ``base_dir``; an absolute one (or ``file://``) inside a package root or ``base_dir``.
    Only the names are checked here; missing files are reported when the geometry is loaded.
    """
    tops = [Path(p).resolve() for p in package_dirs]
    roots = tops + ([base_dir.resolve()] if base_dir else [])
    directories: dict[str, str] = {}  # directory -> its resolution, shared by the meshes in it
    package_roots: dict[tuple[Path, str], Path] = {}
    for mesh in root.iter("mesh"):
        name = mesh.get("filename", "")
        if name.startswith("package://"):
            pkg, _, rest = name[len("package://") :].partition("/")
            for top in tops or [Path("/nonexistent")]:
                inside = Path(_realpath(os.path.join(top, pkg, rest), directories))
                if (top, pkg) not in package_roots:
                    package_roots[top, pkg] = (top / pkg).resolve()
                if not inside.is_relative_to(package_roots[top, pkg]):
                    raise ModelError(f"mesh path {name!r} escapes its package root {top / pkg}")
            continue
        path = Path(name[len("file://") :] if name.startswith("file://") else name)
        if not path.is_absolute():
            if base_dir is None:
                raise ModelError(f"relative mesh path {name!r} in URDF text: give package:// paths or absolute ones")
            path = base_dir / path
        resolved = Path(_realpath(str(path), directories))
        if not any(resolved.is_relative_to(r) for r in roots):
            raise ModelError(
                f"mesh path {name!r} lies outside the package roots {[str(r) for r in roots]}; "
                "pass its directory with {package_dirs}",
                options={"package_dirs": ("dir", "...")},
            )


def _realpath(path: str, directories: dict[str, str]) -> str:
    """``str(Path(path).resolve())``, with the resolution of the directory cached in ``directories``.

    ``realpath(d/name) == realpath(realpath(d)/name)``, and the second needs one ``lstat`` of the last
    component (a symbolic link there is resolved in full) instead of one per component.
    """
    head, name = os.path.split(path)
    if not head or name in ("", ".", ".."):
        return str(Path(path).resolve())
    parent = directories.get(head)
    if parent is None:
        parent = directories[head] = str(Path(head).resolve())
    candidate = os.path.join(parent, name)
    try:
        return str(Path(candidate).resolve()) if os.path.islink(candidate) else candidate
    except OSError:
        return str(Path(path).resolve())


def _urdf_joints(root: ET.Element) -> dict[str, ET.Element]:
    joints: dict[str, ET.Element] = {}
    for j in root.findall("joint"):
        name = j.get("name")
        if not name:
            raise ModelError("URDF has a <joint> without a name")
        if name in joints:
            raise ModelError(f"URDF declares joint '{name}' twice")
        joints[name] = j
    links = [link.get("name") for link in root.findall("link")]
    dup = sorted({n for n in links if links.count(n) > 1 and n})
    if dup:
        raise ModelError(f"URDF declares link(s) {dup} more than once")
    return joints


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


#: Words that mark a link as a sensor frame (a whole word of its name, split at anything but letters): such a
#: link is never a default end effector, and a chain whose leaf links are all sensor frames (a pan-tilt camera
#: head) is not an arm.
SENSOR_WORDS = frozenset(
    {"camera", "cam", "optical", "sensor", "rgb", "depth", "imu", "laser", "lidar", "scan", "sonar", "xtion", "kinect"}
)


class _Tree:
    """The URDF's links and joints as a tree, with the rules that choose the arm chain and its tip.

    ``excluded`` (the wheels and casters) are never arm joints, and the walks never enter what they carry; the
    joints that carry them (a suspension) are locked, so the walks treat them as rigid.
    "Movable" means revolute, continuous or prismatic; other joints (fixed, and floating or planar ones,
    which the loader locks) join a link rigidly to its parent.
    """

    def __init__(self, root: ET.Element, joints: Mapping[str, ET.Element], excluded: Sequence[str]):
        self.joints = joints
        self.below: dict[str, list[str]] = {}  # link -> its child joints, in file order
        self.parent: dict[str, str] = {}  # link -> its parent joint
        for name in joints:
            self.below.setdefault(self.end(name, "parent"), []).append(name)
            self.parent[self.end(name, "child")] = name
        self.excluded = set(excluded)
        self.rigid: set[str] = set()  # the movable joints that carry a wheel or caster: locked, so rigid here
        for joint in excluded:
            while joint := self.parent.get(self.end(joint, "parent"), ""):
                if self.movable(joint):
                    self.rigid.add(joint)
        self.links = [lk.get("name", "") for lk in root.findall("link")]
        self.root = next(n for n in self.links if n not in self.parent)

    def end(self, joint: str, tag: str) -> str:
        """The link named by ``<parent>`` or ``<child>`` of ``joint`` (checked by read_numbers already)."""
        elem = self.joints[joint].find(tag)
        return str(elem.get("link") if elem is not None else "")

    def movable(self, joint: str) -> bool:
        """A revolute, continuous or prismatic joint that does not carry a wheel or caster."""
        return self.joints[joint].get("type") in _MOVABLE and joint not in self.rigid

    def body(self, link: str) -> list[str]:
        """``link`` and the links joined to it rigidly (through joints that are not movable), in file order."""
        links = [link]
        for j in self.below.get(link, []):
            if not self.movable(j):
                links += self.body(self.end(j, "child"))
        return links

    def carried(self, link: str) -> list[str]:
        """The movable joints, wheels and casters left out, on the rigid body that starts at ``link``."""
        return [
            j for lk in self.body(link) for j in self.below.get(lk, []) if self.movable(j) and j not in self.excluded
        ]

    def leaves(self, joint: str) -> list[str]:
        """The links without child joints anywhere below ``joint``."""
        child = self.end(joint, "child")
        below = [j for j in self.below.get(child, []) if j not in self.excluded]
        return [leaf for j in below for leaf in self.leaves(j)] if below else [child]

    def is_sensor(self, link: str) -> bool:
        """A link named as a sensor frame (:data:`SENSOR_WORDS`), or one placed at zero offset from a sensor frame
        (an optical frame is its camera link, turned)."""
        if set(re.split(r"[^a-z]+", link.lower())) & SENSOR_WORDS:
            return True
        joint = self.parent.get(link)
        if joint is None or self.movable(joint):
            return False
        return not np.any(self.origin(joint)[0]) and self.is_sensor(self.end(joint, "parent"))

    def origin(self, joint: str) -> tuple[FloatArray, FloatArray]:
        """The joint's ``<origin>``: translation [m] and rotation matrix."""
        elem = self.joints[joint].find("origin")
        xyz = [float(v) for v in (elem.get("xyz", "0 0 0") if elem is not None else "0 0 0").split()]
        rpy = [float(v) for v in (elem.get("rpy", "0 0 0") if elem is not None else "0 0 0").split()]
        return np.array(xyz), pin.rpy.rpyToMatrix(*rpy)

    def carries_more_than_sensors(self, joint: str) -> bool:
        """Whether a leaf link below ``joint`` is not a sensor frame."""
        return not all(self.is_sensor(leaf) for leaf in self.leaves(joint))

    def arm_children(self, joint: str) -> list[str]:
        """The movable joints that follow ``joint``, without those that carry only sensor frames."""
        return [j for j in self.carried(self.end(joint, "child")) if self.carries_more_than_sensors(j)]

    def serial_length(self, joint: str) -> int | None:
        """The number of joints from ``joint`` to its leaf when no joint below it branches, else None."""
        n, nxt = 1, self.arm_children(joint)
        while len(nxt) == 1:
            n, nxt = n + 1, self.arm_children(nxt[0])
        return None if nxt else n

    def chains(self) -> list[list[str]]:
        """The candidate arm chains from the platform (see :func:`load_urdf`)."""
        starts = [j for j in self.carried(self.root) if self.carries_more_than_sensors(j)]
        return [chain for j in starts for chain in self._chains_from([j])]

    def _chains_from(self, path: list[str]) -> list[list[str]]:
        nxt = self.arm_children(path[-1])
        while len(nxt) == 1:
            path, nxt = [*path, nxt[0]], self.arm_children(nxt[0])
        lengths = [self.serial_length(j) for j in nxt]
        if all(n is not None and n < len(path) for n in lengths):  # a leaf, or a hand: the chain ends here
            return [path]
        return [chain for j in nxt for chain in self._chains_from([*path, j])]

    def chain_to(self, frame: str) -> list[str]:
        """The movable joints from the platform to the link (or the child link of the joint) ``frame``."""
        if frame in self.links:
            link = frame
        elif frame in self.joints:
            link = self.end(frame, "child")
        else:
            raise ModelError(
                f"{{end_effector_frame}} '{frame}' is neither a link nor a joint of the URDF",
                options={"end_effector_frame": None},
            )
        chain = []
        while link in self.parent:
            joint = self.parent[link]
            if joint in self.excluded:
                raise ModelError(f"end-effector frame '{frame}' is carried by the wheel or caster joint '{joint}'")
            if self.movable(joint):
                chain.append(joint)
            link = self.end(joint, "parent")
        return chain[::-1]

    def tip(self, joint: str) -> str:
        """The tip link of a chain that ends at ``joint``: of the leaf links of the rigid body moved by ``joint``
        that are not sensor frames, the farthest from the joint's origin (the first in the file on a tie);
        ``joint``'s child link when there is none."""
        first = self.end(joint, "child")
        places = self._places(first, np.zeros(3), np.eye(3))
        leaves = [lk for lk in self.body(first) if not self.below.get(lk) and not self.is_sensor(lk)]
        return max(leaves, key=lambda lk: round(float(np.linalg.norm(places[lk])), 9), default=first)

    def _places(self, link: str, p: FloatArray, rot: FloatArray) -> dict[str, FloatArray]:
        """Positions [m] of the links of ``link``'s rigid body, in a frame where ``link`` is at ``p``, turned by
        ``rot``."""
        places = {link: p}
        for j in self.below.get(link, []):
            if not self.movable(j):
                xyz, r = self.origin(j)
                places |= self._places(self.end(j, "child"), p + rot @ xyz, rot @ r)
        return places

    def describe(self, chain: Sequence[str]) -> str:
        """``tip 'link' via joint, joint, ...``"""
        return f"tip '{self.tip(chain[-1])}' via {', '.join(chain)}"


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
        package_dirs: directories that hold ``package://`` mesh paths.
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


def _arm_joints(
    tree: _Tree,
    movable: Sequence[str],
    wheels: Sequence[str],
    arm_joints: Sequence[str] | None,
    end_effector_frame: str | None,
) -> list[str]:
    """The arm joints: the user's (checked), else the chain to ``end_effector_frame``, else the one candidate."""
    if arm_joints is None:
        if end_effector_frame is not None:
            return tree.chain_to(end_effector_frame)
        chains = tree.chains()
        if len(chains) > 1:
            raise ModelError(
                f"the URDF has {len(chains)} candidate arm chains from the platform: "
                + "; ".join(f"({i}) {tree.describe(c)}" for i, c in enumerate(chains, 1))
                + "; choose one with {arm_joints} or {end_effector_frame}",
                options={"arm_joints": ("joint", "..."), "end_effector_frame": "link"},
            )
        return chains[0] if chains else []
    arm = list(arm_joints)
    missing = [n for n in arm if n not in movable]
    if missing:
        raise ModelError(f"arm joint(s) {missing} are not movable joints of the URDF; movable joints are {movable}")
    if set(arm) & set(wheels):
        raise ModelError(f"joint(s) {sorted(set(arm) & set(wheels))} cannot be both wheel and arm joints")
    if len(set(arm)) != len(arm):
        raise ModelError(f"{{arm_joints}} lists a joint twice: {arm}", options={"arm_joints": None})
    return arm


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
        locked[n] = value
        lock_ids.append(jid)
    return (pin.buildReducedModel(full, lock_ids, q_ref) if lock_ids else full), locked


def _no_arm(tree: _Tree, *, given: bool) -> str:
    """Refuse a robot without arm joints (``given``: by the caller) whose end effector is not given."""
    others = [n for n in tree.joints if tree.movable(n) and n not in tree.excluded]
    if given:
        what = "no arm joints are given"
    else:
        what = f"its movable joints {others} carry sensor frames only" if others else "it has no movable joint"
        what = f"besides the wheels and casters {what}"
    raise ModelError(
        f"the robot has no arm: {what}; pass {{arm_joints}} or {{end_effector_frame}}",
        options={"arm_joints": ("joint", "..."), "end_effector_frame": "link"},
    )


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
