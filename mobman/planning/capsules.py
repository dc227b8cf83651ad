"""Obstacles as the plan's problem holds them: each floor shape inside a capsule, a segment grown by a radius.

(P3) of :mod:`mobman.planning.ocp` keeps the footprint's disc off each capsule, whose squared distance is
continuously differentiable off its segment (a rectangle's own distance has a gradient that vanishes inside it).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from mobman._types import FloatArray
from mobman.core.distances.shapes import ObstacleLike

#: Where unused obstacle slots of the problem sit [m]: far from any floor a run uses.
FAR_M = 1e4


def obstacle_rows(obstacles: Sequence[ObstacleLike]) -> FloatArray:
    """The obstacles' floor shapes as capsules (a_x, a_y, d_x, d_y, rho) of (P3) [m]: segments a + t d grown by rho.

    A cylinder: its axis (d = 0) and radius. A rectangle of half sizes h_long >= h_short: the segment along its long
    axis between the centres of its two short sides' inner squares, grown by sqrt(2) h_short, which holds the whole
    rectangle (the corners exactly) and overshoots its long faces by (sqrt(2) - 1) h_short.
    """
    rows = np.zeros((len(obstacles), 5))
    for row, obstacle in zip(rows, obstacles):
        centre = np.asarray(obstacle.center_m, dtype=float)
        if hasattr(obstacle, "radius_m"):
            row[0:2], row[4] = centre, float(obstacle.radius_m)
            continue
        yaw = float(obstacle.yaw_rad)
        half = 0.5 * np.asarray(obstacle.size_m, dtype=float)
        axis = np.array((math.cos(yaw), math.sin(yaw)))
        if half[1] > half[0]:
            axis, half = np.array((-axis[1], axis[0])), half[::-1]
        reach = (half[0] - half[1]) * axis
        row[0:2], row[2:4], row[4] = centre - reach, 2.0 * reach, math.sqrt(2.0) * half[1]
    return rows


def capsule_gaps(rows: FloatArray, point_m: FloatArray) -> FloatArray:
    """The floor distance [m] from ``point_m`` to each capsule of :func:`obstacle_rows` (negative inside)."""
    p = np.asarray(point_m, dtype=float)[:2]
    a, d = rows[:, 0:2], rows[:, 2:4]
    length2 = np.einsum("ij,ij->i", d, d)
    t = np.clip(np.einsum("ij,ij->i", p - a, d) / np.maximum(length2, 1e-300), 0.0, 1.0)
    return np.linalg.norm(p - a - t[:, None] * d, axis=1) - rows[:, 4]


def nearest_rows(rows: FloatArray, point_m: FloatArray, count: int) -> FloatArray:
    """The ``count`` rows of :func:`obstacle_rows` nearest ``point_m``, padded with capsules far away."""
    out = np.zeros((count, 5))
    out[:, 0] = FAR_M
    if len(rows) == 0:
        return out
    chosen = np.argsort(capsule_gaps(rows, point_m), kind="stable")[:count]
    out[: len(chosen)] = rows[chosen]
    return out
