"""The platform's planned motion: P0 on the floor, driven as a unicycle, and Pr carried with it.

P0 (the wheel axle's midpoint) at (x, y) with heading theta moves along its heading (the rolling constraints of
eq. 3: no sideways slip):

    x' = v cos(theta),  y' = v sin(theta),  theta' = omega,  v' = a,  omega' = alpha                     (P1)

(v: P0's forward speed [m/s], omega: the yaw rate [rad/s]; a, alpha: their rates, the plan's inputs). Pr, fixed at
r = (r_x, r_y) in the platform frame P, is at

    Pr   = P0 + R(theta) r
    Pr'  = v e + omega J R(theta) r
    Pr'' = a e + v omega J e + alpha J R(theta) r - omega^2 R(theta) r                                  (P2)

(e = (cos theta, sin theta), J the rotation by +90 deg). :class:`PlatformSample` is what a law tracks: Pr's planned
position, velocity and acceleration in W at one instant.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any, NamedTuple

import numpy as np

from mobman._linalg import rk4
from mobman._types import FloatArray
from mobman.se2 import rotate_xy


class PlatformSample(NamedTuple):
    """Pr's planned position [m], velocity [m/s] and acceleration [m/s^2] in W at one instant, each (2,)."""

    position: FloatArray
    velocity: FloatArray
    acceleration: FloatArray


def reference_point_motion(
    pose: tuple[float, float, float], twist: tuple[float, float], rates: tuple[float, float], r_m: FloatArray
) -> PlatformSample:
    """Pr's position, velocity and acceleration (P2) for P0's ``pose`` (x [m], y [m], theta [rad]).

    ``twist``: (v [m/s], omega [rad/s]); ``rates``: (a [m/s^2], alpha [rad/s^2]); ``r_m``: Pr in P [m].
    """
    x, y, theta = pose
    v, omega = twist
    a, alpha = rates
    c, s = math.cos(theta), math.sin(theta)
    wx, wy = rotate_xy(c, s, float(r_m[0]), float(r_m[1]))  # R(theta) r
    jx, jy = -wy, wx  # J R(theta) r
    position = np.array((x + wx, y + wy))
    velocity = np.array((v * c + omega * jx, v * s + omega * jy))
    acceleration = np.array((
        a * c - v * omega * s + alpha * jx - omega**2 * wx,
        a * s + v * omega * c + alpha * jy - omega**2 * wy,
    ))  # fmt: skip
    return PlatformSample(position, velocity, acceleration)


def unicycle_rates(state: Any, controls: Any, ops: Any = math) -> tuple[Any, ...]:
    """(P1): d/dt of P0's state (x, y, theta, v, omega) under the controls (a, alpha), as a tuple.

    ``ops``: where ``cos`` and ``sin`` come from (:mod:`math` for floats; ``casadi`` for the planner's symbols).
    """
    theta, v, omega = state[2], state[3], state[4]
    return (v * ops.cos(theta), v * ops.sin(theta), omega, controls[0], controls[1])


def unicycle_step(
    state: Any, controls: Any, dt_s: float, ops: Any = math, vector: Callable[[tuple[Any, ...]], Any] = np.array
) -> Any:
    """P0's state ``dt_s`` [s] after ``state`` with ``controls`` held: one step of RK4 (:func:`mobman._linalg.rk4`).

    v and omega are exact (their rates are constant); the pose carries RK4's error, O(dt^5) per step. ``ops`` as in
    :func:`unicycle_rates`; ``vector`` makes a column of a tuple (numpy's array, or ``casadi.vertcat`` of it).
    """
    return rk4(lambda z: vector(unicycle_rates(z, controls, ops)), state, dt_s)


def platform_point(state: Any, r_m: FloatArray, ops: Any = math) -> tuple[Any, Any]:
    """P0 + R(theta) r in W: the point fixed at ``r_m`` in P (Pr of P2 for r = Pr) for P0's ``state`` (x, y, theta).

    ``ops`` as in :func:`unicycle_rates`.
    """
    wx, wy = rotate_xy(ops.cos(state[2]), ops.sin(state[2]), float(r_m[0]), float(r_m[1]))
    return state[0] + wx, state[1] + wy
