"""Controlled outputs y = h(q) and the decoupling matrix Phi = J_h S (seed eq. 19-22).

An output is a point fixed on a frame of the robot: the reference point Pr on
the platform, the end effector, or several stacked. Its planar (x, y) or
spatial (x, y, z) world position is controlled. With v = S nu and S constant
in Pinocchio's coordinates (see :mod:`mobman.core.constraints`):

    y'  = J_h v = (J_h S) nu = Phi nu                          (eq. 20)
    y'' = Phi nudot + Jdot_h S nu = Phi nudot + Phidot nu       (eq. 22)

``Phidot nu`` is the point's classical acceleration at nudot = 0, taken from
Pinocchio's frame accelerations (no finite differences).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np
import pinocchio as pin

from mobman._types import FloatArray
from mobman._validation import finite_array
from mobman.core.model import ROOT_JOINT_NAME, MobileManipulator, frame_index
from mobman.core.orientation import HandMotion, OrientationRows
from mobman.errors import InputError, SingularityError
from mobman.se2 import rotate_xy


@dataclass(frozen=True)
class PointOutput:
    """A point whose world position is an output.

    Attributes:
        name: label used in logs.
        frame: Pinocchio frame the point is fixed to.
        offset_m: the point's position in that frame [m].
        dims: 2 to control (x, y), 3 to control (x, y, z).
    """

    name: str
    frame: str
    offset_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    dims: int = 2

    def __post_init__(self) -> None:
        if self.dims not in (2, 3):
            raise InputError(f"output '{self.name}': dims must be 2 or 3, got {self.dims}")
        off = finite_array(f"output '{self.name}' offset_m", self.offset_m, (3,))
        object.__setattr__(self, "offset_m", tuple(float(x) for x in off))


def reference_point(x_m: float, y_m: float, *, name: str = "reference_point") -> PointOutput:
    """The seed's reference point Pr at (x_m, y_m) in the platform frame (origin P0 for the paper robot) [m]."""
    xy = finite_array("reference point", [x_m, y_m], (2,))
    return PointOutput(name=name, frame=ROOT_JOINT_NAME, offset_m=(float(xy[0]), float(xy[1]), 0.0), dims=2)


def end_effector(robot: MobileManipulator, *, dims: int = 2) -> PointOutput:
    """The end-effector frame's origin as an output."""
    return PointOutput(name="end_effector", frame=robot.end_effector_frame, dims=dims)


class OutputState(NamedTuple):
    """The stacked outputs at one state (a named tuple: built once per control period).

    Attributes:
        y: positions [m], (m,).
        y_dot: velocities [m/s], (m,).
        jacobian: J_h, (m, nv).
        phi: decoupling matrix J_h S, (m, n_nu).
        phi_dot_nu: Phidot nu [m/s^2], (m,).
        hand: the first output's frame rotation and angular motion when the map computes them (``hand_motion``),
            else None.

    With an orientation task (:mod:`mobman.core.orientation`) the law appends the task's rows to y, y_dot,
    jacobian, phi and phi_dot_nu (:func:`with_orientation`).
    """

    y: FloatArray
    y_dot: FloatArray
    jacobian: FloatArray
    phi: FloatArray
    phi_dot_nu: FloatArray
    hand: HandMotion | None = None


class OutputMap:
    """Evaluates stacked point outputs on a robot whose velocities are v = S nu.

    The points are added as operational frames to a private copy of the
    robot's model, so the robot itself is not changed. ``hand_motion``: also the first output's frame rotation and
    angular motion (:class:`mobman.core.orientation.HandMotion`, in :attr:`OutputState.hand`), for orientation tasks.
    """

    def __init__(
        self,
        robot: MobileManipulator,
        outputs: Sequence[PointOutput],
        S: FloatArray,
        *,
        analytic_platform_points: bool = True,
        hand_motion: bool = False,
    ):
        if not outputs:
            raise InputError("at least one output is needed")
        names = [o.name for o in outputs]
        if len(set(names)) != len(names):
            raise InputError(f"output names must be unique, got {names}")
        self.robot = robot
        self.outputs = tuple(outputs)
        self.S = np.asarray(S, dtype=float)
        model = pin.Model(robot.model)
        self._frame_ids = []
        for o in outputs:
            same = o.frame == robot.end_effector_frame  # resolved (and any name clash said) by the robot already
            fid = robot.end_effector_frame_id if same else frame_index(model, o.frame, f"output '{o.name}': frame")
            parent = model.frames[fid]
            placement = parent.placement * pin.SE3(np.eye(3), np.array(o.offset_m))
            fid = model.addFrame(
                pin.Frame(f"mobman_output_{o.name}", parent.parentJoint, placement, pin.FrameType.OP_FRAME)
            )
            self._frame_ids.append(fid)
        self.model = model
        self._data: Any = model.createData()
        self._rows = [slice(None, o.dims) for o in outputs]
        self.dim = int(sum(o.dims for o in outputs))
        # points fixed on the planar root (Pr) in closed form, see evaluate(); others through Pinocchio
        root = model.getJointId(ROOT_JOINT_NAME)
        self._platform_points: list[tuple[slice, float, float, float | None]] = []
        self._pinocchio_points: list[tuple[int, slice, int]] = []
        for fid, o, rows in zip(self._frame_ids, outputs, self.slices().values()):
            frame = model.frames[fid]
            if analytic_platform_points and frame.parentJoint == root:
                px, py, pz = (float(c) for c in frame.placement.translation)
                self._platform_points.append((rows, px, py, pz if o.dims == 3 else None))
            else:
                self._pinocchio_points.append((fid, rows, o.dims))
        self._zeros = np.zeros(model.nv)
        self.hand_motion = bool(hand_motion)
        first_on_arm = bool(self._pinocchio_points) and self._pinocchio_points[0][0] == self._frame_ids[0]
        if self.hand_motion and not first_on_arm:
            raise InputError(f"the hand's motion is the first output's; '{outputs[0].name}' is on the platform")

    def point_placements(self) -> list[tuple[int, FloatArray, int]]:
        """Each output point as (parent joint id, 4x4 placement in that joint's frame, dims)."""
        frames = self.model.frames
        points = zip(self._frame_ids, self.outputs)
        return [(frames[f].parentJoint, frames[f].placement.homogeneous, o.dims) for f, o in points]

    def slices(self) -> dict[str, slice]:
        """Where each output sits in the stacked vector."""
        out, k = {}, 0
        for o in self.outputs:
            out[o.name] = slice(k, k + o.dims)
            k += o.dims
        return out

    def positions(self, q: FloatArray) -> FloatArray:
        """Stacked output positions y = h(q) [m]."""
        pin.framesForwardKinematics(self.model, self._data, q)
        return np.concatenate([self._data.oMf[f].translation[rows] for f, rows in zip(self._frame_ids, self._rows)])

    def evaluate(self, q: FloatArray, v: FloatArray) -> OutputState:
        """y, y', J_h, Phi and Phidot nu at (q, v = S nu).

        A point fixed on the platform (the planar root) at r = (r_x, r_y) in its frame is done in closed
        form: with the heading's R and the root's local velocity (v_x, v_y, omega),

            y = p + R r,   J_h = R [[1, 0, -r_y], [0, 1, r_x]] (root columns),   Phidot nu = omega J y'

        (J = [[0, -1], [1, 0]]; a height row is constant: zero rate and acceleration). Other points
        take Pinocchio's frame Jacobians and classical accelerations.
        """
        m, data = self.model, self._data
        y = np.empty(self.dim)
        acc = np.empty(self.dim)
        jacobian = np.zeros((self.dim, m.nv))
        hand = None
        if self._pinocchio_points:
            pin.forwardKinematics(m, data, q, v, self._zeros)
            pin.computeJointJacobians(m, data)  # reuses the placements just computed: one kinematic pass
            lwa = pin.LOCAL_WORLD_ALIGNED
            for fid, rows, n in self._pinocchio_points:
                y[rows] = pin.updateFramePlacement(m, data, fid).translation[:n]
                frame_jacobian = pin.getFrameJacobian(m, data, fid, lwa)
                jacobian[rows] = frame_jacobian[:n]
                classical = pin.getFrameClassicalAcceleration(m, data, fid, lwa)
                acc[rows] = classical.linear[:n]
                if hand is None and self.hand_motion:  # the first output's frame
                    angular = frame_jacobian[3:]
                    hand = HandMotion(
                        data.oMf[fid].rotation.copy(), angular.dot(v), angular.dot(self.S), angular,
                        classical.angular.copy(),
                    )  # fmt: skip
        if self._platform_points:
            x0, y0, c, s = q[:4].tolist()
            vx, vy, omega = v[:3].tolist()
            for rows, rx, ry, height in self._platform_points:
                k = rows.start
                jx, jy = rotate_xy(c, s, -ry, rx)  # R J r
                ox, oy = rotate_xy(c, s, rx, ry)
                y[k], y[k + 1] = x0 + ox, y0 + oy
                jacobian[k, 0], jacobian[k, 1], jacobian[k, 2] = c, -s, jx
                jacobian[k + 1, 0], jacobian[k + 1, 1], jacobian[k + 1, 2] = s, c, jy
                vwx, vwy = rotate_xy(c, s, vx, vy)
                ydx, ydy = vwx + omega * jx, vwy + omega * jy
                acc[k], acc[k + 1] = -omega * ydy, omega * ydx
                if height is not None:
                    y[k + 2], acc[k + 2] = height, 0.0
        return OutputState(y, jacobian.dot(v), jacobian, jacobian.dot(self.S), acc, hand)


def with_orientation(out: OutputState, rows: OrientationRows) -> OutputState:
    """``out`` with an orientation task's rows appended (y: the error e, y_dot: e', phi_dot_nu: Phidot_o nu)."""
    return OutputState(
        np.concatenate((out.y, rows.error)),
        np.concatenate((out.y_dot, rows.error_rate)),
        np.vstack((out.jacobian, rows.jacobian)),
        np.vstack((out.phi, rows.phi)),
        np.concatenate((out.phi_dot_nu, rows.drift)),
        out.hand,
    )


def check_reference_point_regular(robot: MobileManipulator, point: PointOutput, *, tol_m: float = 1e-6) -> None:
    """Refuse a platform reference point on the wheel axle line, where Phi is singular.

    For a point (x_r, y_r) in the Pc frame, det Phi = -r^2 (d + x_r) / (2 b)
    (seed eq. 21): it vanishes when the point's forward distance from the axle,
    d + x_r, is zero. ``tol_m`` is the smallest accepted distance [m].
    """
    if point.frame != ROOT_JOINT_NAME:
        return
    ahead = point.offset_m[0] - robot.drive.axle_midpoint_m[0]
    if abs(ahead) < tol_m:
        d = robot.platform_com_m[0] - robot.drive.axle_midpoint_m[0]
        r, b = robot.drive.wheel_radius_m, robot.drive.half_track_m
        det = -(r**2) * ahead / (2 * b) + 0.0  # + 0.0 turns -0.0 into 0.0
        raise SingularityError(
            f"reference point '{point.name}' at {point.offset_m[:2]} m (platform frame) lies on the wheel axle line "
            f"(d + x_r = {ahead:.3g} m with d = {d:.4g} m): the decoupling matrix is singular, "
            f"det Phi = -r^2 (d + x_r) / (2 b) = {det:.3g}. Move it ahead of or behind the axle.",
            value=det,
        )
