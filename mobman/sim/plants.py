"""The plants a full-mode loop drives: one small protocol, two families of implementations.

A :class:`Plant` owns the simulated robot's true state. Each control period the loop reads the
truth through :meth:`Plant.state` (only the sensors of :mod:`mobman.sim.sensing` see it, and the
log), applies the actuator torques for one period with :meth:`Plant.step`, and learns whether the
state stayed finite and within :data:`mobman.sim.options.DIVERGENCE_BOUND`.

* :class:`PythonPlant`, :class:`NativePlant`: mobman's own reduced dynamics (eq. 18, Pinocchio's
  M(q) and nonlinear terms projected on S), integrated with RK4 with the torques held; the rolling
  constraints hold exactly, so the platform never slips.
* ``MujocoPlant`` (:mod:`mobman.sim.mujoco`): an independent model of the same robot, built from
  its Pinocchio model and URDF collision shapes, with soft wheel-ground contacts that may slip.

Every state is given in mobman's coordinates: ``coords`` (x, y, heading, then the joint values in
Pinocchio's velocity order, [m, rad]) and ``nu`` (the wheel rates then the arm joint rates,
[rad/s or m/s]).
"""

from __future__ import annotations

from typing import Any, Protocol

import numpy as np

from mobman._types import FloatArray
from mobman.backends.native.model import Backend, NativeModel, native_model
from mobman.core.dynamics import ReducedDynamics
from mobman.errors import SimulationError
from mobman.sim.integrators import integrate_state
from mobman.sim.logs import RowRecorder
from mobman.sim.options import DIVERGENCE_BOUND, check_finite


class Plant(Protocol):
    """What a full-mode loop integrates."""

    #: "python", "native" (mobman's dynamics) or "mujoco".
    backend: str
    #: mobman's model of the simulated robot: its true outputs and the log's velocities use it.
    dynamics: ReducedDynamics

    def reset(self, coords: FloatArray, nu: FloatArray) -> None:
        """Put the robot at ``coords`` moving with ``nu`` (the platform on the ground)."""
        ...

    def state(self) -> tuple[FloatArray, FloatArray]:
        """The true (coords, nu) now (fresh arrays, or arrays the plant no longer writes)."""
        ...

    def base_twist(self) -> FloatArray:
        """The platform's true twist (forward, lateral, yaw rate) in its own frame [m/s, m/s, rad/s].

        Differs from the rolling wheels' ``base_from_wheels @ nu[:2]`` only when the wheels slip.
        """
        ...

    def step(self, tau: FloatArray, dt: float, substeps: int) -> bool:
        """Advance ``dt`` [s] with the actuator torques ``tau`` (order of nu, [N m or N]) held.

        False when the new state is not finite or beyond :data:`DIVERGENCE_BOUND`; a plant that can refuse the
        torques themselves (MuJoCo) returns False then too and says why in an attribute ``failure`` (a string; None
        while its steps succeed), and the loop ends the run with that reason.
        """
        ...

    def configuration(self, coords: FloatArray) -> FloatArray:
        """Pinocchio's q for minimal coordinates ``coords``."""
        ...


class _ExactPlant:
    """The state (coords, nu) as one vector, and the twist of wheels that roll without slipping."""

    backend = "python"

    def __init__(self, dynamics: ReducedDynamics):
        self.dynamics = dynamics
        self._n = dynamics.robot.nv
        self._x: FloatArray = np.zeros(self._n + dynamics.robot.n_nu)
        self._base_from_wheels = dynamics.constraints.base_from_wheels

    def reset(self, coords: FloatArray, nu: FloatArray) -> None:
        self._x = np.concatenate([coords, nu]).astype(float)  # a fresh vector

    def state(self) -> tuple[FloatArray, FloatArray]:
        x = self._x  # replaced, never written in place, by step()
        return x[: self._n], x[self._n :]

    def base_twist(self) -> FloatArray:
        twist: FloatArray = self._base_from_wheels @ self._x[self._n : self._n + 2]
        return twist

    @property
    def vector(self) -> FloatArray:
        """The state as the one vector (coords, nu) that the RK4 integrates."""
        return self._x


class PythonPlant(_ExactPlant):
    """:func:`mobman.sim.integrators.integrate_state` on ``dynamics``."""

    backend = "python"

    def __init__(self, dynamics: ReducedDynamics):
        super().__init__(dynamics)
        self.configuration = dynamics.robot.configuration_unchecked

    def step(self, tau: FloatArray, dt: float, substeps: int) -> bool:
        """:meth:`Plant.step`: ``substeps`` RK4 steps over ``dt`` [s] with ``tau`` held."""
        self._x = new = integrate_state(self.dynamics, self._x, tau, dt, substeps)
        return bool(abs(new).max() <= DIVERGENCE_BOUND)  # False for NaN too


class NativePlant(_ExactPlant):
    """The same RK4 in the compiled kernels (:class:`mobman.backends.native.NativeModel`)."""

    backend = "native"

    def __init__(self, dynamics: ReducedDynamics, model: NativeModel):
        super().__init__(dynamics)
        self.model = model
        self.configuration = model.configuration

    def step(self, tau: FloatArray, dt: float, substeps: int) -> bool:
        """:meth:`Plant.step` in the compiled kernels: ``substeps`` RK4 steps over ``dt`` [s] with ``tau`` held."""
        self._x, bounded = self.model.integrate_bounded(self._x, tau, dt, substeps, DIVERGENCE_BOUND)
        return bool(bounded)


def make_plant(dynamics: ReducedDynamics, backend: Backend) -> PythonPlant | NativePlant:
    """mobman's exact plant for ``backend`` ("auto": compiled when the kernels are built), chosen once."""
    compiled = native_model(dynamics.robot, dynamics.S, backend)
    return PythonPlant(dynamics) if compiled is None else NativePlant(dynamics, compiled)


def _state_labels(robot: Any) -> tuple[list[str], list[str]]:
    """The names of the entries of (coords, nu): "x [m]", ..., "arm_1_joint's position", "the rate of arm_1_joint"."""
    model = robot.model
    names = ["x [m]", "y [m]", "heading [rad]"] + [f"coordinate {i}" for i in range(3, robot.nv)]
    for j in range(2, model.njoints):
        names[model.joints[j].idx_v] = f"{model.names[j]}'s position"
    return names, [f"the rate of {name}" for name in robot.nu_joint_names]


def refused_step(plant: Plant, t: float, dt: float, recorder: RowRecorder, *, logged: bool) -> None:
    """End the run after ``plant`` failed its step from ``t`` over ``dt`` [s]: a SimulationError naming the cause.

    A plant that refused the torques says why (its ``failure``, e.g. MuJoCo's refusal of a NaN, infinite or huge
    torque); the step then applied nothing, so the sample of ``t`` (``logged``: the recorder's last row) is dropped and
    the partial log holds only what the plant applied. Otherwise the state diverged (non-finite, or beyond
    :data:`mobman.sim.options.DIVERGENCE_BOUND`): the error names the entry, its value and the remedies.
    """
    failure = getattr(plant, "failure", None)
    if failure is None:
        check_finite(t + dt, *plant.state(), labels=_state_labels(plant.dynamics.robot), limits_remedy=True)
        failure = "its step failed"  # (the plant said it failed, the state is finite and bounded)
    elif logged:
        recorder.drop_last()
    raise SimulationError(f"at t = {t:.4f} s the {plant.backend} plant stopped the run: {failure}", time_s=t)
