"""Planar rigid motions (SE(2)): the one home of the rotation by the platform's heading.

A platform pose is (x, y, phi): the platform frame's origin in the world [m] and its heading
[rad] from the world X axis. A point p fixed in the platform frame is at

    p_world = (x, y) + R(phi) p,        R(phi) = [[cos phi, -sin phi], [sin phi, cos phi]]

in the world, and a world vector w reads R(phi)^T w in the platform frame.

Every function broadcasts: the pose may be one pose (floats) or one per sample ((N,) arrays), and
the point one point ((2,)) or one per sample ((N, 2)). Functions on plain floats (``*_xy``) serve
the inner loops, where a NumPy call costs more than the arithmetic.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from mobman._types import FloatArray


def rotation_matrix(heading_rad: float) -> FloatArray:
    """R(phi), (2, 2)."""
    c, s = math.cos(heading_rad), math.sin(heading_rad)
    return np.array([[c, -s], [s, c]])


def rotate_xy(c: float, s: float, px: float, py: float) -> tuple[float, float]:
    """R(phi) (px, py) for c = cos phi, s = sin phi, in plain floats."""
    return c * px - s * py, s * px + c * py


def unrotate_xy(c: float, s: float, wx: float, wy: float) -> tuple[float, float]:
    """R(phi)^T (wx, wy) for c = cos phi, s = sin phi, in plain floats."""
    return c * wx + s * wy, c * wy - s * wx


def rotate(heading_rad: ArrayLike, vector: ArrayLike) -> FloatArray:
    """R(phi) p, (..., 2), for headings (...) and vectors (..., 2) (broadcast)."""
    phi = np.asarray(heading_rad, dtype=float)
    p = np.asarray(vector, dtype=float)
    c, s = np.cos(phi), np.sin(phi)
    return np.stack([c * p[..., 0] - s * p[..., 1], s * p[..., 0] + c * p[..., 1]], axis=-1)


def unrotate(heading_rad: ArrayLike, vector: ArrayLike) -> FloatArray:
    """R(phi)^T w, (..., 2): a world vector in the platform frame (broadcast)."""
    phi = np.asarray(heading_rad, dtype=float)
    w = np.asarray(vector, dtype=float)
    c, s = np.cos(phi), np.sin(phi)
    return np.stack([c * w[..., 0] + s * w[..., 1], c * w[..., 1] - s * w[..., 0]], axis=-1)


def platform_to_world(
    x_m: ArrayLike, y_m: ArrayLike, heading_rad: ArrayLike, point_platform_m: ArrayLike
) -> FloatArray:
    """World position [m], (..., 2), of a point fixed in the platform frame (broadcast)."""
    rotated = rotate(heading_rad, point_platform_m)
    return rotated + np.stack(np.broadcast_arrays(np.asarray(x_m, float), np.asarray(y_m, float)), axis=-1)


def world_to_platform(x_m: ArrayLike, y_m: ArrayLike, heading_rad: ArrayLike, point_world_m: ArrayLike) -> FloatArray:
    """Platform-frame position [m], (..., 2), of a world point (broadcast)."""
    p = np.asarray(point_world_m, dtype=float)
    offset = np.stack([p[..., 0] - np.asarray(x_m, float), p[..., 1] - np.asarray(y_m, float)], axis=-1)
    return unrotate(heading_rad, offset)


def yaw_quaternion(angle_rad: float) -> FloatArray:
    """(w, x, y, z) of the rotation by ``angle_rad`` [rad] about z."""
    return np.array([math.cos(0.5 * angle_rad), 0.0, 0.0, math.sin(0.5 * angle_rad)])


def quaternion_yaw(wxyz: ArrayLike) -> float:
    """The z-y-x yaw [rad] of the rotation with quaternion (w, x, y, z) ``wxyz``."""
    w, x, y, z = (float(c) for c in np.asarray(wxyz, dtype=float))
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
