"""Clearances as rows of the limited law's QP: the platform and the arm keep off obstacles, the arm off itself.

Each pair (A, B) within the influence distance (:class:`mobman.core.distances.DistanceModel`) has a signed
distance d [m], d' = J_d S nu and d'' = J_d S u + c (c: the pair's drift at u = 0, v = S nu; S is constant for
the planar root joint, so S' nu = 0). The QP of :mod:`mobman.control.constrained` gets one row per pair, a
second-order barrier on h = d - d_m:

    h'' + 2 k h' + k^2 h >= 0    <=>    J_d S u >= -c - 2 k J_d S nu - k^2 (d - d_m)                 (C1)

with d_m the pair's margin (``margin_m`` against obstacles, ``self_margin_m`` between the arm and its own
platform and torso) and k the footprint's or the arm's barrier rate. The bound is that of the critically
damped h'' = -2 k h' - k^2 h, so a row met at every period keeps h >= 0: a pair approaching at h' = -w needs
no braking while h >= 2 w / k (:func:`braking_distance_m`), and it never crosses h = 0. A pair farther than the
influence distance is not a row. With the default influences (0.3 m for the footprint, 0.1 m for the arm) and
rates (4 and 20 1/s), a row there would ask for nothing unless the pair approached faster than 0.5 m/s (the
arm's: 1 m/s).

The rows share the QP with the rate, position and platform rows: hard while they can be met with the efforts,
soft (and reported) otherwise. The QP's weights then decide who gives way. The end effector's task has the
highest weight and Pr's the next one, so Pr's task relaxes first. When the end effector's own path comes
within the margin of an obstacle, the arm's rows relax the end-effector task instead, and the arm stops near
the margin; the log counts the binding rows (``clearance_rows``), and the run reports it
(:class:`mobman.errors.PathBlockedWarning`).

**Vertex rows.** An arm part is a convex hull of meshes: d is the smallest of its vertices' distances when a vertex
is nearest, and as the part turns the nearest vertex changes and d' jumps down, which a barrier on d sees only after
the fact. Pressed by a blocked path, a redundant arm keeps turning its hand, and the margin wears away at each
change (TIAGo's hand ended 10.6 mm from a wall with the pair's row alone). So each vertex within ``vertex_band_m`` of
its part's distance also has a row (C1) of its own, with the obstacle margin and the arm's rate
(:class:`mobman.core.distances.DistanceModel`'s vertex pairs): the vertex that becomes the nearest is already held
(the same hand then stays at the 0.05 m margin to 11 um).

**The detour of Pr's target** (C2, C3) is in :mod:`mobman.control.detour`.
"""

from __future__ import annotations

import dataclasses
import functools
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np

from mobman._types import FloatArray
from mobman._validation import finite_float
from mobman.core.distances.model import DistanceModel
from mobman.core.distances.results import Clearances
from mobman.errors import InputError


@dataclass(frozen=True)
class ClearanceOptions:
    """How the clearances enter the limited law (module docstring).

    Attributes:
        margin_m: d_m of the platform footprint and of the arm against obstacles [m] (>= 0).
        self_margin_m: d_m between the arm and its own platform and torso [m] (>= 0).
        influence_m: footprint pairs farther apart than this are not rows [m] (> margin_m).
        arm_influence_m: the same for the arm's pairs, with obstacles and with itself [m] (> both margins); these
            cost one GJK call each, so the default is the distance within which the arm's barrier brakes a pair
            approaching at 1 m/s (2 w / k = 0.1 m).
        barrier_rate: k of (C1) for the footprint's pairs [1/s] (> 0).
        arm_barrier_rate: k of (C1) for the arm's pairs, with obstacles and with itself [1/s] (> 0). The arm's
            parts are convex hulls of meshes: as a hull turns, its nearest vertex can change, and d' then jumps
            (d is continuous, its rate is not), which a barrier sees only after the fact; a stiffer barrier
            (the default, 20 1/s) leaves less to catch up.
        self_collision: whether the self pairs are rows.
        detour: whether Pr's target is pushed out of the grown obstacles (C2, C3).
        vertex_band_m: each polytope part of the arm near an obstacle also has a row per vertex within this band of
            its distance [m] (the vertex rows below); None: none.
    """

    margin_m: float = 0.05
    self_margin_m: float = 0.01
    influence_m: float = 0.3
    arm_influence_m: float = 0.1
    barrier_rate: float = 4.0
    arm_barrier_rate: float = 20.0
    self_collision: bool = True
    detour: bool = True
    vertex_band_m: float | None = 0.02

    def __post_init__(self) -> None:
        for name in ("margin_m", "self_margin_m"):
            finite_float(name, getattr(self, name), nonnegative=True)
        finite_float("barrier_rate", self.barrier_rate, positive=True)
        finite_float("arm_barrier_rate", self.arm_barrier_rate, positive=True)
        influence = finite_float("influence_m", self.influence_m, positive=True)
        if influence <= self.margin_m:
            raise InputError(f"influence_m ({influence} m) must exceed margin_m ({self.margin_m} m)")
        arm = finite_float("arm_influence_m", self.arm_influence_m, positive=True)
        if arm <= max(self.margin_m, self.self_margin_m):
            raise InputError(f"arm_influence_m ({arm} m) must exceed both margins")
        if self.vertex_band_m is not None:
            finite_float("vertex_band_m", self.vertex_band_m, nonnegative=True)
        for name in ("self_collision", "detour"):
            if not isinstance(getattr(self, name), bool):
                raise InputError(f"{name} must be True or False, got {getattr(self, name)!r}")

    def as_metadata(self) -> dict[str, Any]:
        """The options as plain values, in their units."""
        return {
            "margin_m": self.margin_m,
            "self_margin_m": self.self_margin_m,
            "influence_m": self.influence_m,
            "arm_influence_m": self.arm_influence_m,
            "barrier_rate_1_s": self.barrier_rate,
            "arm_barrier_rate_1_s": self.arm_barrier_rate,
            "self_collision": self.self_collision,
            "detour": self.detour,
            "vertex_band_m": self.vertex_band_m,
        }


class ClearanceRows(NamedTuple):
    """The rows (C1) at one state: ``matrix @ u >= lower``.

    Attributes:
        matrix: J_d S of each pair (m, n_nu).
        lower: -c - 2 k d' - k^2 (d - d_m) of each pair [m/s^2] (m,).
        headroom_m: d - d_m of each pair [m] (m,).
        names: (name_a, name_b) of each pair.
    """

    matrix: FloatArray
    lower: FloatArray
    headroom_m: FloatArray
    names: tuple[tuple[str, str], ...]


def barrier_rows(
    clearances: Clearances, s_matrix: FloatArray, nu: FloatArray, options: ClearanceOptions
) -> ClearanceRows:
    """The rows (C1) of every pair of ``clearances`` (taken at v = S nu) for the inputs u = nu'."""
    kinds = clearances.kinds
    if not kinds:
        return ClearanceRows(np.zeros((0, s_matrix.shape[1])), np.zeros(0), np.zeros(0), ())
    jac = clearances.jacobians.dot(s_matrix)
    margin, two_k, k_squared = pair_constants(kinds, options)
    headroom = clearances.distances_m - margin
    lower = -clearances.drifts_m_s2
    lower -= two_k * jac.dot(nu)
    lower -= k_squared * headroom
    return ClearanceRows(jac, lower, headroom, clearances.names)


#: (q, nu, S, options) -> the rows (C1) at that state
RowSource = Callable[[FloatArray, FloatArray, FloatArray, ClearanceOptions], ClearanceRows]


def rows_source(distances: DistanceModel) -> RowSource:
    """The rows (C1) of ``distances`` at a state, as a function of (q, nu, S, options).

    The model's own ``barrier_rows`` where it has one (the compiled distances form the rows in the call that finds the
    pairs), else :func:`barrier_rows` of its :meth:`~mobman.core.distances.DistanceModel.evaluate` at v = S nu.
    """
    own: RowSource | None = getattr(distances, "barrier_rows", None)
    if own is not None:
        return own

    def rows(q: FloatArray, nu: FloatArray, s_matrix: FloatArray, options: ClearanceOptions) -> ClearanceRows:
        return barrier_rows(distances.evaluate(q, s_matrix.dot(nu)), s_matrix, nu, options)

    return rows


@functools.lru_cache(maxsize=256)
def pair_constants(kinds: tuple[str, ...], options: ClearanceOptions) -> tuple[FloatArray, FloatArray, FloatArray]:
    """(d_m, 2 k, k^2) of (C1) for pairs of ``kinds`` (read-only; the sets of kinds recur from period to period)."""
    margin = np.array([options.self_margin_m if kind == "self" else options.margin_m for kind in kinds])
    k = np.array([options.barrier_rate if kind == "footprint" else options.arm_barrier_rate for kind in kinds])
    out = (margin, 2.0 * k, k * k)
    for a in out:
        a.flags.writeable = False
    return out


def braking_distance_m(approach_m_s: float, barrier_rate: float) -> float:
    """The headroom h [m] below which (C1) brakes a pair approaching at ``approach_m_s`` [m/s]: 2 w / k."""
    w = abs(finite_float("approach_m_s", approach_m_s))
    return 2.0 * w / finite_float("barrier_rate", barrier_rate, positive=True)


def with_braking_influence(
    options: ClearanceOptions, top_speed_m_s: float, deceleration_m_s2: float, lag_s: float = 0.0
) -> ClearanceOptions:
    """``options`` with the footprint's influence at least what a platform at its top speed needs to stop in.

        influence_m >= d_m + w T + w^2 / (2 a)                                                            (C5)

    (w: ``top_speed_m_s``, a: ``deceleration_m_s2``, the most its base lets it brake, T: ``lag_s``, the drives' lag).
    A pair's row only exists within the influence; one met nearer than the platform can stop from its speed is a row
    no command can keep (TIAGo's base profile brakes at 1 m/s^2: from 0.83 m/s its footprint ran 21 mm into a post
    whose row appeared at 0.3 m). A larger given influence is kept.
    """
    w = abs(finite_float("top_speed_m_s", top_speed_m_s))
    a = finite_float("deceleration_m_s2", deceleration_m_s2, positive=True)
    needed = options.margin_m + w * finite_float("lag_s", lag_s, nonnegative=True) + w * w / (2.0 * a)
    if needed <= options.influence_m:
        return options
    return dataclasses.replace(options, influence_m=needed)
