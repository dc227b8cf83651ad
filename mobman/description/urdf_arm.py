"""The arm of a URDF: its links and joints as a tree, the rules that choose the arm chain and its tip, the joint checks.

The tree is :class:`_Tree`; the tip link is the default end effector, never a sensor frame (:data:`SENSOR_WORDS`); the
checks are those of the arm joints a caller gives.
"""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET
from collections.abc import Mapping, Sequence

import numpy as np
import pinocchio as pin

from mobman._types import FloatArray
from mobman.description.urdf_source import _MOVABLE
from mobman.errors import ModelError

#: Words that mark a link as a sensor frame (a whole word of its name, split at anything but letters): such a
#: link is never a default end effector, and a chain whose leaf links are all sensor frames (a pan-tilt camera
#: head) is not an arm.
SENSOR_WORDS = frozenset(
    {"camera", "cam", "optical", "sensor", "rgb", "depth", "imu", "laser", "lidar", "scan", "sonar", "xtion", "kinect"}
)

#: Words that mark a joint as a gripper's jaw (a whole word of its name, split at anything but letters and where
#: a lower-case letter meets an upper-case one): a single such joint at the end of a chain, moving a leaf link, is
#: not an arm joint; the chain stops before it, as it stops before the fork of a two-finger hand.
JAW_WORDS = frozenset({"gripper", "finger", "jaw", "claw"})


def _words(name: str) -> set[str]:
    """The words of a link or joint name, lower case: split at anything but letters and at camelCase humps."""
    return {w.lower() for w in re.split(r"[^A-Za-z]+|(?<=[a-z])(?=[A-Z])", name) if w}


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
        """Whether ``link`` is a sensor frame: named as one (:data:`SENSOR_WORDS`), or at zero offset from one.

        An optical frame, at zero offset from its camera link, is that link turned.
        """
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

    def is_jaw(self, joint: str) -> bool:
        """Whether ``joint`` is a single gripper jaw: named as one (:data:`JAW_WORDS`), with no movable joint below."""
        return bool(_words(joint) & JAW_WORDS) and not self.arm_children(joint)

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
        while len(nxt) == 1 and not self.is_jaw(nxt[0]):
            path, nxt = [*path, nxt[0]], self.arm_children(nxt[0])
        if len(nxt) == 1:  # a single jaw: the chain ends before it
            return [path]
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
        """The tip link of a chain that ends at ``joint``.

        Of the leaf links of the rigid body moved by ``joint`` (links with no child joint but a single gripper jaw,
        :meth:`is_jaw`) that are not sensor frames, the farthest from the joint's origin (the first in the file on a
        tie); ``joint``'s child link when there is none.
        """
        first = self.end(joint, "child")
        places = self._places(first, np.zeros(3), np.eye(3))
        ends = [lk for lk in self.body(first) if all(self.is_jaw(j) for j in self.below.get(lk, []))]
        leaves = [lk for lk in ends if not self.is_sensor(lk)]
        return max(leaves, key=lambda lk: round(float(np.linalg.norm(places[lk])), 9), default=first)

    def _places(self, link: str, p: FloatArray, rot: FloatArray) -> dict[str, FloatArray]:
        """Positions [m] of the links of ``link``'s rigid body, in a frame where ``link`` is at ``p``.

        The frame is turned by ``rot``.
        """
        places = {link: p}
        for j in self.below.get(link, []):
            if not self.movable(j):
                xyz, r = self.origin(j)
                places |= self._places(self.end(j, "child"), p + rot @ xyz, rot @ r)
        return places

    def describe(self, chain: Sequence[str]) -> str:
        """The chain ``chain`` (arm joint names) as text: ``tip 'link' via joint, joint, ...``."""
        return f"tip '{self.tip(chain[-1])}' via {', '.join(chain)}"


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
