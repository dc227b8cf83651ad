"""The full-mode plant: mobman's reduced dynamics integrated with RK4, in Python or compiled.

A :class:`Plant` advances the state x = (coords, nu) over one control period with the torques
held, and says whether the new state stayed finite and within
:data:`mobman.sim.options.DIVERGENCE_BOUND`.
"""

from __future__ import annotations

from typing import Protocol

from mobman._types import FloatArray
from mobman.backends.native.model import Backend, NativeModel, native_model
from mobman.core.dynamics import ReducedDynamics
from mobman.sim.integrators import integrate_state
from mobman.sim.options import DIVERGENCE_BOUND


class Plant(Protocol):
    """What a full-mode loop integrates."""

    #: "python" or "native".
    backend: str
    dynamics: ReducedDynamics

    def step(self, x: FloatArray, tau: FloatArray, dt: float, substeps: int) -> tuple[FloatArray, bool]:
        """The state after ``dt`` [s] in ``substeps`` RK4 steps with ``tau`` held, and whether it is bounded."""
        ...

    def configuration(self, coords: FloatArray) -> FloatArray:
        """q for minimal coordinates ``coords``."""
        ...


class PythonPlant:
    """:func:`mobman.sim.integrators.integrate_state` on ``dynamics``."""

    backend = "python"

    def __init__(self, dynamics: ReducedDynamics):
        self.dynamics = dynamics
        self.configuration = dynamics.robot.configuration_unchecked

    def step(self, x: FloatArray, tau: FloatArray, dt: float, substeps: int) -> tuple[FloatArray, bool]:
        new = integrate_state(self.dynamics, x, tau, dt, substeps)
        return new, bool(abs(new).max() <= DIVERGENCE_BOUND)  # False for NaN too


class NativePlant:
    """The same RK4 in the compiled kernels (:class:`mobman.backends.native.NativeModel`)."""

    backend = "native"

    def __init__(self, dynamics: ReducedDynamics, native: NativeModel):
        self.dynamics = dynamics
        self.native = native
        self.configuration = native.configuration

    def step(self, x: FloatArray, tau: FloatArray, dt: float, substeps: int) -> tuple[FloatArray, bool]:
        return self.native.integrate_bounded(x, tau, dt, substeps, DIVERGENCE_BOUND)


def make_plant(dynamics: ReducedDynamics, backend: Backend) -> PythonPlant | NativePlant:
    """The plant for ``backend`` ("auto": compiled when the kernels are built)."""
    native = native_model(dynamics.robot, dynamics.S, backend)
    return PythonPlant(dynamics) if native is None else NativePlant(dynamics, native)
