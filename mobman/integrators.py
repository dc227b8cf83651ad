"""Integration of the reduced dynamics: classical fourth-order Runge-Kutta in minimal coordinates.

The state is (coords, nu): minimal coordinates (see :mod:`mobman.model`) and
the independent velocities. Its rate is

    coords' = T(coords) S nu,    nu' = f2 + H^-1 tau       (seed eq. 16)

with T turning the root's platform-frame velocity into world-frame rates.
Both live in a vector space (angles are not wrapped), so the classical RK4
scheme keeps its fourth order; the local error per step is O(dt^5). The torque
is held constant over a step (zero-order hold of the control law).
"""

from __future__ import annotations

import numpy as np

from mobman.dynamics import ReducedDynamics
from mobman.model import FloatArray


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
    k1c, k1n = state_rate(dynamics, coords, nu, tau)
    k2c, k2n = state_rate(dynamics, coords + 0.5 * dt * k1c, nu + 0.5 * dt * k1n, tau)
    k3c, k3n = state_rate(dynamics, coords + 0.5 * dt * k2c, nu + 0.5 * dt * k2n, tau)
    k4c, k4n = state_rate(dynamics, coords + dt * k3c, nu + dt * k3n, tau)
    return (
        coords + (dt / 6.0) * (k1c + 2.0 * k2c + 2.0 * k3c + k4c),
        nu + (dt / 6.0) * (k1n + 2.0 * k2n + 2.0 * k3n + k4n),
    )


def integrate(
    dynamics: ReducedDynamics,
    coords: FloatArray,
    nu: FloatArray,
    tau: FloatArray,
    dt: float,
    substeps: int = 1,
) -> tuple[FloatArray, FloatArray]:
    """Advance the state by ``dt`` [s] in ``substeps`` RK4 steps, ``tau`` held."""
    h = dt / substeps
    c, n = np.asarray(coords, dtype=float), np.asarray(nu, dtype=float)
    for _ in range(substeps):
        c, n = rk4_step(dynamics, c, n, tau, h)
    return c, n
