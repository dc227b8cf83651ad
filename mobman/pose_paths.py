"""Pose paths: a position path and a target orientation for the end effector, answered one instant at a time.

An orientation source answers ``orientation_at(t, position)`` with an :class:`mobman.paths.OrientationSample`: the
hand's target axes R_d in world coordinates (a rotation matrix), its angular velocity omega_d [rad/s] and angular
acceleration omega_d' [rad/s^2], in world coordinates, with

    R_d' = [omega_d]x R_d.

The position sample of the same instant is given, so a source may depend on where the hand should be. The sources:

* :class:`FixedOrientation` and :class:`LevelAxis`: a constant R_d, omega_d = omega_d' = 0. :func:`level_rotation`
  turns a hand axis a to world up by the smallest rotation from ``near``: R_d = Rot(near a -> up) near.
* :class:`AxisTowardsPoint`: the hand's axis a points from the target position p(t) at a fixed point c. A look-at
  frame F = [f1 f2 f3] has f1 = d = (c - p) / |c - p|, f2 = (up x d) / |up x d|, f3 = f1 x f2, and
  R_d = F G^T with G a fixed hand triad whose first column is a, so R_d a = d. Each column is a normalized vector
  n = u / s, s = |u|, differentiated exactly::

      s' = n.u',   n' = (u' - n s') / s,   s'' = n'.u' + n.u'',   n'' = (u'' - 2 n' s' - n s'') / s

  (u1 = c - p, u1' = -p', u1'' = -p''; u2 = up x f1, u2' = up x f1', u2'' = up x f1''), and since F' = [omega]x F,
  omega_d = 1/2 sum_i f_i x f_i' and omega_d' = 1/2 sum_i f_i x f_i''.
* :class:`SlerpOrientation`: keyframes R_k at times t_k joined by the geodesic of SO(3),
  R(t) = R_k exp([s r_k]x), r_k = log(R_k^T R_{k+1}), with the quintic time scaling
  s(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5, tau = (t - t_k) / (t_{k+1} - t_k). Its body rate is r_k s', and
  R_k exp(s r_k) r_k = R_k r_k, so omega_d = (R_k r_k) s' and omega_d' = (R_k r_k) s'': both vanish at every keyframe
  (s' = s'' = 0 at tau = 0 and 1), so they are continuous across keyframes.

:class:`PosePath` joins a position path and an orientation source into one path source whose samples carry the
orientation (``PathSample.orientation``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from mobman._types import FloatArray
from mobman._validation import finite_array
from mobman.core.orientation import checked_rotation_matrix, rotation_defects, tangent_basis
from mobman.errors import InputError
from mobman.paths import OrientationSample, PathSample, PathSource, checked_vector, known_in_advance

#: World up, the default ``up`` of :class:`AxisTowardsPoint` and the axis :func:`level_rotation` turns to.
WORLD_UP = (0.0, 0.0, 1.0)
#: A rotation this close to orthonormal (|R^T R - I|, max entry) is kept as given, else projected onto SO(3).
EXACT_ROTATION_TOLERANCE = 1e-12
#: An axis shorter than this [1] counts as zero.
MIN_AXIS_NORM = 1e-12
#: :class:`AxisTowardsPoint` refuses a target position closer than this to its point [m].
MIN_POINT_DISTANCE_M = 1e-6
#: :class:`AxisTowardsPoint` refuses a direction whose |up x d| (the sine of its angle to up) is below this [1].
MIN_SINE_TO_UP = 1e-6
#: The largest angle between consecutive SLERP keyframes [rad]: at pi the shortest rotation between them is ambiguous.
MAX_KEYFRAME_ANGLE_RAD = math.pi - 1e-6


@runtime_checkable
class OrientationSource(Protocol):
    """Anything with ``orientation_at(t, position) -> OrientationSample``."""

    def orientation_at(self, t: float, position: PathSample) -> OrientationSample:
        """The hand's target orientation at time ``t`` [s], given the target position's sample at ``t``."""
        ...


def checked_rotation(name: str, value: ArrayLike) -> FloatArray:
    """``value`` as a read-only (3, 3) rotation matrix, or :class:`InputError` naming ``name``.

    It must be a rotation to :data:`mobman.core.orientation.ROTATION_TOLERANCE`
    (:func:`mobman.core.orientation.checked_rotation_matrix`); beyond :data:`EXACT_ROTATION_TOLERANCE` off, it is
    projected onto the nearest rotation (R = U V^T of its SVD).
    """
    r = checked_rotation_matrix(name, value)
    if float(rotation_defects(r)[0]) > EXACT_ROTATION_TOLERANCE:
        u, _, vt = np.linalg.svd(r)
        r = u @ vt
    r.setflags(write=False)
    return r


def _unit(name: str, value: ArrayLike) -> FloatArray:
    """``value`` (3,) normalized, read-only; :class:`InputError` naming ``name`` when it is (nearly) zero."""
    v = finite_array(name, value, (3,))
    norm = float(np.linalg.norm(v))
    if norm < MIN_AXIS_NORM:
        raise InputError(f"{name} must not be zero, got {v.tolist()} (norm {norm:.3g})")
    u = v / norm
    u.setflags(write=False)
    return u


def _still(rotation: FloatArray) -> OrientationSample:
    return OrientationSample(np.array(rotation), np.zeros(3), np.zeros(3))


@dataclass(frozen=True, eq=False, init=False)
class FixedOrientation:
    """A constant target orientation: R_d = ``rotation``, omega_d = omega_d' = 0.

    Attributes:
        rotation: R_d, the hand's target axes in world coordinates, (3, 3), a rotation (checked,
            :func:`checked_rotation`).
    """

    rotation: FloatArray

    def __init__(self, rotation: ArrayLike):
        object.__setattr__(self, "rotation", checked_rotation("fixed orientation rotation", rotation))

    def orientation_at(self, t: float, position: PathSample) -> OrientationSample:
        """R_d and zero rates [rad/s, rad/s^2], whatever ``t`` [s] and the position."""
        return _still(self.rotation)


def level_rotation(tool_axis_hand: ArrayLike, near: ArrayLike | None = None) -> FloatArray:
    """The rotation R_d closest to ``near`` with R_d a = world up, a the unit hand axis ``tool_axis_hand``.

    R_d = Rot(b -> up) near, b = near a, Rot the rotation by the angle between b and up about b x up; when b points
    straight down, the rotation by pi about the world X axis. ``near``: a rotation (default the identity).
    """
    a = _unit("level tool_axis_hand", tool_axis_hand)
    base = np.eye(3) if near is None else checked_rotation("level near", near)
    b = base @ a
    horizontal = math.hypot(float(b[0]), float(b[1]))  # |b x up|; b x up = (b_y, -b_x, 0) exactly
    angle = math.atan2(horizontal, float(b[2]))
    if horizontal > 0.0:
        axis = np.array([b[1], -b[0], 0.0]) / horizontal
    else:
        axis = np.array([1.0, 0.0, 0.0])  # b = +-up: no turn, or half a turn about a horizontal axis
    r = np.asarray(pin.exp3(angle * axis) @ base, dtype=float)
    r.setflags(write=False)
    return r


@dataclass(frozen=True, eq=False, init=False)
class LevelAxis:
    """A constant target orientation turning the hand axis ``tool_axis_hand`` to world up (:func:`level_rotation`).

    Attributes:
        tool_axis_hand: a, the hand-frame axis to point up (3,) (normalized here; not zero).
        near: the rotation the target is the smallest turn from (default the identity).
        rotation: R_d, computed.
    """

    tool_axis_hand: FloatArray
    near: FloatArray | None
    rotation: FloatArray = field(repr=False)

    def __init__(self, tool_axis_hand: ArrayLike, near: ArrayLike | None = None):
        axis = _unit("level tool_axis_hand", tool_axis_hand)
        base = None if near is None else checked_rotation("level near", near)
        object.__setattr__(self, "tool_axis_hand", axis)
        object.__setattr__(self, "near", base)
        object.__setattr__(self, "rotation", level_rotation(axis, base))

    def orientation_at(self, t: float, position: PathSample) -> OrientationSample:
        """R_d and zero rates [rad/s, rad/s^2], whatever ``t`` [s] and the position."""
        return _still(self.rotation)


def _cross(a: FloatArray, b: FloatArray) -> FloatArray:
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


def _normalized(u: FloatArray, du: FloatArray, ddu: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    """n = u / |u| and its first two time derivatives, from those of u (module docstring)."""
    s = math.sqrt(float(u @ u))
    n = u / s
    ds = float(n @ du)
    dn = (du - n * ds) / s
    dds = float(dn @ du + n @ ddu)
    return n, dn, (ddu - 2.0 * dn * ds - n * dds) / s


def _hand_triad(a: FloatArray) -> FloatArray:
    """G, a fixed rotation whose first column is ``a``: (a, -u1, -u2) of :func:`mobman.core.orientation.tangent_basis`.

    g2 = -u1 = e_k x a normalized, e_k the hand axis least along a, and g3 = a x g2.
    """
    u1, u2 = tangent_basis(a)
    g = np.column_stack([a, -u1, -u2])
    g.setflags(write=False)
    return g


@dataclass(frozen=True, eq=False, init=False)
class AxisTowardsPoint:
    """The hand's axis ``tool_axis_hand`` points from the target position at ``point_m`` (module docstring).

    The look-at frame keeps its second axis along up x d (horizontal for the default up), and the hand's axis
    g2 = e_k x a / |e_k x a| along it, e_k the hand-frame unit axis least along a (the first of them on a tie). Needs
    a 3-D position path.

    Attributes:
        point_m: c, the point to look at, world frame (3,) [m].
        tool_axis_hand: a, the hand-frame axis to point at it (3,) (normalized here; not zero).
        up: the world direction fixing the roll about d (3,) (normalized here; default world up).
    """

    point_m: FloatArray
    tool_axis_hand: FloatArray
    up: FloatArray
    _hand: FloatArray = field(repr=False)

    def __init__(self, point_m: ArrayLike, tool_axis_hand: ArrayLike, up: ArrayLike = WORLD_UP):
        point = np.array(finite_array("look-at point_m", point_m, (3,)))
        point.setflags(write=False)
        axis = _unit("look-at tool_axis_hand", tool_axis_hand)
        object.__setattr__(self, "point_m", point)
        object.__setattr__(self, "tool_axis_hand", axis)
        object.__setattr__(self, "up", _unit("look-at up", up))
        object.__setattr__(self, "_hand", _hand_triad(axis))

    def orientation_at(self, t: float, position: PathSample) -> OrientationSample:
        """R_d with R_d a = d, the unit direction from the target position at ``t`` [s] to the point; exact rates.

        Raises:
            InputError: the position sample is not 3-D, the target is within :data:`MIN_POINT_DISTANCE_M` of the
                point, or the direction to the point is parallel to ``up`` (within :data:`MIN_SINE_TO_UP`).
        """
        n = np.size(position.position)
        if n != 3:
            raise InputError(
                f"look-at orientation at t = {t:.6g} s needs a 3-D position path (x, y, z), got a {n}-D position sample"
            )
        p = checked_vector("position", position.position, 3, t)
        v = checked_vector("velocity", position.velocity, 3, t)
        acc = checked_vector("acceleration", position.acceleration, 3, t)
        u = self.point_m - p
        distance = float(np.linalg.norm(u))
        if distance < MIN_POINT_DISTANCE_M:
            raise InputError(
                f"look-at orientation at t = {t:.6g} s: the target position {p.tolist()} is within "
                f"{MIN_POINT_DISTANCE_M:g} m of the point {self.point_m.tolist()} (distance {distance:.3g} m): "
                "the direction to it is undefined"
            )
        f1, df1, ddf1 = _normalized(u, -v, -acc)
        up = self.up
        u2 = _cross(up, f1)
        sine = float(np.linalg.norm(u2))
        if sine < MIN_SINE_TO_UP:
            raise InputError(
                f"look-at orientation at t = {t:.6g} s: the direction to the point {f1.tolist()} is parallel to up "
                f"{up.tolist()} (|up x d| = {sine:.3g} < {MIN_SINE_TO_UP:g}): the roll about it is undefined"
            )
        f2, df2, ddf2 = _normalized(u2, _cross(up, df1), _cross(up, ddf1))
        f3 = _cross(f1, f2)
        df3 = _cross(df1, f2) + _cross(f1, df2)
        ddf3 = _cross(ddf1, f2) + 2.0 * _cross(df1, df2) + _cross(f1, ddf2)
        omega = 0.5 * (_cross(f1, df1) + _cross(f2, df2) + _cross(f3, df3))
        omega_dot = 0.5 * (_cross(f1, ddf1) + _cross(f2, ddf2) + _cross(f3, ddf3))
        frame = np.column_stack([f1, f2, f3])
        return OrientationSample(frame @ self._hand.T, omega, omega_dot)


def quintic_scaling(tau: float) -> tuple[float, float, float]:
    """s(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5 and its first two derivatives in tau, for tau in [0, 1]."""
    t2 = tau * tau
    return (
        t2 * tau * (10.0 - 15.0 * tau + 6.0 * t2),
        30.0 * t2 * (1.0 - 2.0 * tau + t2),
        60.0 * tau * (1.0 - 3.0 * tau + 2.0 * t2),
    )


class SlerpOrientation:
    """Keyframe rotations joined by SLERP on SO(3) with a quintic time scaling (module docstring).

    Before the first time the first keyframe is held, after the last the last; omega_d and omega_d' are exact and
    vanish at every keyframe.

    Args:
        times_s: the keyframes' times (K,) [s], K >= 1, finite and strictly increasing.
        rotations: the keyframes (K, 3, 3), each a rotation (:func:`checked_rotation`); consecutive ones less than
            180 degrees apart (:data:`MAX_KEYFRAME_ANGLE_RAD`).
    """

    def __init__(self, times_s: ArrayLike, rotations: ArrayLike):
        t = np.array(finite_array("slerp times_s", times_s, (None,)))
        if t.size < 1:
            raise InputError("slerp times_s needs at least one keyframe time, got none")
        bad = np.flatnonzero(np.diff(t) <= 0.0)
        if bad.size:
            k = int(bad[0])
            raise InputError(
                f"slerp times_s must be strictly increasing: times_s[{k + 1}] = {t[k + 1]:.6g} s does not follow "
                f"times_s[{k}] = {t[k]:.6g} s"
            )
        r = finite_array("slerp rotations", rotations, (None, 3, 3))
        if len(r) != t.size:
            raise InputError(f"slerp needs one rotation per time: {t.size} times_s, {len(r)} rotations")
        keys = [checked_rotation(f"slerp rotations[{k}]", rk) for k, rk in enumerate(r)]
        steps = []
        for k in range(len(keys) - 1):
            step = np.asarray(pin.log3(keys[k].T @ keys[k + 1]), dtype=float)
            angle = float(np.linalg.norm(step))
            if angle > MAX_KEYFRAME_ANGLE_RAD:
                raise InputError(
                    f"slerp keyframes {k} and {k + 1} (t = {t[k]:.6g} s and {t[k + 1]:.6g} s) are 180 degrees apart "
                    f"({math.degrees(angle):.6g} degrees): the shortest rotation between them is ambiguous; put a "
                    "keyframe between them"
                )
            steps.append(step)
        t.setflags(write=False)
        self.times_s = t
        self.rotations: tuple[FloatArray, ...] = tuple(keys)
        self._steps = steps  # r_k, the body-frame rotation vector of segment k [rad]
        self._world_steps = [key @ step for key, step in zip(keys, steps)]  # R_k r_k [rad]

    def orientation_at(self, t: float, position: PathSample) -> OrientationSample:
        """R_d, omega_d [rad/s] and omega_d' [rad/s^2] at ``t`` [s]; the position is not used."""
        times = self.times_s
        if not t < float(times[-1]):
            return _still(self.rotations[-1])
        if t < float(times[0]):
            return _still(self.rotations[0])
        k = int(np.searchsorted(times, t, side="right")) - 1
        duration = float(times[k + 1] - times[k])
        s, ds, dds = quintic_scaling((t - float(times[k])) / duration)
        axis = self._world_steps[k]
        rotation = self.rotations[k] @ pin.exp3(s * self._steps[k])
        return OrientationSample(rotation, axis * (ds / duration), axis * (dds / duration**2))


class PosePath:
    """A path source whose samples are ``position``'s, carrying ``orientation``'s target orientation.

    ``sample(t)`` is ``position.sample(t)`` with ``orientation=orientation.orientation_at(t, that sample)``. For code
    that inspects the path it stands for its position path: :attr:`known_in_advance` and :attr:`dims` are the
    position path's.

    Args:
        position: the target position's path source.
        orientation: the target orientation's source.
    """

    def __init__(self, position: PathSource, orientation: OrientationSource):
        if not isinstance(position, PathSource):
            raise InputError(f"pose path position must be a path source (sample(t)), got {type(position).__name__}")
        if not isinstance(orientation, OrientationSource):
            raise InputError(
                "pose path orientation must be an orientation source (orientation_at(t, position)), got "
                f"{type(orientation).__name__}"
            )
        self.position = position
        self.orientation = orientation

    @property
    def known_in_advance(self) -> bool:
        """Whether the position path is fixed in advance, so a run may check it first (mobman.sim.feasibility)."""
        return known_in_advance(self.position)

    @property
    def dims(self) -> int:
        """The position path's ``dims`` (AttributeError when it has none, as for the path itself)."""
        dims = getattr(self.position, "dims", None)
        if dims is None:
            raise AttributeError(f"the pose path's position path ({type(self.position).__name__}) has no dims")
        return int(dims)

    def sample(self, t: float) -> PathSample:
        """The position path's sample at ``t`` [s] [m, m/s, m/s^2] with the target orientation at ``t``."""
        s = self.position.sample(t)
        return s._replace(orientation=self.orientation.orientation_at(t, s))
