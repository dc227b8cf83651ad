"""The distance Jacobians J_d = n^T (J_pb - J_pa) and the drifts n^T (a_pb - a_pa) of the measured pairs.

From Pinocchio's joint Jacobians and their rates (the formulas and what the drift leaves out:
:mod:`mobman.core.distances`).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, NamedTuple

import numpy as np

from mobman._types import FloatArray
from mobman.core.distances.results import Clearances


class _Witness(NamedTuple):
    """One measured pair before its Jacobian; vectors in W.

    ``material_a_m`` is the point of A's body whose motion is p_a's: p_a itself, or, for a grown shape (the
    footprint), its core's witness point p_a - radius n, round which p_a slides (:mod:`mobman.core.distances`).
    """

    kind: str
    name_a: str
    name_b: str
    joint_a: int  # the joint carrying A (0: fixed in W)
    joint_b: int  # the joint carrying B
    distance_m: float
    point_a_m: FloatArray  # (3,) [m]
    point_b_m: FloatArray  # (3,) [m]
    normal: FloatArray  # (3,), from A to B
    material_a_m: Sequence[float]  # (3,) [m]


def _along_normal(
    normal: Sequence[float], point_m: Sequence[float], motion: Sequence[float]
) -> tuple[tuple[float, float, float, float, float, float], float]:
    """((n, p x n), n . a_p) for the point ``point_m`` p on a body, along the unit ``normal`` n.

    (n, p x n) is the row that maps the spatial velocity (v0, w) in W at W's origin of the body carrying the point
    ``point_m`` p (3,) in W [m] to n . (the rate of p) [m/s], and n . a_p [m/s^2] with a_p the point's classical
    acceleration a0 + alpha x p + w x (v0 + w x p), for the unit ``normal`` n (3,) and the body's ``motion`` (v0 [m/s],
    w [rad/s], a0 [m/s^2], alpha [rad/s^2]) (12,) in W at W's origin.
    """
    nx, ny, nz = normal
    px, py, pz = point_m
    vx, vy, vz, wx, wy, wz, ax, ay, az, bx, by, bz = motion
    mx, my, mz = py * nz - pz * ny, pz * nx - px * nz, px * ny - py * nx  # p x n
    ux, uy, uz = vx + wy * pz - wz * py, vy + wz * px - wx * pz, vz + wx * py - wy * px  # v0 + w x p
    centripetal = nx * (wy * uz - wz * uy) + ny * (wz * ux - wx * uz) + nz * (wx * uy - wy * ux)
    return (nx, ny, nz, mx, my, mz), nx * ax + ny * ay + nz * az + mx * bx + my * by + mz * bz + centripetal


def _finish(
    jac: FloatArray, jac_rate: FloatArray, v: FloatArray, supports: FloatArray, found: list[_Witness], skipped: int
) -> Clearances:
    """The pairs' Jacobians and drifts, with the pairs as :class:`~mobman.core.distances.results.Clearances`.

    ``jac`` (6, nv) holds every joint's motion subspace in W at W's origin and ``jac_rate`` its rate (Pinocchio's
    ``computeJointJacobiansTimeVariation``: ``data.J`` and ``data.dJ``). The Jacobian of joint j's body is their columns
    of the joints that support j (``supports[j]``, 0 or 1), so n^T J_p = (n^T J_lin + (p x n)^T J_ang) * supports[j],
    and j's spatial velocity (v0, w) and acceleration at zero joint acceleration (a0, alpha) in W at W's origin are
    (jac * supports[j]) v and (jac_rate * supports[j]) v (:func:`_along_normal`).
    """
    m, nv = len(found), len(v)
    if not m:
        empty = np.zeros((0, 3))
        return Clearances((), (), np.zeros(0), empty, empty, empty, np.zeros((0, nv)), np.zeros(0), skipped)
    masks = supports.take([w.joint_a for w in found] + [w.joint_b for w in found], 0)  # sides A, then sides B
    masked_v = masks * v
    motion = np.concatenate((np.dot(masked_v, jac.T), np.dot(masked_v, jac_rate.T)), axis=1).tolist()
    spatial: list[tuple[float, ...]] = [()] * (2 * m)
    drifts = []
    for k, w in enumerate(found):
        n = w.normal.tolist()
        spatial[k], acc_a = _along_normal(n, w.material_a_m, motion[k])
        spatial[m + k], acc_b = _along_normal(n, w.point_b_m.tolist(), motion[m + k])
        drifts.append(acc_b - acc_a)
    rows = np.dot(spatial, jac) * masks  # n^T J_p
    return Clearances(
        tuple(w.kind for w in found),
        tuple((w.name_a, w.name_b) for w in found),
        np.array([w.distance_m for w in found]),
        np.array([w.point_a_m for w in found]),
        np.array([w.point_b_m for w in found]),
        np.array([w.normal for w in found]),
        rows[m:] - rows[:m],
        np.array(drifts),
        skipped,
    )


def _support_masks(model: Any) -> FloatArray:
    """(njoints, nv): 1 in the velocity columns of the joints that support each joint (itself included)."""
    masks = np.zeros((model.njoints, model.nv))
    for j in range(1, model.njoints):
        for k in model.supports[j]:
            if k > 0:
                jk = model.joints[k]
                masks[j, jk.idx_v : jk.idx_v + jk.nv] = 1.0
    return masks
