"""Integration of the reduced dynamics: classical fourth-order Runge-Kutta in minimal coordinates.

The state is (coords, nu): minimal coordinates (see :mod:`mobman.core.model`) and
the independent velocities. Its rate is

    coords' = T(coords) S nu,    nu' = f2 + H^-1 tau       (seed eq. 16)

with T turning the root's platform-frame velocity into world-frame rates.
Both live in a vector space (angles are not wrapped), so the classical RK4
scheme keeps its fourth order; the local error per step is O(dt^5). The torque
is held constant over a step (zero-order hold of the control law).
"""

from __future__ import annotations

import math

import numpy as np

from mobman._linalg import rk4
from mobman._types import FloatArray
from mobman.core.dynamics import ReducedDynamics
from mobman.se2 import rotate_xy


def state_rate(
    dynamics: ReducedDynamics, coords: FloatArray, nu: FloatArray, tau: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """(coords', nu') at a state for held torques ``tau``."""
    robot = dynamics.robot
    q = robot.configuration_unchecked(coords)
    v = dynamics.S @ nu
    return robot.coordinate_rates(coords, v), dynamics.acceleration(q, nu, tau)


def rk4_step(
    dynamics: ReducedDynamics, coords: FloatArray, nu: FloatArray, tau: FloatArray, dt: float
) -> tuple[FloatArray, FloatArray]:
    """One classical RK4 step of length ``dt`` [s] with ``tau`` held."""
    n = len(coords)
    x = _stacked_rk4(dynamics, np.concatenate([coords, nu]), tau, dt, n)
    return x[:n], x[n:]


def _stacked_rate(dynamics: ReducedDynamics, x: FloatArray, tau: FloatArray, n: int) -> FloatArray:
    """(coords', nu') of the stacked state x = (coords, nu), as :func:`state_rate`."""
    v = dynamics.S.dot(x[n:])
    rate = np.empty_like(x)
    rate[:n] = v
    phi = float(x[2])
    rate[0], rate[1] = rotate_xy(math.cos(phi), math.sin(phi), float(v[0]), float(v[1]))
    rate[n:] = dynamics.acceleration_at(dynamics.robot.configuration_unchecked(x[:n]), v, tau)
    return rate


def _stacked_rk4(dynamics: ReducedDynamics, x: FloatArray, tau: FloatArray, dt: float, n: int) -> FloatArray:
    """RK4 on the stacked state (one array operation per stage instead of one per part)."""
    return rk4(lambda xs: _stacked_rate(dynamics, xs, tau, n), x, dt)


def integrate(
    dynamics: ReducedDynamics,
    coords: FloatArray,
    nu: FloatArray,
    tau: FloatArray,
    dt: float,
    substeps: int = 1,
) -> tuple[FloatArray, FloatArray]:
    """Advance the state by ``dt`` [s] in ``substeps`` RK4 steps, ``tau`` held."""
    n = len(coords)
    x = integrate_state(
        dynamics, np.concatenate([np.asarray(coords, dtype=float), np.asarray(nu, dtype=float)]), tau, dt, substeps
    )
    return x[:n], x[n:]


def integrate_state(
    dynamics: ReducedDynamics, x: FloatArray, tau: FloatArray, dt: float, substeps: int = 1
) -> FloatArray:
    """:func:`integrate` for the state as one vector x = (coords, nu) (no splitting and joining per step)."""
    h = dt / substeps
    n = dynamics.robot.nv
    for _ in range(substeps):
        x = _stacked_rk4(dynamics, x, tau, h, n)
    return x
