"""Closed forms in the floor plane: distances between rounded convex polygons, obstacles' shapes, footprint clearance.

The signed distance between two rounded convex polygons (:func:`floor_distance`), an obstacle's floor shape
(:func:`obstacle_floor_shape`), the footprint's clearance to an obstacle at a platform pose
(:func:`footprint_clearance`), and the per-obstacle tables a round footprint's distances are computed from
(:class:`_FloorShape`, :func:`_point_polygon`).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from mobman import se2
from mobman._types import FloatArray
from mobman.core.distances.shapes import Footprint, ObstacleLike


# ----------------------------------------------------------------------------- 2-D closed forms
def _segment_point(a: FloatArray, b: FloatArray, p: FloatArray) -> FloatArray:
    """The point of the segment [a, b] nearest to p."""
    ab = b - a
    den = float(ab @ ab)
    t = 0.0 if den == 0.0 else min(1.0, max(0.0, float((p - a) @ ab) / den))
    out: FloatArray = a + t * ab
    return out


def _edge_normals(v: FloatArray) -> FloatArray:
    """Outward unit normals of the edges of the counter-clockwise polygon ``v``.

    None for 1 vertex; for 2, a segment's two sides.
    """
    if len(v) == 1:
        return np.zeros((0, 2))
    e = np.roll(v, -1, axis=0) - v
    if len(v) == 2:
        e = e[:1]
    n = np.column_stack((e[:, 1], -e[:, 0]))
    n /= np.linalg.norm(n, axis=1)[:, None]
    return np.vstack((n, -n)) if len(v) == 2 else n


def _core_distance(pa: FloatArray, pb: FloatArray) -> tuple[float, FloatArray, FloatArray, FloatArray]:
    """Signed distance between the convex polygons ``pa`` and ``pb``, their witness points and the normal from A to B.

    The polygons: vertices (N, 2), counter-clockwise; the normal is a unit vector.

    Separated: the nearest vertex-edge pair. Overlapping: the axis of least overlap among the edge normals
    (exact for convex polygons), the deepest vertex of one polygon and its projection on the other's edge.
    """
    best_sep, best = -math.inf, (np.zeros(2), np.zeros(2), np.array([1.0, 0.0]))
    for sign, own, other in ((1.0, pa, pb), (-1.0, pb, pa)):
        for n in _edge_normals(own):
            k = int(np.argmin(other @ n))
            sep = float(other[k] @ n - np.max(own @ n))
            if sep > best_sep:
                deep = other[k]
                best_sep, best = sep, ((deep - sep * n, deep) if sign > 0 else (deep, deep - sep * n)) + (sign * n,)
    if best_sep <= 0.0 and best_sep > -math.inf:
        return best_sep, best[0], best[1], best[2]
    d, wa, wb = math.inf, pa[0], pb[0]
    for own, other, flip in ((pa, pb, False), (pb, pa, True)):
        edges = [(own[i], own[(i + 1) % len(own)]) for i in range(len(own))]
        for p in other:
            for a, b in edges:
                c = _segment_point(a, b, p)
                dist = float(np.hypot(*(p - c)))
                if dist < d:
                    d, (wa, wb) = dist, ((p, c) if flip else (c, p))
    n = (wb - wa) / d if d > 0.0 else np.array([1.0, 0.0])
    return d, wa, wb, n


def floor_distance(
    a: FloatArray, radius_a: float, b: FloatArray, radius_b: float
) -> tuple[float, FloatArray, FloatArray, FloatArray]:
    """Signed distance [m] between two rounded convex polygons in the floor plane.

    Args:
        a: polygon A's vertices (N, 2) [m], counter-clockwise (one vertex: a disk's centre).
        radius_a: the radius A is grown by [m].
        b: polygon B's vertices, as ``a``.
        radius_b: the radius B is grown by [m].

    Returns:
        (d, witness point on A, witness point on B, unit normal from A to B), with d = n . (p_b - p_a),
        negative when they overlap.
    """
    d, wa, wb, n = _core_distance(a, b)
    return d - radius_a - radius_b, wa + radius_a * n, wb - radius_b * n, n


# ----------------------------------------------------------------------------- obstacles
def obstacle_floor_shape(obstacle: ObstacleLike) -> tuple[FloatArray, float]:
    """The obstacle's floor shape as (vertices (N, 2) in W [m], radius [m])."""
    c = np.asarray(obstacle.center_m, dtype=float)
    if hasattr(obstacle, "radius_m"):
        return c[None, :], float(obstacle.radius_m)
    sx, sy = obstacle.size_m
    local = 0.5 * np.array([[-sx, -sy], [sx, -sy], [sx, sy], [-sx, sy]])
    return c + se2.rotate(float(obstacle.yaw_rad), local), 0.0


def footprint_clearance(footprint: Footprint, pose: ArrayLike, obstacle: ObstacleLike) -> float:
    """Signed distance [m] between the footprint and the obstacle's floor shape (negative when they overlap).

    The platform is at ``pose`` (x [m], y [m], heading [rad] in W).
    """
    x, y, heading = (float(v) for v in np.asarray(pose, dtype=float)[:3])
    verts = se2.platform_to_world(x, y, heading, np.asarray(footprint.vertices_m, dtype=float))
    shape, radius = obstacle_floor_shape(obstacle)
    return floor_distance(verts, footprint.radius_m, shape, radius)[0]


class _FloorShape(NamedTuple):
    """An obstacle's floor shape in W, with what a round footprint's closed forms need of it.

    The shape is :func:`obstacle_floor_shape`'s: a convex polygon grown by a radius.

    Attributes:
        vertices_m: the polygon's vertices (N, 2) [m], counter-clockwise (one: a disk's centre).
        radius_m: the radius it is grown by [m].
        vertex_m: its first vertex (x, y) [m].
        axes: per edge, its outward unit normal (x, y) and the polygon's support along it [m] (none for one vertex).
        edges: per edge (a, b), a (x, y) [m], b - a (x, y) [m] and |b - a|^2 [m^2].
    """

    vertices_m: FloatArray
    radius_m: float
    vertex_m: tuple[float, float]
    axes: tuple[tuple[float, float, float], ...]
    edges: tuple[tuple[float, float, float, float, float], ...]


def _floor_shape(obstacle: ObstacleLike) -> _FloorShape:
    """The obstacle's floor shape (:class:`_FloorShape`)."""
    vertices, radius = obstacle_floor_shape(obstacle)
    axes = tuple((float(n[0]), float(n[1]), float(np.max(vertices @ n))) for n in _edge_normals(vertices))
    edges = []
    for a, b in zip(vertices.tolist(), np.roll(vertices, -1, axis=0).tolist()):
        ex, ey = b[0] - a[0], b[1] - a[1]
        edges.append((a[0], a[1], ex, ey, ex * ex + ey * ey))
    return _FloorShape(vertices, radius, (edges[0][0], edges[0][1]), axes, tuple(edges))


def _point_polygon(x: float, y: float, shape: _FloorShape) -> tuple[float, float, float, float, float]:
    """:func:`_core_distance` of the point (x, y) in W [m] and the core polygon of ``shape`` (two or more vertices).

    Returns the signed distance [m], the witness point (x, y) on the polygon [m] and the unit normal (x, y) from the
    point to the polygon.
    """
    sep, nx, ny = -math.inf, 1.0, 0.0
    for ax, ay, support in shape.axes:
        s = x * ax + y * ay - support
        if s > sep:
            sep, nx, ny = s, ax, ay
    if sep <= 0.0:  # inside: the axis of least overlap
        return sep, x - sep * nx, y - sep * ny, -nx, -ny
    dist, wx, wy = math.inf, x, y
    for sx, sy, ex, ey, length2 in shape.edges:
        t = 0.0 if length2 == 0.0 else min(1.0, max(0.0, ((x - sx) * ex + (y - sy) * ey) / length2))
        cx, cy = sx + t * ex, sy + t * ey
        gap = math.hypot(cx - x, cy - y)
        if gap < dist:
            dist, wx, wy = gap, cx, cy
    if dist > 0.0:
        return dist, wx, wy, (wx - x) / dist, (wy - y) / dist
    return dist, wx, wy, 1.0, 0.0
