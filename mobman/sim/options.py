"""How a run is simulated (:class:`SimulationOptions`), when a state counts as diverged, and a failed run's rate hint.

The hint: which control rate the gains of a failed run need (:func:`add_rate_hint`, applied by
:meth:`mobman.sim.runner.Simulation.run`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from mobman._types import FloatArray
from mobman._validation import finite_float
from mobman.backends.native.model import BACKENDS, Backend
from mobman.control.gains import Gains
from mobman.control.whole_body import CoordinationGains
from mobman.errors import InputError, SimulationError

#: A state entry beyond this magnitude [m, rad, m/s, rad/s] counts as divergence: nothing physical
#: in a mobile manipulator gets there, and stopping early keeps overflow out of the log.
DIVERGENCE_BOUND = 1e9
#: The default tracking tolerance of a run's verdict (:attr:`SimulationOptions.tracking_tolerance_m`): the end
#: effector farther than this from its path after the transient has lost it [m] (the paths are metres long; a run
#: that tracks is within millimetres).
TRACKING_TOLERANCE_M = 0.05
#: A failed run is told to try this multiple of :func:`min_stable_rate_hz` of its gains (rounded up): at twice
#: the bound the held-input error dynamics of Kp = 100, Kd = 20 have their poles at |z| <= 0.7.
RATE_MARGIN = 2.0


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
            same maths (logs agree to ~1e-12); the run's record says which one ran. Paper mode
            always uses its closed form.
        tracking_tolerance_m: a full-mode run's end effector farther than this from its path after the transient
            has not delivered its task [m] (> 0; :func:`mobman.sim.verdict.run_verdict`).
    """

    duration_s: float = 10.0
    control_rate_hz: float = 1000.0
    substeps: int = 1
    log_every: int = 1
    progress: bool = False
    sigma_warning: float = 1e-2
    backend: Backend = "auto"
    tracking_tolerance_m: float = TRACKING_TOLERANCE_M

    def __post_init__(self) -> None:
        finite_float("duration_s", self.duration_s, positive=True)
        finite_float("control_rate_hz", self.control_rate_hz, positive=True)
        if self.duration_s * self.control_rate_hz < 1.0 - 1e-9:
            raise InputError(
                f"a run of {self.duration_s:g} s is shorter than one control period ({1.0 / self.control_rate_hz:g} s "
                "at the control rate): lengthen {duration_s} or raise {control_rate_hz}",
                options={"duration_s": None, "control_rate_hz": None},
            )
        for name in ("substeps", "log_every"):
            value = getattr(self, name)
            if not isinstance(value, (int, np.integer)) or value < 1:
                raise InputError(f"{name} must be an integer >= 1, got {value!r}")
        finite_float("sigma_warning", self.sigma_warning, nonnegative=True)
        finite_float("tracking_tolerance_m", self.tracking_tolerance_m, positive=True)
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


def check_finite(
    t: float, *arrays: FloatArray, labels: Sequence[Sequence[str]] | None = None, limits_remedy: bool = False
) -> None:
    """Raise :class:`SimulationError` when a state entry at time ``t`` [s] is non-finite or beyond the bound.

    The bound is :data:`DIVERGENCE_BOUND`. The error names the first such entry (by ``labels``, one sequence of names
    per array; else its index) and its value, and the remedies: a lower speed or a higher control rate, and with
    ``limits_remedy`` the robot's limits.
    """
    for k, a in enumerate(arrays):
        if np.abs(a).max() <= DIVERGENCE_BOUND:  # one reduction; False for NaN as well
            continue
        bad = ~np.isfinite(a) | (np.abs(a) > DIVERGENCE_BOUND)
        if not bad.any():
            continue
        i = int(np.argmax(bad))
        entry = labels[k][i] if labels is not None else f"state entry {i}"
        remedy = "run it under its limits ({limits}), lower {speed_m_s}" if limits_remedy else "lower {speed_m_s}"
        raise SimulationError(
            f"the simulation diverged at t = {t:.4f} s: {entry} was {float(a[i]):.3g} (beyond {DIVERGENCE_BOUND:g}, or "
            f"not finite): the motion asked is beyond what the robot can follow; {remedy} or raise {{control_rate_hz}}",
            time_s=t, options={"limits": "urdf", "speed_m_s": None, "control_rate_hz": None},
        )  # fmt: skip


def min_stable_rate_hz(kp: ArrayLike, kd: ArrayLike) -> float:
    """The lowest control rate [Hz] at which the error dynamics e'' = -Kp e - Kd e' stay stable with the input held.

    The input is held over each control period, as the loops hold their torques.

    One period T maps (e, e') to A(T) (e, e'), A(T) = [[I - Kp T^2 / 2, T I - Kd T^2 / 2], [-Kp T, I - Kd T]];
    the rate is 1 / T for the largest T at which the spectral radius of A(T) is at most 1 (found by bisection).
    For scalar gains that is max(Kd / 2, Kp / (2 Kd)): 10 Hz for Kp = 100 [1/s^2], Kd = 20 [1/s], 2 Hz for
    Kp = Kd = 4. ``kp``, ``kd``: scalars, one per output, or matrices. Returns inf when no rate makes the held
    dynamics stable (Kd = 0 with Kp > 0), 0 when every rate does (no gain).
    """
    p, d = (np.atleast_1d(np.asarray(g, dtype=float)) for g in (kp, kd))
    n = max(p.shape[0], d.shape[0])
    kp_m, kd_m = (g if g.ndim == 2 else np.diag(np.broadcast_to(g, (n,))) for g in (p, d))
    eye = np.eye(n)

    def stable(t: float) -> bool:
        a = np.block([[eye - kp_m * t * t / 2.0, t * eye - kd_m * t * t / 2.0], [-kp_m * t, eye - kd_m * t]])
        return bool(np.abs(np.linalg.eigvals(a)).max() <= 1.0 + 1e-12)

    modes = np.linalg.eigvals(np.block([[0.0 * eye, eye], [-kp_m, -kd_m]]))  # e'' = -Kp e - Kd e', not held
    undamped = (np.abs(modes.real) <= 1e-12) & (np.abs(modes.imag) > 1e-12)
    if np.any(modes.real > 1e-12) or np.any(undamped) or not stable(1e-6):
        return math.inf
    lo, hi = 1e-6, 1.0
    while stable(hi):
        if hi > 1e6:
            return 0.0
        lo, hi = hi, 2.0 * hi
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if stable(mid) else (lo, mid)
    return 1.0 / lo


def gain_pairs(gains: Gains | CoordinationGains) -> dict[str, tuple[Any, Any]]:
    """The (Kp, Kd) pairs of a run's gains, by name.

    ``""`` for the paper law's :class:`Gains`; for :class:`CoordinationGains` ``"end_effector"``, ``"reference_point"``
    and ``"posture"``.
    """
    if isinstance(gains, Gains):
        return {"": (gains.kp, gains.kd)}
    return {
        "end_effector": (gains.end_effector.kp, gains.end_effector.kd),
        "reference_point": (gains.reference_point.kp, gains.reference_point.kd),
        "posture": (gains.posture_kp, gains.posture_kd),
    }


def add_rate_hint(error: SimulationError) -> None:
    """Add to a failed run's error the control rate its gains need, when the run ran too slowly for them.

    Too slowly: below :data:`RATE_MARGIN` times :func:`min_stable_rate_hz` of its most demanding gains (read from the
    record of ``error.partial_result``, :class:`mobman.sim.record.RunInfo`: its control rate [Hz] and gains). Other
    errors are left as they are.
    """
    info = getattr(error.partial_result, "info", None)
    if info is None:
        return
    rate, gains = info.options.control_rate_hz, info.gains
    bounds = {n: (min_stable_rate_hz(kp, kd), kp, kd) for n, (kp, kd) in gain_pairs(gains).items()}
    bounds = {n: b for n, b in bounds.items() if math.isfinite(b[0])}
    if not bounds:
        return
    name, (bound, kp, kd) = max(bounds.items(), key=lambda item: item[1][0])
    suggested = math.ceil(RATE_MARGIN * bound - 1e-6)  # the bisection's last digits do not round up
    if rate >= suggested:
        return
    which = f"the {name.replace('_', '-')} gains" if name else "the gains"
    error.add_hint(
        f"at {rate:g} Hz each torque is held for {1.0 / rate:.3g} s, and with torques held {which} "
        f"(Kp = {_gain_text(kp)}, Kd = {_gain_text(kd)}) are stable only above {bound:.3g} Hz: "
        "try {control_rate_hz} or higher",
        options={"control_rate_hz": str(suggested)},
    )


def _gain_text(gain: Any) -> str:
    array = np.asarray(gain, dtype=float)
    return f"{float(array):g}" if array.ndim == 0 else str(np.round(array, 4).tolist())
