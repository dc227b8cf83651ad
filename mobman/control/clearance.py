"""Clearances as rows of the limited law's QP: the platform and the arm keep off obstacles, the arm off itself.

Each pair (A, B) within the influence distance (:class:`mobman.core.distances.DistanceModel`) has a signed
distance d [m], d' = J_d S nu and d'' = J_d S u + c (c: the pair's drift at u = 0, v = S nu; S is constant for
the planar root joint, so S' nu = 0). The QP of :mod:`mobman.control.constrained` gets one row per pair, a
second-order barrier on h = d - d_m:

    h'' + 2 k h' + k^2 h >= 0    <=>    J_d S u >= -c - 2 k J_d S nu - k^2 (d - d_m)                 (C1)

with d_m the pair's margin (``margin_m`` against obstacles, ``self_margin_m`` between the arm and its own
platform and torso) and k the footprint's or the arm's barrier rate. The bound is that of the critically damped h'' = -2 k h' - k^2 h, so a row met at every
period keeps h >= 0: a pair approaching at h' = -w needs no braking while h >= 2 w / k
(:func:`braking_distance_m`), and it never crosses h = 0. A pair farther than the influence distance is not a
row. With the default influence (0.3 m) and the footprint's k (4 1/s), a row there would ask for nothing unless
the pair approached faster than 0.5 m/s (the arm's: 2.5 m/s).

The rows share the QP with the rate, position and platform rows: hard while they can be met with the efforts,
soft (and reported) otherwise. The QP's weights then decide who gives way. The end effector's task has the
highest weight and Pr's the next one, so Pr's task relaxes first. When the end effector's own path comes
within the margin of an obstacle, the arm's rows relax the end-effector task instead, and the arm stops at
the margin; the log counts the binding rows (``clearance_rows``), and the run reports it
(:class:`mobman.errors.PathBlockedWarning`).

**What the rows cannot do.** They are a safety filter, not a planner. The footprint's row can only brake the
platform: for a round footprint centred on the wheel axle (TIAGo's) the heading does not enter d' at all, so
at second order the row slows the platform but never turns it. Where the Pr task pulls the platform straight
at an obstacle, the platform stops at the margin, and the arm holds the end effector on its path until its
reach or its limits give out (docs/obstacles.md shows this on TIAGo's circle).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np

from mobman._types import FloatArray
from mobman._validation import finite_float
from mobman.core.distances import Clearances
from mobman.errors import InputError


@dataclass(frozen=True)
class ClearanceOptions:
    """How the clearances enter the limited law (module docstring).

    Attributes:
        margin_m: d_m of the platform footprint and of the arm against obstacles [m] (>= 0).
        self_margin_m: d_m between the arm and its own platform and torso [m] (>= 0).
        influence_m: pairs farther apart than this are not rows [m] (> both margins).
        barrier_rate: k of (C1) for the footprint's pairs [1/s] (> 0).
        arm_barrier_rate: k of (C1) for the arm's pairs, with obstacles and with itself [1/s] (> 0). The arm's
            parts are convex hulls of meshes: as a hull turns, its nearest vertex can change, and d' then jumps
            (d is continuous, its rate is not), which a barrier sees only after the fact; a stiffer barrier
            (the default, 20 1/s) leaves less to catch up.
        self_collision: whether the self pairs are rows.
    """

    margin_m: float = 0.05
    self_margin_m: float = 0.01
    influence_m: float = 0.3
    barrier_rate: float = 4.0
    arm_barrier_rate: float = 20.0
    self_collision: bool = True

    def __post_init__(self) -> None:
        for name in ("margin_m", "self_margin_m"):
            finite_float(name, getattr(self, name), nonnegative=True)
        finite_float("barrier_rate", self.barrier_rate, positive=True)
        finite_float("arm_barrier_rate", self.arm_barrier_rate, positive=True)
        influence = finite_float("influence_m", self.influence_m, positive=True)
        if influence <= max(self.margin_m, self.self_margin_m):
            raise InputError(f"influence_m ({influence} m) must exceed both margins")
        if not isinstance(self.self_collision, bool):
            raise InputError(f"self_collision must be True or False, got {self.self_collision!r}")

    def as_metadata(self) -> dict[str, Any]:
        """The options as plain values, in their units."""
        return {
            "margin_m": self.margin_m,
            "self_margin_m": self.self_margin_m,
            "influence_m": self.influence_m,
            "barrier_rate_1_s": self.barrier_rate,
            "arm_barrier_rate_1_s": self.arm_barrier_rate,
            "self_collision": self.self_collision,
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
    pairs = clearances.pairs
    if not pairs:
        return ClearanceRows(np.zeros((0, s_matrix.shape[1])), np.zeros(0), np.zeros(0), ())
    jac = np.array([p.jacobian for p in pairs]).dot(s_matrix)
    rate = jac.dot(nu)
    margin = np.array([options.self_margin_m if p.kind == "self" else options.margin_m for p in pairs])
    headroom = np.array([p.distance_m for p in pairs]) - margin
    k = np.array([options.barrier_rate if p.kind == "footprint" else options.arm_barrier_rate for p in pairs])
    drift = np.array([p.drift_m_s2 for p in pairs])
    lower = -drift - 2.0 * k * rate - k * k * headroom
    return ClearanceRows(jac, lower, headroom, tuple((p.name_a, p.name_b) for p in pairs))


def braking_distance_m(approach_m_s: float, barrier_rate: float) -> float:
    """The headroom h [m] below which (C1) brakes a pair approaching at ``approach_m_s`` [m/s]: 2 w / k."""
    w = abs(finite_float("approach_m_s", approach_m_s))
    return 2.0 * w / finite_float("barrier_rate", barrier_rate, positive=True)
