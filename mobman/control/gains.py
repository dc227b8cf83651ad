"""Gains and the commanded output acceleration of the linearized closed loop (seed eq. 23).

    v_cmd = ydd_des + Kd (yd_des - yd) + Kp (y_des - y)          (eq. 23)

With the exact model and u = Phi^+ (v_cmd - Phidot nu) the closed loop is ydd = v_cmd, so the
tracking error e = y_des - y obeys e'' + Kd e' + Kp e = 0.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from mobman._types import FloatArray
from mobman._validation import finite_array, finite_float
from mobman.errors import InputError


def gain_matrix(name: str, value: ArrayLike, dim: int) -> FloatArray:
    """``value`` as a (dim, dim) SPD matrix; an :class:`InputError` naming ``name`` otherwise.

    ``value``: a positive scalar k (k I), a positive vector (its diagonal) or an SPD matrix.
    """
    arr = np.asarray(value, dtype=float) if not np.isscalar(value) else None
    if arr is None or arr.ndim == 0:
        k = finite_float(name, value, positive=True)
        return k * np.eye(dim)
    if arr.ndim == 1:
        vec = finite_array(name, arr, (dim,))
        if np.any(vec <= 0):
            raise InputError(f"{name} must be positive, got {vec}")
        return np.diag(vec)
    mat = finite_array(name, arr, (dim, dim))
    if not np.allclose(mat, mat.T, atol=1e-12 * max(1.0, np.abs(mat).max())):
        raise InputError(f"{name} must be symmetric, got {mat}")
    if np.linalg.eigvalsh(mat).min() <= 0:
        raise InputError(f"{name} must be positive definite, eigenvalues {np.linalg.eigvalsh(mat)}")
    return mat


@dataclass(frozen=True)
class Gains:
    """Proportional and derivative gains of eq. (23): scalars, per-output vectors or SPD matrices.

    Attributes:
        kp: proportional gain [1/s^2].
        kd: derivative gain [1/s].
    """

    kp: float | tuple[float, ...] = 4.0
    kd: float | tuple[float, ...] = 4.0

    def __post_init__(self) -> None:
        for name in ("kp", "kd"):
            value = getattr(self, name)
            arr = np.asarray(value, dtype=float) if not isinstance(value, (int, float)) else np.asarray(float(value))
            if arr.size == 0 or not np.all(np.isfinite(arr)):
                raise InputError(f"gain {name} must be finite, got {value!r}")
            if arr.ndim <= 1 and np.any(arr <= 0):
                raise InputError(f"gain {name} must be positive, got {value!r}")

    def as_dict(self) -> dict[str, object]:
        """{"kp": ..., "kd": ...} as plain numbers or lists (for JSON metadata)."""
        return {"kp": np.asarray(self.kp).tolist(), "kd": np.asarray(self.kd).tolist()}

    def matrices(self, dim: int) -> tuple[FloatArray, FloatArray]:
        """(Kp, Kd) as (dim, dim) matrices."""
        return gain_matrix("gain kp", self.kp, dim), gain_matrix("gain kd", self.kd, dim)


def error_response(kp: float, kd: float, e0: float, de0: float, t_s: ArrayLike) -> FloatArray:
    """The closed-form solution of eq. (23), e'' + kd e' + kp e = 0, from e(0) = ``e0`` and e'(0) = ``de0``.

    For scalar gains kp [1/s^2], kd [1/s] > 0, at the times ``t_s`` [s]; critically damped (kd^2 = 4 kp, to 1e-12
    relative), overdamped or underdamped as the gains are. Each output row of a run whose law is exact follows it.
    """
    kp, kd = finite_float("kp", kp, positive=True), finite_float("kd", kd, positive=True)
    t = np.asarray(t_s, dtype=float)
    a = -0.5 * kd
    disc = kd * kd - 4.0 * kp
    if abs(disc) <= 1e-12 * kd * kd:  # a double root a: e = (e0 + (de0 - a e0) t) exp(a t)
        return np.asarray((e0 + (de0 - a * e0) * t) * np.exp(a * t))
    if disc > 0.0:  # roots a +- w
        w = 0.5 * np.sqrt(disc)
        return np.asarray(np.exp(a * t) * (e0 * np.cosh(w * t) + (de0 - a * e0) / w * np.sinh(w * t)))
    w = 0.5 * np.sqrt(-disc)
    return np.asarray(np.exp(a * t) * (e0 * np.cos(w * t) + (de0 - a * e0) / w * np.sin(w * t)))


def compact_gain(k: FloatArray) -> FloatArray:
    """A gain matrix as its diagonal (a vector) when it is diagonal, else unchanged.

    That is the form :func:`commanded_acceleration` multiplies fastest.
    """
    diag = np.diag(k).copy()
    return diag if np.array_equal(k, np.diag(diag)) else k


def commanded_acceleration(
    kp: FloatArray,
    kd: FloatArray,
    y_des: FloatArray,
    yd_des: FloatArray,
    ydd_des: FloatArray,
    y: FloatArray,
    yd: FloatArray,
) -> FloatArray:
    """v_cmd = ydd_des + Kd (yd_des - yd) + Kp (y_des - y) (eq. 23).

    Args:
        kp: Kp as an (m, m) matrix or, for a diagonal gain, its diagonal (m,) (see :func:`compact_gain`).
        kd: Kd, in the same forms as ``kp``.
        y_des: desired output position [m], (m,).
        yd_des: desired output velocity [m/s], (m,).
        ydd_des: desired output acceleration [m/s^2], (m,).
        y: output position [m], (m,).
        yd: output velocity [m/s], (m,).
    """
    e, ed = y_des - y, yd_des - yd
    v = ydd_des + (kd * ed if kd.ndim == 1 else kd.dot(ed))
    v += kp * e if kp.ndim == 1 else kp.dot(e)
    return v


def commanded_acceleration_floats(
    kp: Sequence[float],
    kd: Sequence[float],
    y_des: Sequence[float],
    yd_des: Sequence[float],
    ydd_des: Sequence[float],
    y: Sequence[float],
    yd: Sequence[float],
) -> list[float]:
    """:func:`commanded_acceleration` for diagonal gains, in plain floats.

    The fast path of the whole-body law's Python backend (measured 2x faster than the NumPy form for these 2- to
    5-vectors, about 15 % of the whole law; ``tests/test_control.py`` pins the two together). The arguments are those of
    :func:`commanded_acceleration`, as sequences of floats.

    Args:
        kp: Kp's diagonal.
        kd: Kd's diagonal.
        y_des: desired output position [m].
        yd_des: desired output velocity [m/s].
        ydd_des: desired output acceleration [m/s^2].
        y: output position [m].
        yd: output velocity [m/s].
    """
    return [a + g * (vd - v) + k * (p - x) for a, g, vd, v, k, p, x in zip(ydd_des, kd, yd_des, yd, kp, y_des, y)]
