"""How a run is simulated (:class:`SimulationOptions`) and when a state counts as diverged."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mobman._types import FloatArray
from mobman._validation import finite_float
from mobman.backends.native.model import BACKENDS, Backend
from mobman.errors import InputError, SimulationError

#: A state entry beyond this magnitude [m, rad, m/s, rad/s] counts as divergence: nothing physical
#: in a mobile manipulator gets there, and stopping early keeps overflow out of the log.
DIVERGENCE_BOUND = 1e9


@dataclass(frozen=True)
class SimulationOptions:
    """How a run is simulated.

    Attributes:
        duration_s: simulated time [s] (> 0).
        control_rate_hz: control rate [Hz] (> 0); torques are held between samples.
        substeps: RK4 steps per control period (>= 1).
        log_every: keep one control sample in ``log_every`` (>= 1); the last sample is always kept.
        progress: show a progress bar.
        sigma_warning: a smallest singular value of Phi below this is reported as near-singular
            (the controller's damped least squares starts at 0.01 too).
        backend: who computes the full-mode plant (RK4) and the whole-body law: ``"auto"`` (the
            compiled kernels of :mod:`mobman.backends.native` when they are built, else Python),
            ``"native"`` (build them if needed, fail if impossible) or ``"python"``. Both do the
            same maths (logs agree to ~1e-12); the run's metadata says which one ran. Paper mode
            always uses its closed form.
    """

    duration_s: float = 10.0
    control_rate_hz: float = 1000.0
    substeps: int = 1
    log_every: int = 1
    progress: bool = False
    sigma_warning: float = 1e-2
    backend: Backend = "auto"

    def __post_init__(self) -> None:
        finite_float("duration_s", self.duration_s, positive=True)
        finite_float("control_rate_hz", self.control_rate_hz, positive=True)
        for name in ("substeps", "log_every"):
            value = getattr(self, name)
            if not isinstance(value, (int, np.integer)) or value < 1:
                raise InputError(f"{name} must be an integer >= 1, got {value!r}")
        finite_float("sigma_warning", self.sigma_warning, nonnegative=True)
        if self.backend not in BACKENDS:
            raise InputError(f"backend must be one of {BACKENDS}, got {self.backend!r}")

    @property
    def dt_s(self) -> float:
        """Control period [s]."""
        return 1.0 / self.control_rate_hz

    @property
    def n_steps(self) -> int:
        """Number of control periods."""
        return int(round(self.duration_s * self.control_rate_hz))

    @property
    def n_logged(self) -> int:
        """Rows a log needs (the first sample, one in ``log_every``, and the last)."""
        return self.n_steps // self.log_every + 2


def check_finite(t: float, *arrays: FloatArray) -> None:
    """Raise :class:`SimulationError` when a state entry at time ``t`` [s] is non-finite or beyond
    :data:`DIVERGENCE_BOUND`."""
    for a in arrays:
        if np.abs(a).max() <= DIVERGENCE_BOUND:  # one reduction; False for NaN as well
            continue
        if not np.all(np.isfinite(a)):
            raise SimulationError(f"the simulation diverged: non-finite state at t = {t:.4f} s", time_s=t)
        if np.abs(a).max() > DIVERGENCE_BOUND:
            raise SimulationError(
                f"the simulation diverged: state entry {np.abs(a).max():.3g} beyond {DIVERGENCE_BOUND:g} "
                f"at t = {t:.4f} s",
                time_s=t,
            )
