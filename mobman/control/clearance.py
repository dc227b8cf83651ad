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

**The detour of Pr's target.** The rows are a safety filter, not a planner. The footprint's row can only brake
the platform: for a round footprint centred on the wheel axle (TIAGo's) the heading does not enter d' at all,
so at second order the row slows the platform but never turns it. Where Pr's task pulls the platform straight
at an obstacle, the platform stops at the margin, the end effector moves on, and the arm runs out of reach
(TIAGo's circle: about 1 s after the stop). So the platform is sent around the obstacles before its rows bind:
Pr's target, the end effector's (x, y), is pushed out of every obstacle grown by

    R = max_v |r_Pr - v| + r_fp + d_m                                                                  (C2)

(v: the footprint polygon's vertices and r_fp its radius, r_Pr: Pr, all in the platform frame P), the farthest
any point of the footprint is from Pr, plus the margin. A target at distance D < R from an obstacle's floor
shape (nearest point p_n, unit vector e from p_n to the target) moves to

    delta = (R - D) e,     delta' = -(e . y') e + (R - D) (I - e e^T) y' / rho                     (C3)

(rho: the distance from the target to the centre of curvature of the shape at p_n, the cylinder's axis or a box
corner; infinite on a box face). Pr's commanded acceleration then gains Kp_r delta + Kd_r delta' (its PD of eq. 23
on the moved target; delta'' is left out, as Pr's target's acceleration is in ``arm_leads``), and u* gains the
decoupling inverse of that: u* + Phi^#W [0; Kp_r delta + Kd_r delta'], the law of eq. (22) on the moved target.
Were Pr on its target, the footprint would keep the margin by (C2) and the triangle inequality, whichever way the
platform turned. Pr lags its target, so the footprint's rows stay the guarantee; the end effector keeps its path,
and the arm absorbs up to R - D between the end effector and Pr. Obstacles' pushes add.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np

from mobman import se2
from mobman._types import FloatArray
from mobman._validation import finite_float
from mobman.core.distances.model import DistanceModel
from mobman.core.distances.results import Clearances
from mobman.core.distances.shapes import Footprint, ObstacleLike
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


def detour_radius_m(footprint: Footprint, reference_point_m: FloatArray, margin_m: float) -> float:
    """R of (C2) [m]: the distance from Pr to the farthest point of ``footprint``, plus ``margin_m``.

    Pr: ``reference_point_m``, (x, y) in P [m].
    """
    v = np.asarray(footprint.vertices_m, dtype=float)
    lever = float(np.linalg.norm(v - np.asarray(reference_point_m, dtype=float)[:2], axis=1).max())
    return lever + footprint.radius_m + margin_m


def _nearest_on_floor_shape(obstacle: ObstacleLike, x_m: float, y_m: float) -> tuple[float, float, float, float]:
    """(D [m], ex, ey, rho [m]) of the obstacle's floor shape seen from the point (``x_m``, ``y_m``), in plain floats.

    D: the signed distance from the point to the shape; e = (ex, ey): the unit vector from the shape to the point; rho:
    the radius of curvature of the shape's level set through the point [m], inf where it is flat. Plain floats: it runs
    every control period.
    """
    cx, cy = obstacle.center_m
    rx, ry = x_m - cx, y_m - cy
    if hasattr(obstacle, "radius_m"):
        rho = math.hypot(rx, ry)
        if rho == 0.0:
            return -float(obstacle.radius_m), 1.0, 0.0, 0.0
        return rho - float(obstacle.radius_m), rx / rho, ry / rho, rho
    cos, sin = math.cos(obstacle.yaw_rad), math.sin(obstacle.yaw_rad)
    lx, ly = se2.unrotate_xy(cos, sin, rx, ry)  # in the box's axes
    hx, hy = 0.5 * obstacle.size_m[0], 0.5 * obstacle.size_m[1]
    ox, oy = max(abs(lx) - hx, 0.0), max(abs(ly) - hy, 0.0)
    if ox > 0.0 or oy > 0.0:
        gx, gy = math.copysign(ox, lx), math.copysign(oy, ly)
        dist = math.hypot(gx, gy)
        ex, ey = gx / dist, gy / dist
        rho = dist if ox > 0.0 and oy > 0.0 else math.inf  # a corner, or a face
    elif hx - abs(lx) <= hy - abs(ly):  # inside: out through the nearest face
        dist, ex, ey, rho = -(hx - abs(lx)), math.copysign(1.0, lx), 0.0, math.inf
    else:
        dist, ex, ey, rho = -(hy - abs(ly)), 0.0, math.copysign(1.0, ly), math.inf
    wx, wy = se2.rotate_xy(cos, sin, ex, ey)  # back in W
    return dist, wx, wy, rho


def pr_detour(
    target_m: FloatArray, target_rate_m_s: FloatArray, obstacles: tuple[ObstacleLike, ...], radius_m: float
) -> tuple[FloatArray, FloatArray]:
    """(delta [m], delta' [m/s]) of (C3) for Pr's target at ``target_m`` (x, y) moving at ``target_rate_m_s``.

    Summed over the ``obstacles`` closer than ``radius_m`` (R of C2); zeros when none is.
    """
    x, y = float(target_m[0]), float(target_m[1])
    vx, vy = float(target_rate_m_s[0]), float(target_rate_m_s[1])
    dx = dy = rx = ry = 0.0
    for obstacle in obstacles:
        d, ex, ey, rho = _nearest_on_floor_shape(obstacle, x, y)
        if d >= radius_m:
            continue
        push, along = radius_m - d, ex * vx + ey * vy
        dx, dy = dx + push * ex, dy + push * ey
        rx, ry = rx - along * ex, ry - along * ey
        if 0.0 < rho < math.inf:
            rx, ry = rx + push * (vx - along * ex) / rho, ry + push * (vy - along * ey) / rho
    return np.array((dx, dy)), np.array((rx, ry))
