"""The drives' velocity loop: a PI on each joint's rate error, clipped at the efforts, with anti-windup.

A robot that accepts velocity commands (:mod:`mobman.control.velocity`) closes this loop in its
drives, at the control rate 1 / dt:

    e   = nu_cmd - nu                                                   [rad/s] or [m/s]
    I  <- I + e dt, per joint, unless its torque is saturated in the direction of e
    tau = clip(K_v e + K_i I + tau_ff, -tau_max, tau_max)               [N m] or [N]

State: I, the integral of each joint's rate error [rad] or [m] (:attr:`VelocityServo.integral`),
zero after :meth:`VelocityServo.reset`, or K_i^-1 tau_hold when the drives start holding a load (a robot at
rest holds its weight). Anti-windup by conditional integration: a joint whose
unclipped torque K_v e + K_i I + tau_ff (with the integral before this sample) is at or beyond its
limit, with the same sign as e, keeps its integral, so a stalled or saturated joint does not wind
up. tau_ff is an optional feedforward (gravity or the bias S^T h, e.g. from
:meth:`mobman.core.dynamics.ReducedDynamics.inertia_and_bias`), off by default as in a stock drive,
whose integral then carries the gravity load.

Gains from a bandwidth (:class:`ServoOptions`, :meth:`VelocityServo.from_dynamics`): the drives'
controller knows the arm's joint-space inertia H0 = H(q0) = S^T M S at the start posture and scales
the loop by it, K_v = 2 zeta w_s H0 and K_i = w_s^2 H0 (matrices). For H ~ H0, H nu' = tau (the bias
and the change of H with the posture are disturbances the integral rejects) gives, per mode,
H s N = (K_v + K_i / s)(N_cmd - N), so

    N / N_cmd = (2 zeta w_s s + w_s^2) / (s^2 + 2 zeta w_s s + w_s^2)

for every joint: N / N_cmd = (2 zeta w_s s + w_s^2) / (s^2 + 2 zeta w_s s + w_s^2). Its step response is

    n(t) = 1 - exp(-zeta w_s t) (cos(w_d t) - zeta / sqrt(1 - zeta^2) sin(w_d t)),  w_d = w_s sqrt(1 - zeta^2)

for zeta < 1, and n(t) = 1 - (1 - w_s t) exp(-w_s t) for zeta = 1: it overshoots (the zero at
-w_s / (2 zeta)) even when critically damped, by exp(-2) = 13.5 % at t = 2 / w_s.

The discrete loop (torque held over dt, the integral updated before use): with a = 2 zeta w_s dt and
b = (w_s dt)^2, the rate error obeys e_{k+1} = (1 - a) e_k - (b / dt) I_k, I_k = I_{k-1} + dt e_k, whose
characteristic polynomial z^2 - (2 - a - b) z + (1 - a) is stable (Jury) if and only if 0 < a < 2 and
2 a + b < 4: for zeta = 1, w_s dt < 2 (sqrt(2) - 1) = 0.83. Away from q0, each mode of H^-1 H0 of
eigenvalue lambda is that loop with a and b scaled by lambda (:meth:`ServoOptions.stable_at`).

Why not one gain per joint (a decentralized PI on H_jj) by default? Because TIAGo's joints are strongly
coupled (its URDF gives no rotor inertia, which in a geared drive would dominate the diagonal): the
largest eigenvalue of H^-1 diag(H) is 142 at TIAGo's start posture, so one wrist mode runs 142 times
faster than designed and is unstable at 1 kHz; scaling by H0 puts every mode at w_s. With the drives'
armature a (a drive profile, :mod:`mobman.description.drive_profile`) the plant's inertia is
H + diag(a), and one PI per joint (:meth:`VelocityServo.decentralized`, as motor firmware runs it) is
stable: TIAGo's eigenvalue falls to 5.5 with the shipped profile's armatures. The default
w_s = 40 rad/s at 1 kHz has w_s dt = 0.04, twenty times inside that bound; the torque's hold and one sample of
computation delay (1.5 dt) cost 40 * 1.5e-3 rad = 3.4 deg of phase at w_s. At the coordination law's
bandwidth (K_e = 10 1/s) the loop lags by 1.5 deg, so the outer law sees nu ~ nu_cmd; a faster loop
gains the outer law little and asks more of the drives (torque peaks K_v e on a step).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from mobman._types import FloatArray
from mobman._validation import finite_array, finite_float
from mobman.core.dynamics import ReducedDynamics
from mobman.errors import InputError

#: How long the drives take to follow a new command, in units of 1 / w_s (their loop's bandwidth): the critically
#: damped PI loop's step response peaks at 2 / w_s and has settled within 2 % by 5.8 / w_s; the velocity law's
#: clearance rows count 4 / w_s (0.1 s at the default 40 rad/s) of each pair's closing against its headroom. Measured
#: on TIAGo's circle past the cylinder: the arm 33 mm from it (margin 50 mm) without, 44 mm with 2 / w_s, 57 mm
#: with 4 / w_s.
DRIVE_LAG_PERIODS = 4.0


@dataclass(frozen=True)
class ServoOptions:
    """The servo's closed loop per joint (module docstring).

    Attributes:
        bandwidth_rad_s: w_s, the natural frequency of each joint's closed loop [rad/s] (> 0).
        damping_ratio: zeta [1] (> 0).
    """

    bandwidth_rad_s: float = 40.0
    damping_ratio: float = 1.0

    def __post_init__(self) -> None:
        finite_float("bandwidth_rad_s", self.bandwidth_rad_s, positive=True)
        finite_float("damping_ratio", self.damping_ratio, positive=True)

    def step_overshoot(self) -> float:
        """The largest overshoot of the closed loop's step response, max_t n(t) - 1 [1] (module docstring).

        It depends on zeta alone (time scales with 1 / w_s): exp(-2) = 0.135 for zeta = 1, from the loop's zero at
        -w_s / (2 zeta). Evaluated on w_s t in [0, 40] at 20,001 points (the peak of every zeta > 0 lies there; its
        sampling error is below 1e-6 relative).
        """
        zeta = self.damping_ratio
        x = np.linspace(0.0, 40.0, 20001)  # w_s t
        if zeta < 1.0:
            w_d = math.sqrt(1.0 - zeta * zeta)
            n = 1.0 - np.exp(-zeta * x) * (np.cos(w_d * x) - zeta / w_d * np.sin(w_d * x))
        elif zeta == 1.0:
            n = 1.0 - (1.0 - x) * np.exp(-x)
        else:
            w_h = math.sqrt(zeta * zeta - 1.0)
            n = 1.0 - np.exp(-zeta * x) * (np.cosh(w_h * x) - zeta / w_h * np.sinh(w_h * x))
        return max(0.0, float(n.max()) - 1.0)

    def stable_at(self, dt_s: float, coupling: float = 1.0) -> bool:
        """Whether the discrete loop at period ``dt_s`` [s] is stable: 0 < a < 2 and 2 a + b < 4.

        Here a = 2 zeta w_s dt lambda, b = (w_s dt)^2 lambda, for the largest eigenvalue ``coupling`` = lambda of
        H^-1 diag(m) (1: a single joint; module docstring).
        """
        x = self.bandwidth_rad_s * dt_s
        a = 2.0 * self.damping_ratio * x * coupling
        return a < 2.0 and 2.0 * a + x * x * coupling < 4.0


def servo_gains(inertia: ArrayLike, options: ServoOptions) -> tuple[FloatArray, FloatArray]:
    """(K_v, K_i) = (2 zeta w_s H0, w_s^2 H0) for the joint-space inertia ``inertia`` H0, as (n, n) matrices.

    H0: (n, n) SPD, or its diagonal (n,) for independent joints [kg m^2 or kg] (module docstring); K_v in [N m s/rad],
    K_i in [N m/rad].
    """
    h = np.array(inertia, dtype=float)
    h = np.diag(h) if h.ndim == 1 else h
    if h.ndim != 2 or h.shape[0] != h.shape[1] or not np.all(np.isfinite(h)):
        raise InputError(f"inertia must be a finite (n,) or (n, n) array, got shape {h.shape}")
    if not np.allclose(h, h.T) or np.linalg.eigvalsh(h).min() <= 0.0:
        raise InputError("inertia must be symmetric positive definite")
    w, zeta = options.bandwidth_rad_s, options.damping_ratio
    return 2.0 * zeta * w * h, w * w * h


def _positive(name: str, value: ArrayLike, n: int | None, *, infinite: bool = False) -> FloatArray:
    """``value`` as a float vector (of length n), every entry > 0 (and finite unless ``infinite``)."""
    try:
        arr = np.array(value, dtype=float, ndmin=1)
    except (TypeError, ValueError):
        raise InputError(f"{name} must be an array of numbers, got {value!r}") from None
    if arr.ndim != 1 or (n is not None and arr.shape != (n,)):
        raise InputError(f"{name} must have shape ({n if n is not None else 'any'},), got {arr.shape}")
    finite = np.isfinite(arr) | (infinite & (arr == math.inf))
    if not np.all(finite) or not np.all(arr > 0.0):
        raise InputError(f"{name} must be {'> 0' if infinite else 'finite and > 0'} per joint, got {arr}")
    return arr


def _gain(name: str, value: ArrayLike, n: int | None) -> FloatArray:
    """A gain as an (n, n) matrix: a positive vector is its diagonal.

    A matrix must be symmetric positive definite.
    """
    arr = np.array(value, dtype=float)
    if arr.ndim == 1:
        return np.diag(_positive(name, arr, n))
    if arr.ndim != 2 or arr.shape[0] != arr.shape[1] or (n is not None and arr.shape[0] != n):
        raise InputError(f"{name} must be a vector or a square matrix of size {n or 'n'}, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)) or not np.allclose(arr, arr.T) or np.linalg.eigvalsh(arr).min() <= 0.0:
        raise InputError(f"{name} must be finite, symmetric and positive definite")
    return arr


def _diagonals(kv: FloatArray | None, ki: FloatArray | None) -> tuple[FloatArray, FloatArray] | None:
    """(diag K_v, diag K_i) when both gains are given and diagonal (one loop per joint), else None."""
    if kv is None or ki is None:
        return None
    if np.count_nonzero(kv - np.diag(np.diag(kv))) or np.count_nonzero(ki - np.diag(np.diag(ki))):
        return None
    return np.diag(kv).copy(), np.diag(ki).copy()


class VelocityServo:
    """The PI velocity loop of the module docstring; pure maths, no plant.

    Args:
        kv: K_v [N m s/rad] or [N s/m]: a vector of per-joint gains (> 0, finite) or an SPD (n, n) matrix.
        ki: K_i [N m/rad] or [N/m], the same way.
        effort_limits: tau_max per joint [N m] or [N] (> 0, inf for none; e.g. the first array of
            :meth:`mobman.description.limits.JointLimits.arrays`); None: no limits.
        dt_s: the control period [s] (> 0).
    """

    def __init__(self, kv: ArrayLike, ki: ArrayLike, effort_limits: ArrayLike | None = None, dt_s: float = 1e-3):
        self.kv = _gain("kv", kv, None)
        n = self.kv.shape[0]
        self.ki = _gain("ki", ki, n)
        self.effort_limits = (
            np.full(n, math.inf)
            if effort_limits is None
            else _positive("effort_limits", effort_limits, n, infinite=True)
        )
        self.dt_s = finite_float("dt_s", dt_s, positive=True)
        self.integral = np.zeros(n)
        self.options: ServoOptions | None = None  # set by from_dynamics: the bandwidth :meth:`retune` scales by

    @classmethod
    def from_dynamics(
        cls,
        dynamics: ReducedDynamics,
        q0: FloatArray,
        options: ServoOptions | None = None,
        effort_limits: ArrayLike | None = None,
        dt_s: float = 1e-3,
    ) -> VelocityServo:
        """Gains from the bandwidth (:func:`servo_gains`) with H0 = ``dynamics.reduced_inertia(q0)``.

        Raises:
            InputError: the discrete loop would be unstable at ``dt_s`` (:meth:`ServoOptions.stable_at`).
        """
        options = options or ServoOptions()
        dt = finite_float("dt_s", dt_s, positive=True)
        if not options.stable_at(dt):
            raise InputError(
                f"a servo of {options.bandwidth_rad_s} rad/s (zeta {options.damping_ratio}) is unstable at dt = {dt} s"
            )
        kv, ki = servo_gains(dynamics.reduced_inertia(q0), options)
        servo = cls(kv, ki, effort_limits, dt)
        servo.options = options
        return servo

    def retune(self, inertia: FloatArray) -> None:
        """Scale the gains by the joint-space inertia ``inertia`` H(q) now (a servo built by :meth:`from_dynamics`).

        K_v = 2 zeta w_s H, K_i = w_s^2 H: every mode of H^-1 K stays at w_s as the posture moves away from q0 (with
        gains fixed at H0 the modes of H^-1 H0 drift, and on TIAGo's light wrist they leave the stable range within a
        few tenths of a radian). The integral is rescaled with them, I <- K_i,new^-1 K_i,old I, so that its torque
        K_i I, which carries the loads, does not jump.

        Raises:
            InputError: the servo was not built from a bandwidth (:meth:`from_dynamics`).
        """
        if self.options is None:
            raise InputError("only a servo built by VelocityServo.from_dynamics is retuned by its inertia")
        held = self.ki @ self.integral
        self.kv, self.ki = servo_gains(inertia, self.options)
        self.integral = np.asarray(np.linalg.solve(self.ki, held), dtype=float)

    @classmethod
    def decentralized(
        cls,
        dynamics: ReducedDynamics,
        q0: FloatArray,
        armature: ArrayLike,
        options: ServoOptions | None = None,
        effort_limits: ArrayLike | None = None,
        dt_s: float = 1e-3,
    ) -> VelocityServo:
        """One PI per joint, as motor firmware runs it: K_v,j = 2 zeta w_s m_j, K_i,j = w_s^2 m_j.

        m_j = H0_jj + a_j, the joint's own inertia at ``q0`` (H0 = ``dynamics.reduced_inertia(q0)``) plus its drive's
        armature a_j (reflected rotor inertia, ``armature``, (n,) [kg m^2 or kg]; the plant's joint-space inertia is
        then H + diag(a)). Each joint's loop sees the others' motion as a disturbance; the modes of
        (H0 + diag(a))^-1 diag(m) run faster than designed by up to their largest eigenvalue lambda (module
        docstring), which the armature brings towards 1 (TIAGo: 142 without, 5.5 with the drives of
        :func:`mobman.description.drive_profile.tiago_drive_profile`).

        Raises:
            InputError: ``armature`` is not (n,) finite and >= 0, or the loop would be unstable at ``dt_s`` with that
                coupling (:meth:`ServoOptions.stable_at`).
        """
        options = options or ServoOptions()
        dt = finite_float("dt_s", dt_s, positive=True)
        h = dynamics.reduced_inertia(q0)
        a = finite_array("armature", armature, (h.shape[0],))
        if np.any(a < 0.0):
            raise InputError(f"armature must be >= 0 per joint, got {a}")
        plant = h + np.diag(a)
        diagonal = np.diag(plant).copy()
        coupling = float(np.linalg.eigvals(np.linalg.solve(plant, np.diag(diagonal))).real.max())
        if not options.stable_at(dt, coupling):
            raise InputError(
                f"one PI per joint at {options.bandwidth_rad_s} rad/s is unstable at dt = {dt} s: the joints' "
                f"coupling speeds one mode up {coupling:.1f} times (the largest eigenvalue of (H + A)^-1 diag(H + A), "
                "A = diag(a)); more armature, a lower bandwidth or a shorter period would do"
            )
        kv, ki = servo_gains(diagonal, options)  # diagonal matrices: one loop per joint
        return cls(kv, ki, effort_limits, dt)

    def reset(self, holding: ArrayLike | None = None) -> None:
        """Zero the integral of the rate errors, or set it to hold the torques ``holding`` [N m or N], (n,).

        With ``holding`` (e.g. the gravity load S^T g(q0) of the robot at rest), I = K_i^-1 tau_hold: the drives start
        as a robot at rest has them, holding its weight, and not from a sag that the integral catches up with.
        """
        n = self.kv.shape[0]
        if holding is None:
            self.integral = np.zeros(n)
        else:
            self.integral = np.asarray(np.linalg.solve(self.ki, finite_array("holding", holding, (n,))), dtype=float)

    def torque(self, nu_cmd: ArrayLike, nu: ArrayLike, feedforward: ArrayLike | None = None) -> FloatArray:
        """tau for the commanded and measured joint rates (module docstring), advancing the integral by dt.

        Args:
            nu_cmd: commanded rates [rad/s] or [m/s], (n,).
            nu: measured rates, (n,).
            feedforward: tau_ff [N m] or [N], (n,), added before the clip; None: none.
        """
        n = self.kv.shape[0]
        cmd, seen = np.asarray(nu_cmd, dtype=float), np.asarray(nu, dtype=float)
        e = cmd - seen  # the inner-loop path; the checks below only name what was wrong
        if cmd.shape != (n,) or seen.shape != (n,) or not np.isfinite(e).all():
            e = finite_array("nu_cmd", nu_cmd, (n,)) - finite_array("nu", nu, (n,))
        ff = 0.0 if feedforward is None else finite_array("feedforward", feedforward, (n,))
        lim = self.effort_limits
        diagonal = self._diagonal
        if diagonal is not None:  # one loop per joint: the products are elementwise (a third of the time)
            kv_d, ki_d = diagonal
            ki_integral, kv_e = ki_d * self.integral, kv_d * e
        else:
            ki_integral, kv_e = self.ki @ self.integral, self.kv @ e
        before = kv_e + ki_integral + ff
        wound = ((before >= lim) & (e > 0.0)) | ((before <= -lim) & (e < 0.0))
        if wound.any():
            self.integral = np.where(wound, self.integral, self.integral + self.dt_s * e)
            ki_integral = ki_d * self.integral if diagonal is not None else self.ki @ self.integral
        else:
            self.integral = self.integral + self.dt_s * e
            ki_integral = ki_integral + self.dt_s * (ki_d * e if diagonal is not None else self.ki @ e)
        tau: FloatArray = np.minimum(np.maximum(kv_e + ki_integral + ff, -lim), lim)  # np.clip, 3 us faster
        return tau

    @property
    def kv(self) -> FloatArray:
        """K_v, (n, n) [N m s/rad or N s/m]."""
        return self._kv

    @kv.setter
    def kv(self, value: FloatArray) -> None:
        self._kv = value
        self._diagonal = _diagonals(value, getattr(self, "_ki", None))

    @property
    def ki(self) -> FloatArray:
        """K_i, (n, n) [N m/rad or N/m]."""
        return self._ki

    @ki.setter
    def ki(self, value: FloatArray) -> None:
        self._ki = value
        self._diagonal = _diagonals(getattr(self, "_kv", None), value)
