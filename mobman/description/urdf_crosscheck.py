"""An independent reading of a URDF (yourdfpy) compared with the model Pinocchio built from it.

Whatever the C++ parser drops or repairs silently is refused (:func:`cross_check`).
"""

from __future__ import annotations

import io
import math
import re
import xml.etree.ElementTree as ET
from collections import defaultdict
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import pinocchio as pin

from mobman._types import FloatArray
from mobman.core.model import ROOT_JOINT_NAME
from mobman.description.urdf_checks import CROSS_CHECK_RTOL
from mobman.description.urdf_output import one_line
from mobman.errors import ModelError

# ----------------------------------------------------------------------------------- cross-check
_XML_DECLARATION = re.compile(r"\A\s*<\?xml[^>]*\?>")
_EYE4: FloatArray = np.eye(4)


def _independent_reading(xml: str, root: ET.Element | None) -> tuple[dict[str, Any], list[Any]]:
    """yourdfpy's reading of every link's ``<inertial>`` (name -> ``yourdfpy.Inertial`` or None) and joint.

    yourdfpy's element readers run on the ElementTree of the text (``root``, parsed here when None):
    they are the ones ``yourdfpy.URDF.load`` uses, minus its visuals, collisions, materials and a
    second XML parse, which the comparison does not need. Should a yourdfpy version lack them, its
    public ``URDF.load`` is used instead.
    """
    try:
        import yourdfpy
    except ImportError as exc:  # pragma: no cover - yourdfpy is a dependency of mobman
        raise ModelError(f"the URDF cross-check needs yourdfpy (a dependency of mobman): {exc}") from None
    parse_inertial = getattr(yourdfpy.URDF, "_parse_inertial", None)
    parse_joint = getattr(yourdfpy.URDF, "_parse_joint", None)
    try:
        if parse_inertial is None or parse_joint is None:  # pragma: no cover - another yourdfpy version
            urdf = yourdfpy.URDF.load(
                io.BytesIO(_XML_DECLARATION.sub("", xml, count=1).encode()),
                build_scene_graph=False,
                load_meshes=False,
            )
            return {link.name: link.inertial for link in urdf.robot.links}, list(urdf.robot.joints)
        if root is None:
            root = ET.fromstring(xml)
        inertials = {link.attrib["name"]: parse_inertial(link.find("inertial")) for link in root.findall("link")}
        return inertials, [parse_joint(joint) for joint in root.findall("joint")]
    except Exception as exc:  # any failure of the second reader is a refusal, never a traceback
        raise ModelError(
            f"yourdfpy cannot read the URDF for the cross-check: {type(exc).__name__}: {one_line(exc)}"
        ) from None


def _rotation(axis: FloatArray, angle: float) -> FloatArray:
    """Rotation by ``angle`` [rad] about the unit vector ``axis`` (Rodrigues)."""
    x, y, z = axis
    k = np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])
    out: FloatArray = np.eye(3) + math.sin(angle) * k + (1.0 - math.cos(angle)) * (k @ k)
    return out


def _motion(kind: str, axis: FloatArray, value: float) -> FloatArray:
    """The transform a joint of URDF type ``kind`` adds at its locked ``value`` (neutral for multi-DoF joints)."""
    if kind in ("revolute", "continuous") and value != 0.0:
        t = np.eye(4)
        t[:3, :3] = _rotation(axis, value)
        return t
    if kind == "prismatic" and value != 0.0:
        t = np.eye(4)
        t[:3, 3] = value * axis
        return t
    return _EYE4


def _unit(v: Any) -> FloatArray:
    a = np.asarray(v, dtype=float).reshape(3)
    out: FloatArray = a / np.linalg.norm(a)
    return out


def _fmt(a: Any) -> str:
    return str(np.round(np.asarray(a, dtype=float), 6).tolist())


def _about_origin(mass: Any, com: Any, inertia: Any) -> tuple[Any, Any]:
    """First moment m c [kg m] and rotational inertia about the frame origin [kg m^2] (parallel axes)."""
    cc = np.einsum("...i,...i->...", com, com)
    shift = cc[..., None, None] * np.eye(3) - com[..., :, None] * com[..., None, :]
    return mass[..., None] * com, inertia + mass[..., None, None] * shift


def cross_check(
    model: pin.Model,
    xml: str,
    kept: Sequence[str],
    locked: Mapping[str, float],
    *,
    where: str = "the URDF",
    parser_output: str = "",
    root: ET.Element | None = None,
) -> dict[str, str]:
    """Refuse ``model`` unless it is the robot an independent reading of ``xml`` by yourdfpy gives.

    ``model`` is the model :func:`mobman.description.loader.load_urdf` returns: Pinocchio's model of
    ``xml`` with a planar root joint, the ``kept`` joints movable and the others locked at ``locked``
    (name -> value; joints with several coordinates at their neutral configuration). Pinocchio merges
    every link welded to a joint (by fixed or locked joints) into that joint's body, so per-link
    inertias are not in the model; what is compared is what the model is made of:

    * the bodies: one per joint of ``model``, ``root_joint`` then the ``kept`` joints, no other. From
      yourdfpy's links and joints, each link is assigned to the body of its nearest kept ancestor
      joint (or the root) with its placement in that body's frame, the product of the joint origins
      (and locked motions) on the way. Each link's inertia is moved into its body frame and summed:
      mass m, first moment m c and rotational inertia about the joint's origin. These are compared
      with Pinocchio's inertia of the body (and the total mass of the robot with the sum of all links);
    * the placement of every kept joint in its parent body (and which body that is);
    * the placement of every link's body frame in its body (so every joint origin on the way is
      checked, fixed and locked ones included);
    * the axis of every kept joint with one degree of freedom, its kind (rotation or translation,
      bounded or continuous) and its position, effort and velocity limits.

    Tolerance: :data:`CROSS_CHECK_RTOL` = 1e-9, relative to the largest entry of what is compared
    (a body's mass, first moment and inertia together; placements with 1 m as the least scale). Both
    readings start from the same decimal strings, so they agree up to the round-off of converting
    roll-pitch-yaw to rotations, composing a few transforms and summing inertias: the paper robot,
    TIAGo, the Panda and the UR5 agree to 1e-15 (measured); 1e-9 leaves a margin of 1e6, while a dropped or
    repaired number (a lost inertia, a mass of 0 for 30, an origin read as 0) differs by many orders
    more. An inertia smaller than 1e-9 of its body's is below what the model's dynamics resolve.

    The two readings share no code: Pinocchio's goes through urdfdom and tinyxml2 (C++), this one
    through Python's ElementTree (``root``, the loader's parse of ``xml``, or a new one when None) and
    yourdfpy's element readers, with the kinematics and inertia sums written here.

    Returns the body of each link (link name -> joint name in ``model``), for :func:`check_inertias`.
    Raises :class:`ModelError` on the first difference, with both values and ``parser_output`` (what
    Pinocchio's URDF parser printed, which usually says why).
    """

    def mismatch(what: str) -> ModelError:
        said = f"; Pinocchio's URDF parser reported: {parser_output}" if parser_output else ""
        return ModelError(
            f"Pinocchio's model of {where} is not the robot in the file: {what} "
            f"(compared with an independent reading by yourdfpy){said}"
        )

    with np.errstate(all="ignore"):  # overflow or NaN in a reading is a mismatch below, not a RuntimeWarning
        return _cross_check(model, xml, kept, locked, root, mismatch)


def _cross_check(
    model: pin.Model,
    xml: str,
    kept: Sequence[str],
    locked: Mapping[str, float],
    root: ET.Element | None,
    mismatch: Any,
) -> dict[str, str]:
    links, file_joints = _independent_reading(xml, root)
    by_parent: dict[str, list[Any]] = defaultdict(list)
    for joint in file_joints:
        by_parent[joint.parent].append(joint)
    child_links = {joint.child for joint in file_joints}
    roots = [n for n in links if n not in child_links]
    if len(roots) != 1:
        raise mismatch(f"yourdfpy finds the root links {roots[:6]}")
    kept_set = set(kept)
    body = {roots[0]: ROOT_JOINT_NAME}
    pose = {roots[0]: _EYE4}
    expected_joints: dict[str, tuple[str, FloatArray, Any]] = {}  # kept joint -> (parent body, placement, joint)
    stack = [roots[0]]
    while stack:
        parent = stack.pop()
        for joint in by_parent.get(parent, ()):
            child = joint.child
            if child in body or child not in links:
                raise mismatch(f"yourdfpy reads joint '{joint.name}' to link '{child}' differently")
            origin = pose[parent] @ (joint.origin if joint.origin is not None else _EYE4)
            if joint.name in kept_set:
                expected_joints[joint.name] = (body[parent], origin, joint)
                body[child], pose[child] = joint.name, _EYE4
            else:
                motion = _EYE4
                if joint.type != "fixed" and joint.name in locked:
                    motion = _motion(joint.type, _unit(joint.axis), float(locked[joint.name]))
                body[child], pose[child] = body[parent], origin @ motion
            stack.append(child)
    if len(body) != len(links):
        raise mismatch(
            f"links {sorted(set(links) - set(body))[:6]} are not connected to the root in yourdfpy's reading"
        )

    names = list(model.names)
    expected_bodies = [ROOT_JOINT_NAME, *kept]
    if sorted(names[1:]) != sorted(expected_bodies) or len(set(expected_bodies)) != len(expected_bodies):
        raise mismatch(f"its joints are {names[1:]}, the file's movable ones are {expected_bodies}")
    missing = sorted(set(kept_set) - set(expected_joints))
    if missing:
        raise mismatch(f"joint(s) {missing} are not joints of the file")
    jid_of = {n: i for i, n in enumerate(names)}

    _compare_bodies(model, links, body, pose, jid_of, mismatch)
    _compare_joints(model, expected_joints, jid_of, mismatch)
    _compare_frames(model, body, pose, jid_of, mismatch)
    return body


def _compare_bodies(
    model: pin.Model,
    links: Mapping[str, Any],
    body: Mapping[str, str],
    pose: Mapping[str, FloatArray],
    jid_of: Any,
    mismatch: Any,
) -> None:
    """Each body's mass, first moment and rotational inertia about its joint, and the total mass."""
    nb = model.njoints
    carried = [n for n, inertial in links.items() if inertial is not None]
    masses = np.array([float(links[n].mass or 0.0) for n in carried])
    if carried:
        frames = np.stack([pose[n] @ (links[n].origin if links[n].origin is not None else _EYE4) for n in carried])
        tensors = np.stack([links[n].inertia if links[n].inertia is not None else np.zeros((3, 3)) for n in carried])
        rot = frames[:, :3, :3]
        first, about = _about_origin(masses, frames[:, :3, 3], rot @ tensors @ rot.transpose(0, 2, 1))
        index = np.array([jid_of[body[n]] for n in carried])
    else:
        first, about, index = np.zeros((0, 3)), np.zeros((0, 3, 3)), np.zeros(0, dtype=int)
    file_m, file_h, file_i = np.zeros(nb), np.zeros((nb, 3)), np.zeros((nb, 3, 3))
    np.add.at(file_m, index, masses)
    np.add.at(file_h, index, first)
    np.add.at(file_i, index, about)
    pin_m = np.array([model.inertias[j].mass for j in range(nb)])
    pin_c = np.array([model.inertias[j].lever for j in range(nb)])
    pin_ic = np.array([model.inertias[j].inertia for j in range(nb)])
    pin_h, pin_i = _about_origin(pin_m, pin_c, pin_ic)
    # one row per body: mass, first moment, inertia about the joint (NaN and inf compare as different)
    file_rows = np.concatenate([file_m[:, None], file_h, file_i.reshape(nb, 9)], axis=1)
    pin_rows = np.concatenate([pin_m[:, None], pin_h, pin_i.reshape(nb, 9)], axis=1)
    for rows, reader in ((pin_rows, "Pinocchio's model"), (file_rows, "the file as yourdfpy reads it")):
        bad = np.flatnonzero(~np.isfinite(rows).all(axis=1))
        if bad.size:
            raise mismatch(
                f"the body of joint '{model.names[int(bad[0])]}' has a non-finite mass or inertia in {reader}"
            )
    total_file, total_pin = float(masses.sum()), float(pin_m.sum())
    if not abs(total_file - total_pin) <= CROSS_CHECK_RTOL * max(total_file, total_pin):
        raise mismatch(f"the total mass is {total_pin:.9g} kg, the file's links weigh {total_file:.9g} kg")
    scale = np.maximum(np.abs(file_rows).max(axis=1), np.abs(pin_rows).max(axis=1))
    wrong = np.flatnonzero(~(np.abs(file_rows - pin_rows).max(axis=1) <= CROSS_CHECK_RTOL * scale))
    if wrong.size:
        j = int(wrong[0])
        members = [n for n in links if body[n] == model.names[j]]
        shown = ", ".join(members[:4]) + (f" and {len(members) - 4} more" if len(members) > 4 else "")
        raise mismatch(
            f"the body of joint '{model.names[j]}' (links {shown}) has mass {pin_m[j]:.9g} kg, first moment "
            f"{_fmt(pin_h[j])} kg m and inertia about the joint {_fmt(pin_i[j])} kg m^2 in Pinocchio, "
            f"but {file_m[j]:.9g} kg, {_fmt(file_h[j])} kg m and {_fmt(file_i[j])} kg m^2 in the file"
        )


def _first_pose_mismatch(have: FloatArray, want: FloatArray) -> int:
    """Index of the first of the stacked homogeneous transforms (k, 4, 4) that differ, else -1.

    They differ by more than CROSS_CHECK_RTOL: rotation entries absolutely, translations relative to max(1 m, |t|).
    """
    if not len(have):
        return -1
    scale = np.maximum(1.0, np.maximum(np.abs(have[:, :3, 3]), np.abs(want[:, :3, 3])).max(axis=1))
    rot = np.abs(have[:, :3, :3] - want[:, :3, :3]).max(axis=(1, 2))
    shift = np.abs(have[:, :3, 3] - want[:, :3, 3]).max(axis=1)
    bad = np.flatnonzero(~((rot <= CROSS_CHECK_RTOL) & (shift <= CROSS_CHECK_RTOL * scale)))
    return int(bad[0]) if bad.size else -1


def _pose_text(t: FloatArray) -> str:
    return f"at {_fmt(t[:3, 3])} m, rotation {_fmt(t[:3, :3])}"


_JOINT_SHAPES = {"revolute": (1, 1), "prismatic": (1, 1), "continuous": (2, 1), "floating": (7, 6), "planar": (4, 3)}


def _compare_joints(
    model: pin.Model, expected: Mapping[str, tuple[str, FloatArray, Any]], jid_of: Any, mismatch: Any
) -> None:
    """Each kept joint's parent body, placement, kind, axis and limits."""
    names = list(expected)
    jids = [jid_of[n] for n in names]
    for name, jid in zip(names, jids):
        if model.names[model.parents[jid]] != expected[name][0]:
            raise mismatch(
                f"joint '{name}' is carried by '{model.names[model.parents[jid]]}', "
                f"in the file by '{expected[name][0]}'"
            )
    have = np.array([model.jointPlacements[j].homogeneous for j in jids]).reshape(-1, 4, 4)
    want = np.array([expected[n][1] for n in names]).reshape(-1, 4, 4)
    k = _first_pose_mismatch(have, want)
    if k >= 0:
        raise mismatch(
            f"joint '{names[k]}' is placed {_pose_text(have[k])} in Pinocchio, {_pose_text(want[k])} in the file"
        )
    data = model.createData()
    for name, jid in zip(names, jids):
        joint = expected[name][2]
        jm = model.joints[jid]
        if _JOINT_SHAPES.get(joint.type) != (jm.nq, jm.nv):
            raise mismatch(f"joint '{name}' is a {jm.shortname()} in Pinocchio, of type {joint.type} in the file")
        if jm.nv != 1:
            continue
        motion = np.asarray(data.joints[jid].S, dtype=float).reshape(6)
        part, other = (motion[:3], motion[3:]) if joint.type == "prismatic" else (motion[3:], motion[:3])
        axis = _unit(joint.axis)
        norm = float(np.linalg.norm(part))
        if not (norm > 0.0 and np.abs(part / norm - axis).max() <= CROSS_CHECK_RTOL and not other.any()):
            raise mismatch(
                f"joint '{name}' moves along {_fmt(motion)} in Pinocchio, about/along {_fmt(axis)} in the file"
            )
        _compare_limits(model, name, joint, jm, mismatch)


def _compare_limits(model: pin.Model, name: str, joint: Any, jm: Any, mismatch: Any) -> None:
    """A kept joint's effort, velocity and (for bounded joints) position limits."""
    limit = joint.limit
    if limit is None:
        return
    pairs = [
        ("effort", model.effortLimit[jm.idx_v], limit.effort),
        ("velocity", model.velocityLimit[jm.idx_v], limit.velocity),
    ]
    if joint.type != "continuous":
        pairs += [
            ("lower", model.lowerPositionLimit[jm.idx_q], limit.lower or 0.0),
            ("upper", model.upperPositionLimit[jm.idx_q], limit.upper or 0.0),
        ]
    for what, have_value, file_value in pairs:
        if file_value is None:
            continue
        if not abs(float(have_value) - float(file_value)) <= CROSS_CHECK_RTOL * max(1.0, abs(float(file_value))):
            raise mismatch(f"joint '{name}' has {what} limit {have_value:g} in Pinocchio, {file_value:g} in the file")


def _compare_frames(
    model: pin.Model, body: Mapping[str, str], pose: Mapping[str, FloatArray], jid_of: Any, mismatch: Any
) -> None:
    """Each link's body frame: on the right joint, at the right placement."""
    found: dict[str, Any] = {}
    body_type = pin.FrameType.BODY
    for frame in model.frames:
        if frame.type == body_type and frame.name in body and frame.name not in found:
            found[frame.name] = frame
    links = list(body)
    for link in links:
        frame = found.get(link)
        if frame is None:
            raise mismatch(f"link '{link}' has no body frame in Pinocchio's model")
        if frame.parentJoint != jid_of[body[link]]:
            raise mismatch(
                f"link '{link}' moves with joint '{model.names[frame.parentJoint]}', in the file with '{body[link]}'"
            )
    have = np.array([found[n].placement.homogeneous for n in links]).reshape(-1, 4, 4)
    want = np.array([pose[n] for n in links]).reshape(-1, 4, 4)
    k = _first_pose_mismatch(have, want)
    if k >= 0:
        raise mismatch(
            f"link '{links[k]}' is {_pose_text(have[k])} on joint '{body[links[k]]}' in Pinocchio, "
            f"{_pose_text(want[k])} in the file"
        )
