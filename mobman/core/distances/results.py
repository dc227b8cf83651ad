"""What an evaluation returns: one pair (:class:`PairClearance`) and every measured pair (:class:`Clearances`).

One pair's distance, witness points, normal, Jacobian and drift, and every measured pair at one state as stacked arrays.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple

import numpy as np

from mobman._types import FloatArray


class PairClearance(NamedTuple):
    """The distance of one pair (A, B) at one state; vectors in W.

    Attributes:
        kind: ``"footprint"``, ``"obstacle"``, ``"vertex"`` or ``"self"``.
        name_a, name_b: the robot's part (or ``"footprint"``), and the obstacle (``"obstacle <i>"``) or part.
        distance_m: signed distance d [m], negative when they overlap.
        point_a_m, point_b_m: witness points p_a on A and p_b on B (3,) [m].
        normal: unit normal n from A to B (3,), d = n . (p_b - p_a).
        jacobian: J_d = n^T (J_pb - J_pa) (nv,) [m per unit of v]: d' = J_d v.
        drift_m_s2: n^T (a_pb - a_pa) at zero joint acceleration [m/s^2]: d'' ~ J_d S u + drift.
    """

    kind: str
    name_a: str
    name_b: str
    distance_m: float
    point_a_m: FloatArray
    point_b_m: FloatArray
    normal: FloatArray
    jacobian: FloatArray
    drift_m_s2: float


class Clearances(NamedTuple):
    """Every pair within the influence distance at one state, as arrays over its m pairs; vectors in W.

    Footprint pairs first, then obstacle pairs, each followed by its vertex pairs, then self pairs. Row k of each array
    is pair k (:class:`PairClearance`).

    Attributes:
        kinds: each pair's kind, ``"footprint"``, ``"obstacle"``, ``"vertex"`` or ``"self"``.
        names: each pair's (name_a, name_b).
        distances_m: d (m,) [m].
        points_a_m, points_b_m: the witness points p_a and p_b (m, 3) [m].
        normals: the unit normals n from A to B (m, 3).
        jacobians: J_d of every pair stacked (m, nv).
        drifts_m_s2: the drift of every pair (m,) [m/s^2].
        skipped: how many pairs were not computed because their bounding spheres were beyond the influence.
    """

    kinds: tuple[str, ...]
    names: tuple[tuple[str, str], ...]
    distances_m: FloatArray
    points_a_m: FloatArray
    points_b_m: FloatArray
    normals: FloatArray
    jacobians: FloatArray
    drifts_m_s2: FloatArray
    skipped: int

    @property
    def pairs(self) -> tuple[PairClearance, ...]:
        """The pairs one by one."""
        rows = zip(self.kinds, self.names, self.distances_m.tolist(), self.drifts_m_s2.tolist())
        return tuple(
            PairClearance(kind, a, b, d, self.points_a_m[k], self.points_b_m[k], self.normals[k], self.jacobians[k], c)
            for k, (kind, (a, b), d, c) in enumerate(rows)
        )

    @classmethod
    def from_pairs(cls, pairs: Sequence[PairClearance], skipped: int, nv: int) -> Clearances:
        """The clearances of ``pairs`` (Jacobians of ``nv`` entries)."""
        m = len(pairs)
        return cls(
            tuple(p.kind for p in pairs),
            tuple((p.name_a, p.name_b) for p in pairs),
            np.array([p.distance_m for p in pairs], dtype=float),
            np.array([p.point_a_m for p in pairs], dtype=float).reshape(m, 3),
            np.array([p.point_b_m for p in pairs], dtype=float).reshape(m, 3),
            np.array([p.normal for p in pairs], dtype=float).reshape(m, 3),
            np.array([p.jacobian for p in pairs], dtype=float).reshape(m, nv),
            np.array([p.drift_m_s2 for p in pairs], dtype=float),
            skipped,
        )
