"""Orientation outputs of the end effector: errors on SO(3) whose dynamics are eq. (23) row by row.

The hand frame's rotation R (world axes of the hand), its angular velocity omega (world, R' = [omega]x R) and the
path's target (R_d, omega_d, omega_d') (:class:`mobman.paths.OrientationSample`) give an error e with

    e'  = Phi_o nu - c_o                                     (the rows of eq. 20)
    e'' = Phi_o nu' + Phidot_o nu                            (the rows of eq. 22)

so the law of eq. (22) with e'' = -Kd e' - Kp e (eq. 23, target e = 0) makes each row obey e'' + Kd e' + Kp e = 0.
With omega = J_w v, omega' = J_w v' + alpha_0 (J_w: the hand's angular Jacobian, world axes; alpha_0: its angular
acceleration at v' = 0) and v = S nu:

* **Full rotation** (3 rows): e = log3(R_d^T R) (Pinocchio's ``log3``; no Euler angles). R_e = R_d^T R moves with the
  angular velocity w_e = R^T (omega - omega_d) in its own frame, and with J_l = Jlog3(R_e),

      e'  = J_l w_e,                  w_e' = R^T (omega' - omega_d' + omega x omega_d),
      Phi_o = J_l R^T J_w S,          c_o = J_l R^T omega_d,
      Phidot_o nu = J_l' w_e + J_l R^T (alpha_0 - omega_d' + omega x omega_d).

  J_l = I + [e]/2 + c(theta) [e]^2 with theta = |e| and c = 1/theta^2 - (1 + cos theta) / (2 theta sin theta), so
  J_l' = [e']/2 + c ([e'][e] + [e][e']) + g (e . e') [e]^2 with g = c'(theta) / theta (series below 0.1 rad). The
  error is defined for a rotation error below pi.
* **Tool axis** (2 rows): the hand-frame unit axis a is to point along R_d a; the rotation about it is free. With
  w = R_d^T R a (the hand's axis in the target frame), U = (u_1, u_2) two hand-frame unit axes orthogonal to a, and
  Omega = R_d^T (omega - omega_d):

      e = U^T w,                       w' = Omega x w,      Omega' = R_d^T (omega' - omega_d' - omega_d x omega),
      Phi_o = -U^T [w] R_d^T J_w S,    c_o = -U^T [w] R_d^T omega_d,
      Phidot_o nu = U^T ((R_d^T (alpha_0 - omega_d' - omega_d x omega)) x w + Omega x (Omega x w)).

  e = 0 where the axis is on target, and also where it points exactly the other way (w = -a): a run starts with the
  axis less than 90 deg from its target. The tilt is the angle between R a and R_d a, acos(a . w).

Each row's error obeys eq. (23) exactly as long as nothing binds (tests/test_orientation.py checks it against the closed
form of :func:`mobman.control.gains.error_response`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal, NamedTuple

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from mobman._types import FloatArray
from mobman._validation import finite_array
from mobman.errors import InputError

OrientationKind = Literal["axis", "full"]
#: The orientation tasks, by the number of rows they add to the outputs.
ORIENTATION_ROWS: dict[str, int] = {"axis": 2, "full": 3}
#: Below this rotation error [rad] J_l' takes the series of c and g (their closed forms cancel badly near 0).
_SERIES_BELOW_RAD = 0.1
#: How far R^T R of a rotation may be from I, largest entry [1]: a rotation built in floats is orthonormal to ~1e-15.
ROTATION_TOLERANCE = 1e-6


@dataclass(frozen=True)
class OrientationTask:
    """What of the hand's orientation is an output.

    Attributes:
        kind: ``"axis"`` (a tool axis to keep pointed along its target; 2 rows) or ``"full"`` (the whole rotation;
            3 rows).
        tool_axis: a, the tool axis in the hand frame (normalized; used by ``"axis"``) [1], (3,).
    """

    kind: OrientationKind = "axis"
    tool_axis: tuple[float, float, float] = (0.0, 0.0, 1.0)

    def __post_init__(self) -> None:
        if self.kind not in ORIENTATION_ROWS:
            raise InputError(f"orientation task kind must be one of {tuple(ORIENTATION_ROWS)}, got {self.kind!r}")
        a = finite_array("tool_axis", self.tool_axis, (3,))
        norm = float(np.linalg.norm(a))
        if norm < 1e-9:
            raise InputError(f"tool_axis must be a nonzero vector in the hand frame, got {self.tool_axis}")
        object.__setattr__(self, "tool_axis", tuple(float(x) for x in a / norm))

    @property
    def rows(self) -> int:
        """How many output rows the task adds (2 or 3)."""
        return ORIENTATION_ROWS[self.kind]

    def tangent_axes(self) -> FloatArray:
        """U: two hand-frame unit axes orthogonal to the tool axis and to each other, (3, 2) (:func:`tangent_basis`)."""
        return np.column_stack(tangent_basis(np.array(self.tool_axis)))


def tangent_basis(axis: FloatArray) -> tuple[FloatArray, FloatArray]:
    """(u1, u2): unit vectors orthogonal to the unit ``axis`` and to each other, (u1, u2, axis) right-handed.

    u1 = axis x e_k / |axis x e_k|, e_k the coordinate axis least along ``axis``; u2 = axis x u1.
    """
    helper = np.eye(3)[int(np.argmin(np.abs(axis)))]
    u1 = np.cross(axis, helper)
    u1 /= np.linalg.norm(u1)
    return u1, np.cross(axis, u1)


class OrientationSample(NamedTuple):
    """The end effector's target orientation at one instant, in the world frame.

    A path gives it with its position (:attr:`mobman.paths.PathSample.orientation`).

    Attributes:
        rotation: R_d, the hand frame's target axes in world coordinates, (3, 3), a rotation matrix.
        angular_velocity_rad_s: omega_d with R_d' = [omega_d]x R_d [rad/s], (3,).
        angular_acceleration_rad_s2: omega_d' [rad/s^2], (3,).
    """

    rotation: FloatArray
    angular_velocity_rad_s: FloatArray
    angular_acceleration_rad_s2: FloatArray


class HandMotion(NamedTuple):
    """The hand frame's rotation and angular motion at one state (world axes).

    Attributes:
        rotation: R, (3, 3).
        angular_velocity_rad_s: omega = J_w v [rad/s], (3,).
        angular_phi: J_w S, the angular rows of the decoupling matrix [rad/s per unit of nu], (3, n_nu).
        angular_jacobian: J_w, (3, nv).
        angular_drift_rad_s2: alpha_0, the angular acceleration at nu' = 0 [rad/s^2], (3,).
    """

    rotation: FloatArray
    angular_velocity_rad_s: FloatArray
    angular_phi: FloatArray
    angular_jacobian: FloatArray
    angular_drift_rad_s2: FloatArray


class OrientationRows(NamedTuple):
    """An orientation task's rows at one state and target (module docstring).

    Attributes:
        error: e [rad for "full"; 1 (sines) for "axis"], (k,).
        error_rate: e' [1/s], (k,).
        phi: Phi_o, (k, n_nu).
        jacobian: the rows' Jacobian over v (e' = jacobian v - c_o), (k, nv).
        drift: Phidot_o nu [1/s^2], (k,).
        target_rate: c_o [1/s], (k,).
        angle_rad: the tilt of the tool axis ("axis") or the rotation angle |e| ("full") [rad].
    """

    error: FloatArray
    error_rate: FloatArray
    phi: FloatArray
    jacobian: FloatArray
    drift: FloatArray
    target_rate: FloatArray
    angle_rad: float


def rotation_defects(matrices: ArrayLike) -> tuple[FloatArray, FloatArray]:
    """(largest entry of |R^T R - I|, det R) of each (..., 3, 3) matrix: a rotation has (~0, 1)."""
    r = np.asarray(matrices, dtype=float)
    off = np.abs(np.einsum("...ji,...jk->...ik", r, r) - np.eye(3)).max(axis=(-2, -1))
    return off, np.linalg.det(r)


def is_rotation(matrices: ArrayLike) -> NDArray[np.bool_]:
    """Whether each (..., 3, 3) matrix is finite, orthonormal to :data:`ROTATION_TOLERANCE` and of determinant +1."""
    r = np.asarray(matrices, dtype=float)
    finite = np.all(np.isfinite(r), axis=(-2, -1))
    off, det = rotation_defects(np.where(finite[..., None, None], r, 0.0))
    return np.asarray(finite & (off <= ROTATION_TOLERANCE) & (det > 0.0))


def checked_rotation_matrix(name: str, value: ArrayLike) -> FloatArray:
    """``value`` as a (3, 3) float array that is a rotation (:func:`is_rotation`), or :class:`InputError` naming it."""
    r = np.array(finite_array(name, value, (3, 3)), dtype=float)
    if not is_rotation(r):
        off, det = (float(x) for x in rotation_defects(r))
        raise InputError(
            f"{name} is not a rotation matrix: |R^T R - I| = {off:.3g} (at most {ROTATION_TOLERANCE:g}) and det R = "
            f"{det:.3g} (must be +1)"
        )
    return r


def checked_orientation(o: object, t: float) -> OrientationSample:
    """``o`` as an :class:`OrientationSample` of finite arrays whose rotation is a rotation, or :class:`InputError`.

    The messages name the path's time ``t`` [s].
    """
    if not isinstance(o, OrientationSample):
        raise InputError(f"path orientation at t = {t:.6g} s must be an OrientationSample, got {type(o).__name__}")
    rotation = checked_rotation_matrix(f"path orientation at t = {t:.6g} s: the rotation", o.rotation)
    rates = (
        finite_array(f"path angular velocity at t = {t:.6g} s", o.angular_velocity_rad_s, (3,)),
        finite_array(f"path angular acceleration at t = {t:.6g} s", o.angular_acceleration_rad_s2, (3,)),
    )
    return OrientationSample(rotation, *rates)


def skew(x: FloatArray) -> FloatArray:
    """[x]x, the cross-product matrix of a 3-vector."""
    return np.array([[0.0, -x[2], x[1]], [x[2], 0.0, -x[0]], [-x[1], x[0], 0.0]])


def log_jacobian_rate(e: FloatArray, e_rate: FloatArray) -> FloatArray:
    """J_l' = d/dt Jlog3 along e' for the rotation vector e (module docstring)."""
    theta = float(np.linalg.norm(e))
    if theta < _SERIES_BELOW_RAD:
        t2 = theta * theta
        c = 1.0 / 12.0 + t2 / 720.0 + t2 * t2 / 30240.0
        g = 1.0 / 360.0 + t2 / 7560.0 + t2 * t2 / 201600.0
    else:
        half_cot = 1.0 / math.tan(0.5 * theta)
        c = 1.0 / theta**2 - half_cot / (2.0 * theta)
        g = -2.0 / theta**4 + half_cot / (2.0 * theta**3) + 1.0 / (4.0 * theta**2 * math.sin(0.5 * theta) ** 2)
    se, sr = skew(e), skew(e_rate)
    rate: FloatArray = 0.5 * sr + c * (sr @ se + se @ sr) + (g * float(e.dot(e_rate))) * (se @ se)
    return rate


def orientation_rows(task: OrientationTask, hand: HandMotion, target: OrientationSample) -> OrientationRows:
    """The rows of ``task`` for the hand's motion and the target orientation (module docstring)."""
    r, omega, alpha0 = hand.rotation, hand.angular_velocity_rad_s, hand.angular_drift_rad_s2
    r_d, omega_d, omega_d_rate = target.rotation, target.angular_velocity_rad_s, target.angular_acceleration_rad_s2
    if task.kind == "full":
        e = pin.log3(r_d.T @ r)
        j_l = pin.Jlog3(r_d.T @ r)
        a = j_l @ r.T  # e' = a (omega - omega_d)
        e_rate = a @ (omega - omega_d)
        drift = log_jacobian_rate(e, e_rate) @ (r.T @ (omega - omega_d))
        drift += a @ (alpha0 - omega_d_rate + np.cross(omega, omega_d))
        angle = float(np.linalg.norm(e))
    else:
        axis, u = np.array(task.tool_axis), task.tangent_axes()
        w = r_d.T @ (r @ axis)
        a = -u.T @ skew(w) @ r_d.T  # e' = a (omega - omega_d)
        e = u.T @ w
        big_omega = r_d.T @ (omega - omega_d)
        e_rate = a @ (omega - omega_d)
        big_omega_rate_0 = r_d.T @ (alpha0 - omega_d_rate - np.cross(omega_d, omega))
        drift = u.T @ (np.cross(big_omega_rate_0, w) + np.cross(big_omega, np.cross(big_omega, w)))
        angle = math.acos(min(1.0, max(-1.0, float(axis.dot(w)))))
    return OrientationRows(e, e_rate, a @ hand.angular_phi, a @ hand.angular_jacobian, drift, a @ omega_d, angle)


def hand_angle_errors(task: OrientationTask, rotations: ArrayLike, targets: ArrayLike) -> FloatArray:
    """The task's angle (tilt of the tool axis, or |log3(R_d^T R)|) per sample [rad], from (n, 3, 3) rotations."""
    rs, rds = np.asarray(rotations, dtype=float), np.asarray(targets, dtype=float)
    if task.kind == "full":
        return np.array([float(np.linalg.norm(pin.log3(rd.T @ r))) for r, rd in zip(rs, rds)])
    axis = np.array(task.tool_axis)
    cosines = np.einsum("ni,ni->n", rs @ axis, rds @ axis)
    return np.arccos(np.clip(cosines, -1.0, 1.0))
