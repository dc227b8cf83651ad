"""What the distances are measured between, in the floor plane: the obstacles and the platform's footprint.

The obstacles as the distance model reads them (:class:`CylinderLike`, :class:`BoxLike`, vertical prisms standing on the
floor) and the platform's footprint (:class:`Footprint`, a convex polygon in P grown by a radius), with the footprint
that bounds a set of points (:func:`footprint_from_parts`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from mobman._types import FloatArray
from mobman._validation import finite_array, finite_float
from mobman.errors import InputError


class CylinderLike(Protocol):
    """A vertical cylinder on the floor (:class:`mobman.description.obstacles.CylinderObstacle`)."""

    @property
    def center_m(self) -> tuple[float, float]:
        """(x, y) of its axis in W [m]."""
        ...

    @property
    def radius_m(self) -> float:
        """Radius [m]."""
        ...

    @property
    def height_m(self) -> float:
        """Height above the floor [m]."""
        ...


class BoxLike(Protocol):
    """A vertical box on the floor (:class:`mobman.description.obstacles.BoxObstacle`)."""

    @property
    def center_m(self) -> tuple[float, float]:
        """(x, y) of its centre line in W [m]."""
        ...

    @property
    def size_m(self) -> tuple[float, float]:
        """Full lengths along its x and y axes [m]."""
        ...

    @property
    def height_m(self) -> float:
        """Height above the floor [m]."""
        ...

    @property
    def yaw_rad(self) -> float:
        """Angle from W's x axis to its x axis [rad]."""
        ...


ObstacleLike = CylinderLike | BoxLike


@dataclass(frozen=True)
class Footprint:
    """The platform's shape in the floor plane: a convex polygon in P grown by a radius.

    A circle is one vertex and its radius; a rectangle is four vertices (counter-clockwise) and radius 0.

    Attributes:
        vertices_m: the polygon's vertices (x, y) in P [m], counter-clockwise (1, 2 or more).
        radius_m: the radius the polygon is grown by [m] (>= 0).
        source: how it was obtained.
    """

    vertices_m: tuple[tuple[float, float], ...]
    radius_m: float = 0.0
    source: str = ""

    def __post_init__(self) -> None:
        v = finite_array("footprint vertices_m", self.vertices_m, (None, 2))
        if len(v) == 0:
            raise InputError("footprint vertices_m must hold at least one vertex")
        if len(v) > 2 and _signed_area(v) <= 0.0:
            raise InputError("footprint vertices_m must be counter-clockwise and span an area")
        object.__setattr__(self, "vertices_m", tuple((float(x), float(y)) for x, y in v))
        object.__setattr__(self, "radius_m", finite_float("footprint radius_m", self.radius_m, nonnegative=True))

    @classmethod
    def circle(cls, center_m: Sequence[float], radius_m: float, source: str = "") -> Footprint:
        """A disk of ``radius_m`` [m] centred at ``center_m`` (x, y) in P [m]."""
        c = finite_array("footprint center_m", center_m, (2,))
        return cls(((float(c[0]), float(c[1])),), radius_m, source)

    @classmethod
    def rectangle(cls, x_m: Sequence[float], y_m: Sequence[float], source: str = "") -> Footprint:
        """The rectangle [x_min, x_max] x [y_min, y_max] in P [m]."""
        (x0, x1), (y0, y1) = finite_array("footprint x_m", x_m, (2,)), finite_array("footprint y_m", y_m, (2,))
        if not (x1 > x0 and y1 > y0):
            raise InputError(f"footprint rectangle must have x_min < x_max and y_min < y_max, got {x_m}, {y_m}")
        return cls(((x0, y0), (x1, y0), (x1, y1), (x0, y1)), 0.0, source)

    def outline_m(self, points_per_turn: int = 64) -> FloatArray:
        """The footprint's boundary as a closed polygon (K, 2) in P [m], for drawing.

        The polygon itself for a radius of 0; else the convex hull of circles of the radius about each vertex
        (``points_per_turn`` points each), which is the grown polygon's boundary to the chord error.
        """
        v = np.asarray(self.vertices_m, dtype=float)
        if self.radius_m == 0.0:
            return np.vstack([v, v[:1]])
        angles = np.linspace(0.0, 2.0 * math.pi, points_per_turn, endpoint=False)
        ring = self.radius_m * np.column_stack([np.cos(angles), np.sin(angles)])
        points = (v[:, None, :] + ring[None, :, :]).reshape(-1, 2)
        if len(v) == 1:
            return np.vstack([points, points[:1]])
        from scipy.spatial import ConvexHull

        hull = points[ConvexHull(points).vertices]  # counter-clockwise
        return np.vstack([hull, hull[:1]])

    @property
    def area_m2(self) -> float:
        """The footprint's area [m^2]."""
        v, r = np.asarray(self.vertices_m), self.radius_m
        perimeter = float(np.linalg.norm(np.roll(v, -1, axis=0) - v, axis=1).sum()) if len(v) > 1 else 0.0
        return (_signed_area(v) if len(v) > 2 else 0.0) + perimeter * r + math.pi * r * r


def _signed_area(v: FloatArray) -> float:
    """The signed area of the polygon ``v`` (N, 2) [m^2] (> 0 counter-clockwise)."""
    x, y = v[:, 0], v[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))


def footprint_from_parts(points_m: FloatArray, source: str) -> Footprint:
    """The footprint of the platform whose collision shapes lie in the convex hull of ``points_m`` (K, 3) in P [m].

    The smaller (in area) of the axis-aligned rectangle around their floor projection and the circle about that
    rectangle's centre through the farthest point.
    """
    xy = np.asarray(points_m, dtype=float)[:, :2]
    lo, hi = xy.min(axis=0), xy.max(axis=0)
    centre = 0.5 * (lo + hi)
    radius = float(np.linalg.norm(xy - centre, axis=1).max())
    rect = Footprint.rectangle((lo[0], hi[0]), (lo[1], hi[1]), f"{source}: bounding rectangle")
    circle = Footprint.circle(centre, radius, f"{source}: bounding circle about the rectangle's centre")
    return rect if rect.area_m2 <= circle.area_m2 else circle
