"""The vertex pairs (:class:`mobman.core.distances.options.DistanceOptions`, ``vertex_band_m``).

The obstacles as rounded boxes in W (:class:`_Prisms`), the distance of points to them, the nearest point and the normal
of each (:func:`prism_witnesses`), and the vertex pairs' names.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple

import numpy as np
import pinocchio as pin

from mobman._types import FloatArray
from mobman.core.distances.shapes import ObstacleLike

#: A vertex pair is left out when its vertex is within this of its pair's witness point [m]: the same row twice.
VERTEX_SEPARATION_M = 1e-6


def vertex_pair_name(part: str, vertex: int) -> str:
    """The name of the vertex pair of vertex ``vertex`` of part ``part`` (its side A)."""
    return f"{part} vertex {vertex}"


class _Prisms(NamedTuple):
    """The K obstacles' vertical prisms, as rounded boxes in W.

    A point at l [m] in prism k's axes about its centre at mid-height is outside its box by
    (ox, oy, oz) = max(|l| - half_m[k], 0), and max(hypot(ox, oy) - radius_m[k], 0) from the prism in the floor
    plane: a box has its half lengths and radius 0, a cylinder half lengths 0 in the floor plane and its radius.
    """

    centre_m: FloatArray  # (K, 1, 3) in W [m]
    rotation: FloatArray  # (K, 3, 3): the prism's axes in W as columns, l = (p - centre) @ rotation
    half_m: FloatArray  # (K, 1, 3) [m]
    radius_m: FloatArray  # (K, 1) [m]


def _prisms(obstacles: Sequence[ObstacleLike]) -> _Prisms:
    """The obstacles' prisms (:class:`_Prisms`)."""
    centre, rotation, half, radius = [], [], [], []
    for o in obstacles:
        h = 0.5 * float(o.height_m)
        centre.append((*o.center_m, h))
        if hasattr(o, "radius_m"):
            rotation.append(np.eye(3))
            half.append((0.0, 0.0, h))
            radius.append(float(o.radius_m))
        else:
            rotation.append(pin.rpy.rpyToMatrix(0.0, 0.0, float(o.yaw_rad)))  # as _obstacle_coal places the box
            half.append((0.5 * float(o.size_m[0]), 0.5 * float(o.size_m[1]), h))
            radius.append(0.0)
    k = len(centre)
    return _Prisms(
        np.array(centre, dtype=float).reshape(k, 1, 3),
        np.array(rotation, dtype=float).reshape(k, 3, 3),
        np.array(half, dtype=float).reshape(k, 1, 3),
        np.array(radius, dtype=float).reshape(k, 1),
    )


def _prism_outside(
    local: FloatArray, half: FloatArray, radius: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """How far points at ``local`` (..., 3), in a prism's axes about its centre, lie outside its box and floor shape.

    ``half`` and ``radius`` (:class:`_Prisms`) broadcast against them. Returns (ox, oy, oz) = max(|l| - half, 0),
    hypot(ox, oy), and how far outside the prism they are in the floor plane, max(hypot(ox, oy) - radius, 0) [m]; their
    distance to the prism is hypot(the last, oz).
    """
    outside = np.maximum(np.abs(local) - half, 0.0)
    planar = np.hypot(outside[..., 0], outside[..., 1])
    return outside, planar, np.maximum(planar - radius, 0.0)


def _prism_distances(points: FloatArray, prisms: _Prisms) -> FloatArray:
    """(K, M): the distances [m] from ``points`` (M, 3) in W to each of the K prisms (0 inside one)."""
    outside, _, floor = _prism_outside((points - prisms.centre_m) @ prisms.rotation, prisms.half_m, prisms.radius_m)
    out: FloatArray = np.hypot(floor, outside[..., 2])
    return out


def prism_witnesses(points_m: FloatArray, prisms: _Prisms, k: int) -> tuple[FloatArray, FloatArray, FloatArray]:
    """For each of ``points_m`` (M, 3) in W [m]: its distance to prism k of ``prisms``, nearest point and normal.

    The distance D [m] (0 inside, as :func:`_prism_distances`), the prism's point nearest to it (M, 3) [m] and the unit
    normal from the point to that nearest point (M, 3) (undefined, NaN, inside).
    """
    centre, rotation = prisms.centre_m[k, 0], prisms.rotation[k]
    local = (points_m - centre) @ rotation
    outside, planar, floor = _prism_outside(local, prisms.half_m[k, 0], prisms.radius_m[k, 0])
    gap = np.copysign(outside, local)  # from the nearest point to the point, in the prism's axes
    gap[:, :2] *= np.divide(floor, planar, out=np.zeros_like(planar), where=planar > 0.0)[:, None]
    distance = np.hypot(floor, outside[:, 2])
    with np.errstate(invalid="ignore", divide="ignore"):
        normal = -(gap @ rotation.T) / distance[:, None]
    return distance, (local - gap) @ rotation.T + centre, normal
