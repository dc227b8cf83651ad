"""The mobile manipulator as mobman sees it: a Pinocchio model with a planar root.

Configuration spaces used throughout mobman:

* ``q`` (size ``model.nq``): Pinocchio's configuration. The planar root joint
  stores the platform frame's position and heading as (x, y, cos phi, sin phi);
  a continuous joint stores (cos theta, sin theta).
* ``v`` (size ``model.nv``): Pinocchio's velocity. The root's three entries are
  the platform's forward, lateral and yaw rates *in the platform frame*
  ([m/s], [m/s], [rad/s]); then one rate per joint.
* ``coords`` (size ``model.nv``): minimal coordinates aligned index by index
  with ``v``: (x [m], y [m], phi [rad]) of the platform frame in the world,
  then one angle [rad] or position [m] per joint. Angles are not wrapped, so a
  wheel's accumulated rotation and the heading are continuous in time; the
  simulator integrates these.
* ``nu`` (size ``2 + n_arm``): the independent velocities of the constrained
  system, (theta_right_dot, theta_left_dot, arm joint rates) [rad/s] or [m/s].

The platform frame is the URDF root link's frame: x forward, y left, z up,
origin on the ground (for the paper robot: P0, the axle midpoint).
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from mobman import se2
from mobman._types import FloatArray
from mobman._validation import finite_array
from mobman.errors import FrameNameWarning, InputError, ModelError

_REVOLUTE = {"JointModelRX", "JointModelRY", "JointModelRZ", "JointModelRevoluteUnaligned"}
_PRISMATIC = {"JointModelPX", "JointModelPY", "JointModelPZ", "JointModelPrismaticUnaligned"}
_UNBOUNDED = {"JointModelRUBX", "JointModelRUBY", "JointModelRUBZ", "JointModelRevoluteUnboundedUnaligned"}
ROOT_JOINT_NAME = "root_joint"
#: Unit of a revolute or continuous joint's effort (a torque) and of a prismatic joint's (a force).
TORQUE_UNIT, FORCE_UNIT = "N m", "N"


def frame_index(model: Any, name: str, what: str) -> int:
    """The index of the frame ``name`` in the Pinocchio ``model``; ``what`` names it in the messages.

    A URDF may give a link and a joint the same name (a fixed joint named after its child link, as vendors often
    do): Pinocchio then holds two frames of that name, the joint's and the link's (whose placements agree for a
    fixed joint). The link's (BODY) frame is taken, and a :class:`mobman.errors.FrameNameWarning` says so.
    """
    matches = [i for i, f in enumerate(model.frames) if f.name == name]
    if not matches:
        raise ModelError(f"{what} '{name}' is not in the model; frames are {[f.name for f in model.frames][:60]}")
    if len(matches) == 1:
        return matches[0]
    bodies = [i for i in matches if model.frames[i].type == pin.FrameType.BODY]
    chosen = bodies[0] if bodies else matches[0]
    kinds = ", ".join(str(model.frames[i].type).rsplit(".", 1)[-1].lower() for i in matches)
    warnings.warn(
        f"{what} '{name}' names {len(matches)} frames of the model ({kinds}: a link and a joint share the name); "
        f"mobman uses the {'link' if bodies else 'first'}'s frame",
        FrameNameWarning,
        stacklevel=3,
    )
    return chosen


@dataclass(frozen=True)
class DriveGeometry:
    """Geometry of the differential drive, read from the URDF (platform frame).

    Attributes:
        right_joint, left_joint: names of the driving wheel joints (right: y < 0).
        wheel_radius_m: driving wheel radius r [m].
        half_track_m: half the distance between the wheel centres, b [m].
        axle_midpoint_m: (x, y) of P0, the axle midpoint, in the platform frame [m].
        forward_sign: (+1 or -1) per wheel (right, left): the sign of the joint
            rate that rolls the platform forward.
    """

    right_joint: str
    left_joint: str
    wheel_radius_m: float
    half_track_m: float
    axle_midpoint_m: tuple[float, float]
    forward_sign: tuple[float, float] = (1.0, 1.0)

    @property
    def c(self) -> float:
        """c = r / (2 b) [1], the seed's constant."""
        return self.wheel_radius_m / (2.0 * self.half_track_m)


@dataclass
class MobileManipulator:
    """A differential-drive mobile manipulator on Pinocchio.

    Build it with :func:`mobman.load_urdf` or one of the robots in
    :mod:`mobman.description.robots`, not by hand.

    Attributes:
        name: a label for logs and figures.
        model: Pinocchio model, planar root joint ``root_joint`` then the
            driving wheels and the arm joints; every other joint of the URDF is
            locked (see ``locked_joints``).
        drive: the wheel geometry.
        arm_joint_names: the controlled arm joints, in the order used by ``nu``.
        end_effector_frame: name of the end-effector frame in ``model``.
        urdf_xml: the URDF text the model was built from.
        package_dirs: directories searched for ``package://`` mesh paths.
        locked_joints: name -> value of the URDF joints held fixed.
        platform_com_m: (x, y) of the platform body's mass centre Pc in the
            platform frame, wheels and arm excluded [m].
        source: a short description of where the URDF came from.
    """

    name: str
    model: pin.Model
    drive: DriveGeometry
    arm_joint_names: tuple[str, ...]
    end_effector_frame: str
    urdf_xml: str
    package_dirs: tuple[str, ...] = ()
    locked_joints: dict[str, float] = field(default_factory=dict)
    platform_com_m: tuple[float, float] = (0.0, 0.0)
    source: str = ""
    arm_inertia_dropped: bool = False

    def __post_init__(self) -> None:
        self._index_coordinates()
        self._index_joints()

    def _index_coordinates(self) -> None:
        """The map between minimal coordinates (x, y, heading, joint values) and Pinocchio's q."""
        m = self.model
        if m.existJointName(ROOT_JOINT_NAME) is False or m.joints[1].shortname() != "JointModelPlanar":
            raise ModelError("the model's first joint must be the planar root joint 'root_joint'")
        plain_q, plain_v, ub_q, ub_v = [], [], [], []
        for jid in range(2, m.njoints):
            j, kind = m.joints[jid], m.joints[jid].shortname()
            if kind in _REVOLUTE or kind in _PRISMATIC:
                plain_q.append(j.idx_q)
                plain_v.append(j.idx_v)
            elif kind in _UNBOUNDED:
                ub_q.append(j.idx_q)
                ub_v.append(j.idx_v)
            else:
                raise ModelError(
                    f"joint '{m.names[jid]}' has type {kind}; mobman supports revolute, continuous and "
                    "prismatic joints above the planar root"
                )
        self._plain_q = np.array(plain_q, dtype=int)
        self._plain_v = np.array(plain_v, dtype=int)
        self._unbounded_q = np.array(ub_q, dtype=int)
        self._unbounded_v = np.array(ub_v, dtype=int)
        # q = [coords, cos(angles), sin(angles)][q_from] with angles = (heading, unbounded joint angles):
        # one gather instead of one assignment per joint kind
        self._angle_v = np.concatenate([[2], self._unbounded_v]).astype(int)
        n_ang = len(self._angle_v)
        q_from = np.empty(m.nq, dtype=int)
        q_from[0], q_from[1] = 0, 1
        q_from[2], q_from[3] = m.nv, m.nv + n_ang
        q_from[self._plain_q] = self._plain_v
        q_from[self._unbounded_q] = m.nv + 1 + np.arange(n_ang - 1)
        q_from[self._unbounded_q + 1] = m.nv + n_ang + 1 + np.arange(n_ang - 1)
        self._q_from = q_from

    def _index_joints(self) -> None:
        """Where the wheels, the arm joints and the end effector sit in the model."""
        m = self.model
        names = list(m.names)
        self.wheel_v_indices = np.array(
            [m.joints[names.index(self.drive.right_joint)].idx_v, m.joints[names.index(self.drive.left_joint)].idx_v],
            dtype=int,
        )
        missing = [n for n in self.arm_joint_names if n not in names]
        if missing:
            raise ModelError(f"arm joints {missing} are not in the model; its joints are {names[2:]}")
        self.arm_v_indices = np.array([m.joints[names.index(n)].idx_v for n in self.arm_joint_names], dtype=int)
        self.nu_v_indices = np.concatenate([self.wheel_v_indices, self.arm_v_indices])
        self.end_effector_frame_id = frame_index(m, self.end_effector_frame, "end-effector frame")
        self.platform_frame_id = frame_index(m, ROOT_JOINT_NAME, "platform frame")

    # ------------------------------------------------------------------ sizes
    @property
    def nv(self) -> int:
        """Number of Pinocchio velocity entries (= size of ``coords``)."""
        return int(self.model.nv)

    @property
    def nq(self) -> int:
        """Number of Pinocchio configuration entries."""
        return int(self.model.nq)

    @property
    def n_arm(self) -> int:
        """Number of controlled arm joints."""
        return len(self.arm_joint_names)

    @property
    def n_nu(self) -> int:
        """Number of independent velocities: two wheels plus the arm joints."""
        return 2 + self.n_arm

    # ------------------------------------------------------- configurations
    def configuration(self, coords: Sequence[float] | FloatArray) -> FloatArray:
        """Pinocchio configuration ``q`` for minimal coordinates ``coords``."""
        z = np.asarray(coords, dtype=float)
        if z.shape != (self.nv,):
            raise InputError(f"coords must have shape ({self.nv},), got {z.shape}")
        return self.configuration_unchecked(z)

    def configuration_unchecked(self, z: FloatArray) -> FloatArray:
        """:meth:`configuration` without the shape check, for inner loops.

        Rows of a 2-D ``z`` are converted one by one (shape (N, nv) -> (N, nq)).
        """
        if z.ndim == 1:  # the inner-loop case, without the slower ellipsis indexing
            ang = z.take(self._angle_v)
            q: FloatArray = np.concatenate((z, np.cos(ang), np.sin(ang)))[self._q_from]
            return q
        ang = z[..., self._angle_v]
        q = np.concatenate([z, np.cos(ang), np.sin(ang)], axis=-1)[..., self._q_from]
        return q

    def coordinates(self, q: Sequence[float] | FloatArray) -> FloatArray:
        """Minimal coordinates for a Pinocchio configuration (angles in (-pi, pi])."""
        qa = finite_array("q", q, (self.nq,))
        z = np.empty(self.nv)
        z[0], z[1] = qa[0], qa[1]
        z[2] = np.arctan2(qa[3], qa[2])
        z[self._plain_v] = qa[self._plain_q]
        z[self._unbounded_v] = np.arctan2(qa[self._unbounded_q + 1], qa[self._unbounded_q])
        return z

    def coordinate_rates(self, coords: FloatArray, v: FloatArray) -> FloatArray:
        """d(coords)/dt for velocity ``v``: the root's local velocity turned into the world frame."""
        zd = np.array(v, dtype=float, copy=True)
        zd[:2] = se2.rotate(coords[2], v[:2])
        return zd

    def neutral_coordinates(
        self,
        *,
        x: float = 0.0,
        y: float = 0.0,
        heading: float = 0.0,
        arm: ArrayLike | None = None,
    ) -> FloatArray:
        """Minimal coordinates with the platform at (x, y, heading) and the arm at ``arm`` (default 0)."""
        z = np.zeros(self.nv)
        z[:3] = finite_array("platform pose", [x, y, heading], (3,))
        if arm is not None:
            z[self.arm_v_indices] = finite_array("arm", arm, (self.n_arm,))
        return z

    def create_data(self) -> Any:
        """A fresh ``pinocchio.Data`` for this model."""
        return self.model.createData()

    def arm_subtree_joint_ids(self) -> list[int]:
        """Ids of the arm joints and every joint they carry."""
        m = self.model
        roots = {m.getJointId(n) for n in self.arm_joint_names}
        out = []
        for jid in range(1, m.njoints):
            k = jid
            while k > 0 and k not in roots:
                k = m.parents[k]
            if k in roots:
                out.append(jid)
        return out

    def platform_only(self) -> MobileManipulator:
        """The platform alone: the arm's inertia dropped and its joints locked.

        This is the seed's model of the platform (its eq. 13 ignores the arm):
        the arm links carry no mass, so only chassis and wheels remain. The
        arm's frames stay in the model, so kinematics still work.
        """
        m = pin.Model(self.model)
        for jid in self.arm_subtree_joint_ids():
            m.inertias[jid] = pin.Inertia.Zero()
        lock = [m.getJointId(n) for n in self.arm_joint_names]
        q_ref = pin.neutral(m)
        reduced = pin.buildReducedModel(m, lock, q_ref) if lock else m
        return MobileManipulator(
            name=f"{self.name} (platform only)",
            model=reduced,
            drive=self.drive,
            arm_joint_names=(),
            end_effector_frame=self.end_effector_frame,
            urdf_xml=self.urdf_xml,
            package_dirs=self.package_dirs,
            locked_joints={**self.locked_joints, **{n: 0.0 for n in self.arm_joint_names}},
            platform_com_m=self.platform_com_m,
            source=self.source,
            arm_inertia_dropped=True,
        )

    def arm_is_planar(self) -> bool:
        """True when every arm joint is revolute about the vertical (the arm moves in a horizontal plane)."""
        m = self.model
        data = m.createData()
        pin.forwardKinematics(m, data, pin.neutral(m))
        for name in self.arm_joint_names:
            jid = m.getJointId(name)
            kind = m.joints[jid].shortname()
            axis = {"JointModelRX": 0, "JointModelRY": 1, "JointModelRZ": 2}.get(kind)
            if axis is None or abs(data.oMi[jid].rotation[2, axis]) < 1.0 - 1e-9:
                return False
        return bool(self.arm_joint_names)

    def velocity_index_map(self, other: MobileManipulator) -> NDArray[np.intp]:
        """For each velocity index of ``other``, the index of the same coordinate here.

        ``other``: a reduction of this robot, e.g. :meth:`platform_only`.
        """
        idx = np.zeros(other.nv, dtype=np.intp)
        for jid in range(1, other.model.njoints):
            jo = other.model.joints[jid]
            name = other.model.names[jid]
            if not self.model.existJointName(name):
                raise ModelError(f"joint '{name}' of {other.name} is not in {self.name}")
            js = self.model.joints[self.model.getJointId(name)]
            idx[jo.idx_v : jo.idx_v + jo.nv] = np.arange(js.idx_v, js.idx_v + js.nv)
        return idx

    @property
    def nu_joint_names(self) -> tuple[str, ...]:
        """The joints of ``nu``, in its order: the right wheel, the left wheel, then the arm joints."""
        return (self.drive.right_joint, self.drive.left_joint, *self.arm_joint_names)

    def actuated_units(self) -> tuple[str, ...]:
        """The unit of each actuated joint's effort, in the order of ``nu`` (right wheel, left wheel, arm joints).

        :data:`TORQUE_UNIT` ("N m") for a revolute or continuous joint, :data:`FORCE_UNIT` ("N") for a prismatic one,
        from the joint types of ``model``.
        """
        m = self.model
        kinds = [m.joints[m.getJointId(n)].shortname() for n in self.nu_joint_names]
        return tuple(FORCE_UNIT if kind in _PRISMATIC else TORQUE_UNIT for kind in kinds)

    def summary(self) -> str:
        """A few lines describing the model (used by ``mobman inspect``)."""
        d = self.drive
        lines = [
            f"robot: {self.name}" + (f"  ({self.source})" if self.source else ""),
            f"driving wheels: right={d.right_joint}  left={d.left_joint}",
            f"wheel radius r = {d.wheel_radius_m:.6g} m, half-track b = {d.half_track_m:.6g} m, "
            f"axle midpoint P0 = ({d.axle_midpoint_m[0]:.6g}, {d.axle_midpoint_m[1]:.6g}) m in the platform frame",
            f"platform mass centre Pc = ({self.platform_com_m[0]:.6g}, {self.platform_com_m[1]:.6g}) m "
            "in the platform frame",
            f"arm joints ({self.n_arm}): {', '.join(self.arm_joint_names) or '-'}",
            f"end effector frame: {self.end_effector_frame}",
            f"Pinocchio model: nq = {self.nq}, nv = {self.nv}; independent velocities nu: {self.n_nu}",
        ]
        if self.locked_joints:
            lines.append(f"locked joints ({len(self.locked_joints)}): {', '.join(sorted(self.locked_joints))}")
        return "\n".join(lines)
