"""Pr's detour round the obstacles: its target moved out of every obstacle grown by the footprint's reach.

The rows are a safety filter, not a planner. The footprint's row can only brake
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
and the arm absorbs up to R - D between the end effector and Pr.

**Bodies, not pieces.** A world may cut one body into many obstacles (a wall of boxes, a square of small
cylinders). Summing a push per piece would make the detour depend on the cut: 100 pieces of a square pushed 30
times as far as the one cylinder covering it. So obstacles that touch or overlap (a floor gap of at most
:data:`TOUCHING_M`) are one body (:func:`obstacle_groups`), and each body pushes once, by (C3) from its nearest
piece: D_b = min over its pieces (the distance to their union), e_b and rho_b from that piece. A flat face cut into
boxes pushes as the uncut face. Where the nearest piece changes between pieces whose e differ (the ridge between two
overlapping cylinders' scallops), e_b jumps, as the gradient of the distance to the union does, by at most
(R - D_b) |e_1 - e_2|, which shrinks with the pieces' pitch. The bodies' pushes add, and their sum s is then bounded
by the nearest body's push, m = R - min_b D_b:

    delta = s                                          if |s| <= m
    delta = m s / |s|,                                 otherwise
    delta' = m' s / |s| + m (I - s s^T / |s|^2) s' / |s|,   m' = -(e_n . y')                    (C4)

(e_n: the e of the nearest body's nearest piece). Two posts either side of the target cancel, as before; a
corner's two walls push along its diagonal no farther than the nearer wall alone; a fence of posts a few millimetres
apart pushes no farther than its nearest post. With one body, (C4) is (C3).

The obstacles near the target come from the broad phase (:mod:`mobman.core.distances.broad_phase`), so the cost
of a period grows with the obstacles within R, not with the world.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from mobman import se2
from mobman._types import FloatArray, IntArray
from mobman._validation import finite_float
from mobman.control.clearance import ClearanceOptions
from mobman.core.distances.broad_phase import FloorGrid, floor_boxes, floor_grid, near
from mobman.core.distances.floor import floor_distance, obstacle_floor_shape
from mobman.core.distances.model import DistanceModel
from mobman.core.distances.shapes import Footprint, ObstacleLike
from mobman.errors import InputError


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


#: Obstacles whose floor shapes are at most this far apart [m] touch: they are pieces of one body.
TOUCHING_M = 1e-3


def _shape_gap_m(a: ObstacleLike, b: ObstacleLike) -> float:
    """The floor distance [m] between obstacles ``a`` and ``b`` (negative when they overlap)."""
    if hasattr(a, "radius_m") and hasattr(b, "radius_m"):
        (ax, ay), (bx, by) = a.center_m, b.center_m
        return math.hypot(ax - bx, ay - by) - float(a.radius_m) - float(b.radius_m)
    va, ra = obstacle_floor_shape(a)
    vb, rb = obstacle_floor_shape(b)
    return floor_distance(va, ra, vb, rb)[0]


def obstacle_groups(obstacles: Sequence[ObstacleLike], gap_m: float = TOUCHING_M) -> IntArray:
    """Each obstacle's body: the label of its group of obstacles chained by floor gaps of at most ``gap_m`` [m].

    Labels are 0, 1, ... in the order of each body's first obstacle. The pairs tested come from a broad phase whose
    cells are twice the median obstacle's size, so a world of many small pieces costs about a dozen tests a piece.
    """
    gap = finite_float("gap_m", gap_m)
    if gap < 0.0:
        raise InputError(f"gap_m must be >= 0, got {gap_m!r}")
    parent = list(range(len(obstacles)))

    def root(k: int) -> int:
        while parent[k] != k:
            parent[k] = parent[parent[k]]
            k = parent[k]
        return k

    boxes = floor_boxes(obstacles)
    sizes = np.maximum(boxes[:, 2] - boxes[:, 0], boxes[:, 3] - boxes[:, 1])
    grid = floor_grid(boxes, max(2.0 * float(np.median(sizes)), gap, 1e-3)) if len(boxes) else None
    for k, (x0, y0, x1, y1) in enumerate(boxes.tolist()):
        if grid is None:
            others: Sequence[int] = range(k + 1, len(obstacles))
        else:
            found = near(grid, x0 - gap, y0 - gap, x1 + gap, y1 + gap)
            others = found[found > k].tolist()
        for j in others:
            bx0, by0, bx1, by1 = boxes[j].tolist()
            if bx0 > x1 + gap or x0 > bx1 + gap or by0 > y1 + gap or y0 > by1 + gap:
                continue
            if root(j) != root(k) and _shape_gap_m(obstacles[k], obstacles[j]) <= gap:
                parent[root(j)] = root(k)
    labels: dict[int, int] = {}
    return np.array([labels.setdefault(root(k), len(labels)) for k in range(len(obstacles))], dtype=np.intp)


@dataclass(frozen=True, eq=False)
class Detour:
    """The obstacles Pr's target is pushed out of (C3, C4), grown by R, with their bodies and broad phase.

    Build it with :meth:`around`.

    Attributes:
        obstacles: the obstacles, cylinders or boxes.
        radius_m: R of (C2) [m].
        groups: each obstacle's body label (N,), :func:`obstacle_groups`.
        group_count: how many bodies.
        grid: the obstacles' broad phase, None for a small world (then every obstacle is tested).
    """

    obstacles: tuple[ObstacleLike, ...]
    radius_m: float
    groups: IntArray
    group_count: int
    grid: FloorGrid | None

    @classmethod
    def around(cls, obstacles: Sequence[ObstacleLike], radius_m: float) -> Detour:
        """The detour round ``obstacles`` with R = ``radius_m`` [m]."""
        radius = finite_float("radius_m", radius_m)
        if radius < 0.0:
            raise InputError(f"the detour radius must be >= 0 m, got {radius_m!r}")
        obstacles = tuple(obstacles)
        groups = obstacle_groups(obstacles)
        groups.flags.writeable = False
        count = int(groups.max()) + 1 if len(groups) else 0
        return cls(obstacles, radius, groups, count, floor_grid(floor_boxes(obstacles)))

    def near(self, x_m: float, y_m: float) -> Sequence[int]:
        """The obstacles that may be within R of the point (``x_m``, ``y_m``) in W, increasing."""
        if self.grid is None:
            return range(len(self.obstacles))
        r = self.radius_m
        return near(self.grid, x_m - r, y_m - r, x_m + r, y_m + r).tolist()


def detour_of(distances: DistanceModel | None, outputs: Any, clearance: ClearanceOptions) -> Detour | None:
    """The detour a law with ``distances`` and ``clearance`` moves Pr's target by, or None (no obstacle, or off).

    ``outputs``: the law's outputs (:class:`mobman.core.outputs.Outputs`; Pr is the last). R is (C2) with the
    clearance margin.
    """
    if distances is None or not clearance.detour or not distances.obstacles:
        return None
    pr = np.asarray(outputs.outputs[-1].offset_m[:2], dtype=float)
    radius = detour_radius_m(distances.footprint, pr, clearance.margin_m)
    return Detour.around(distances.obstacles, radius)


def pr_detour(target_m: FloatArray, target_rate_m_s: FloatArray, detour: Detour) -> tuple[FloatArray, FloatArray]:
    """(delta [m], delta' [m/s]) of (C3, C4) for Pr's target at ``target_m`` (x, y) moving at ``target_rate_m_s``.

    One push per body within R, from its nearest piece; zeros when no obstacle is within R.
    """
    x, y = float(target_m[0]), float(target_m[1])
    vx, vy = float(target_rate_m_s[0]), float(target_rate_m_s[1])
    radius, groups = detour.radius_m, detour.groups
    nearest: dict[int, tuple[float, float, float, float]] = {}  # per body: its nearest piece's (D, ex, ey, rho)
    for k in detour.near(x, y):
        d, ex, ey, rho = _nearest_on_floor_shape(detour.obstacles[k], x, y)
        if d >= radius:
            continue
        g = int(groups[k])
        if g not in nearest or d < nearest[g][0]:
            nearest[g] = (d, ex, ey, rho)
    dx = dy = rx = ry = 0.0
    closest = (math.inf, 1.0, 0.0)
    for d, ex, ey, rho in nearest.values():  # (C3) per body
        push, along = radius - d, ex * vx + ey * vy
        dx, dy = dx + push * ex, dy + push * ey
        rx, ry = rx - along * ex, ry - along * ey
        if 0.0 < rho < math.inf:
            rx, ry = rx + push * (vx - along * ex) / rho, ry + push * (vy - along * ey) / rho
        if d < closest[0]:
            closest = (d, ex, ey)
    bound, size = radius - closest[0], math.hypot(dx, dy)
    if len(nearest) > 1 and size > bound:  # (C4): no farther than the nearest body's own push
        ux, uy = dx / size, dy / size
        bound_rate = -(closest[1] * vx + closest[2] * vy)
        across = ux * rx + uy * ry
        scale = bound / size
        rx, ry = bound_rate * ux + scale * (rx - across * ux), bound_rate * uy + scale * (ry - across * uy)
        dx, dy = bound * ux, bound * uy
    return np.array((dx, dy)), np.array((rx, ry))


__all__ = ["TOUCHING_M", "Detour", "detour_of", "detour_radius_m", "obstacle_groups", "pr_detour"]
