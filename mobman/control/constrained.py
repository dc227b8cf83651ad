"""The whole-body law under hard limits: the input closest to what the decoupling-matrix law asks.

The unconstrained law (:class:`mobman.control.whole_body.WholeBodyController`) gives u* with
Phi u* = w, the commanded output accelerations less Phidot nu (eq. 22). Under limits the law
takes instead, each control period, the solution of the quadratic program

    min_u   W_e |Phi_e (u - u*)|^2 + W_r |Phi_r (u - u*)|^2 + W_u |u - u*|^2
    s.t.    -tau_max <= H u + S^T h <= tau_max                          effort (eq. 18)
            -(1 - m) nud_max <= nu + u T <= (1 - m) nud_max             rates (T, m: options)
            u_j <= k^2 (q_max - q_j) - 2 k qd_j,  and the same at q_min   positions (barrier)
            |v_P0 + a_P0(u) dt| <= v_max,  |a_P0(u)| <= a_max, and for the yaw   platform (optional)
            J_d S u >= -c - 2 k d' - k^2 (d - d_m)                                clearances (optional, C1 of
                                                                                  mobman.control.clearance)

Phi_e, Phi_r are the end effector's and Pr's rows of Phi, so Phi_e (u - u*) is the part of the
end effector's commanded acceleration that is not delivered [m/s^2]. The weights W_e >> W_r >> W_u
(default 1e6, 1e3, 1) order the tasks: the end effector first, Pr second, the posture and
least-norm choice of u* last. A task is relaxed only where the limits leave no other choice, and
the lower-priority one first.

When u* satisfies every row it is the unique minimizer (objective 0), and it is returned as it
is: the closed loop keeps the linear error dynamics e'' + Kd e' + Kp e = 0 of eq. (23).

Position limits enter as a second-order barrier on h = q_max - q >= 0 (and q - q_min): the row
h'' + 2 k h' + k^2 h >= 0 keeps h >= 0 for a joint that does not approach its limit faster than
k h. Effort rows are hard: with H positive definite they can always be met. Rate, position,
platform and clearance rows are hard when they can be met together with the efforts; otherwise
the rate, position and platform rows become soft (DAQP's soft constraints) first, then the
clearance rows too, and the violation is reported.

The QP is solved by DAQP (a dual active-set solver: exact at the solution, about 10 us for the
10 inputs of TIAGo).

For speed, :class:`LimitedInput` keeps its constant matrices and its work arrays from one call to
the next (the arithmetic is the same as written out above, operation by operation); one object
therefore serves one control loop at a time. On the compiled kernels (:class:`LimitedKernel`) the
bounds, the tests of u* and the QP's rows are computed there, and only DAQP's solve stays in Python.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, NamedTuple, Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray

from mobman._types import FloatArray, IntArray
from mobman._validation import finite_float
from mobman.control.clearance import ClearanceOptions, ClearanceRows, detour_radius_m, pr_detour, rows_source
from mobman.control.gains import commanded_acceleration, compact_gain
from mobman.control.linearizing import ControlOutput
from mobman.control.whole_body import WholeBodyController, WholeBodyKernel
from mobman.core.distances.model import DistanceModel
from mobman.core.distances.shapes import ObstacleLike
from mobman.core.model import MobileManipulator
from mobman.core.outputs import OutputState
from mobman.description.limits import RobotLimits
from mobman.errors import InputError, MobmanError
from mobman.paths import PathSample

#: DAQP's constraint senses and exit flags (1: optimal; 2: optimal with soft rows violated).
_SOFT = 8
_OPTIMAL, _SOFT_OPTIMAL = 1, 2


@dataclass(frozen=True)
class LimitOptions:
    """How the limits enter the QP of the module docstring.

    Attributes:
        end_effector_weight: W_e [s^4/m^2].
        reference_point_weight: W_r [s^4/m^2].
        input_weight: W_u on u - u* [s^4/rad^2].
        position_rate: k of the position barrier [1/s] (> 0).
        rate_horizon_s: T of the rate rows [s]: a rate may approach its limit no faster than with the time
            constant T (a first-order barrier; a rate at the limit then needs no braking beyond what holds it
            there). At least the control period.
        rate_margin: m, the share of each rate limit kept free [1]: the torques are held over a control
            period while the acceleration drifts with the state (up to 1.4e-3 rad/s per period for TIAGo's
            wrist on the wiggle path), so the rows aim below the limit.
        position_margin: how far inside each position limit the barrier aims [rad or m]: the torques are
            held over a control period, so a joint braking on its barrier may pass the barrier's h = 0 by
            the discretization's O(dt^2) (0.4 um for TIAGo's torso at 1 kHz on the figure-eight).
        tolerance: a row counts as met when it is violated by at most this (relative to its bound, or
            absolute below 1) [1].
    """

    end_effector_weight: float = 1e6
    reference_point_weight: float = 1e3
    input_weight: float = 1.0
    position_rate: float = 20.0
    rate_horizon_s: float = 0.005
    rate_margin: float = 0.02
    position_margin: float = 1e-5
    tolerance: float = 1e-9

    def __post_init__(self) -> None:
        margin = finite_float("rate_margin", self.rate_margin, nonnegative=True)
        if margin >= 1.0:
            raise InputError(f"rate_margin must be < 1, got {margin}")
        finite_float("position_margin", self.position_margin, nonnegative=True)
        names = ("end_effector_weight", "reference_point_weight", "input_weight", "position_rate", "rate_horizon_s")
        for name in (*names, "tolerance"):
            finite_float(name, getattr(self, name), positive=True)


class Relaxation(NamedTuple):
    """What the limits changed at one sample.

    Attributes:
        limited: whether u* broke a limit or a clearance row (the QP then chose u), or Pr's target was moved
            round an obstacle (:mod:`mobman.control.clearance`, C3).
        end_effector_m_s2: |Phi_e (u - u*)|, the end effector's commanded acceleration not delivered [m/s^2].
        reference_point_m_s2: |Phi_r (u - u*)|, the same for Pr [m/s^2].
        soft_violation: the largest violation of a rate, position, platform or clearance row that could not be
            met together with the efforts, in the row's unit per second (0 when every row holds).
        clearance_rows: how many clearance rows (:mod:`mobman.control.clearance`) bind at u (0 without them).
        detour_m: |delta|, how far Pr's target was moved out of the grown obstacles (C3 of
            :mod:`mobman.control.clearance`) [m].
    """

    limited: bool
    end_effector_m_s2: float
    reference_point_m_s2: float
    soft_violation: float
    clearance_rows: int = 0
    detour_m: float = 0.0


_FREE = Relaxation(False, 0.0, 0.0, 0.0, 0, 0.0)


def _selector(rows: IntArray) -> slice | IntArray:
    """``rows`` as a slice where they are consecutive (a view instead of a copy), else the index array."""
    if len(rows) and np.array_equal(rows, np.arange(rows[0], rows[0] + len(rows))):
        return slice(int(rows[0]), int(rows[0]) + len(rows))
    return rows


@runtime_checkable
class LimitedKernel(WholeBodyKernel, Protocol):
    """A faster evaluation of the limited law (the compiled kernels satisfy it): the whole law on Pr's target
    moved round obstacles (C3 of :mod:`mobman.control.clearance`), H, and :meth:`LimitedInput.apply` around its
    QP solve (``limited_qp``: an object with ``free``, ``assemble`` and ``finish``, built from the constants of
    :meth:`LimitedInput.compiled_constants`)."""

    def detour(self, obstacles: Sequence[ObstacleLike], radius_m: float) -> Any: ...

    def whole_body_detoured(
        self,
        q: FloatArray,
        nu: FloatArray,
        coords: FloatArray,
        position: FloatArray,
        velocity: FloatArray,
        acceleration: FloatArray,
        detour: Any | None,
    ) -> tuple[tuple[FloatArray, FloatArray, FloatArray, tuple[FloatArray, ...], float, bool], float]: ...

    def reduced_inertia(self, q: FloatArray) -> FloatArray: ...

    def limited_qp(self, constants: dict[str, Any]) -> Any: ...


class LimitedInput:
    """The QP of the module docstring for one robot and its limits.

    Args:
        robot: the robot (nu = wheels, then arm joints).
        limits: its limits (:func:`mobman.description.limits.urdf_limits`).
        base_from_wheels: G, the platform-frame (forward, lateral, yaw) rates per wheel rate, (3, 2).
        dt_s: control period [s]: rates are held within their limits over the next period.
        ee_dims: end-effector rows of Phi (2 or 3); Pr's 2 rows follow.
        options: weights and the barrier rate.
        native: a faster evaluation (:class:`LimitedKernel`, the compiled kernels): :meth:`apply` then runs there
            but for the QP solve, the same rows, bounds and tests.
    """

    def __init__(
        self,
        robot: MobileManipulator,
        limits: RobotLimits,
        base_from_wheels: FloatArray,
        *,
        dt_s: float,
        ee_dims: int,
        options: LimitOptions | None = None,
        native: LimitedKernel | None = None,
    ):
        try:
            import daqp  # the QP solver; a dependency of mobman
        except ImportError:
            raise MobmanError("the limited law needs the QP solver DAQP: pip install daqp") from None
        self._solve = daqp.solve
        nu_names = robot.nu_joint_names
        if tuple(limits.joints.joint_names) != nu_names:
            raise InputError(
                f"the limits are for joints {list(limits.joints.joint_names)}, the robot's nu is {list(nu_names)}"
            )
        self.limits = limits
        self.options = options or LimitOptions()
        self.dt_s = finite_float("dt_s", dt_s, positive=True)
        self.dims = ee_dims
        n = robot.n_nu
        effort, velocity, lower, upper = limits.joints.arrays()
        self._effort_rows = np.flatnonzero(np.isfinite(effort))
        self._effort = effort[self._effort_rows]
        self._rate_rows = np.flatnonzero(np.isfinite(velocity))
        self._rate = (1.0 - self.options.rate_margin) * velocity[self._rate_rows]
        self._upper_rows = np.flatnonzero(np.isfinite(upper))
        self._lower_rows = np.flatnonzero(np.isfinite(lower))
        margin = self.options.position_margin
        self._upper, self._lower = upper[self._upper_rows] - margin, lower[self._lower_rows] + margin
        # where the joints of nu sit in the minimal coordinates (wheels have no position limit)
        self._coord_index = np.asarray(robot.nu_v_indices, dtype=int)
        self._platform_rows, self._platform_kind, self._platform_bound = _platform_rows(
            limits, np.asarray(base_from_wheels, dtype=float), np.asarray(robot.drive.axle_midpoint_m), n
        )
        eye = np.eye(n)
        self._soft_matrix = np.vstack(
            [eye[self._rate_rows], eye[self._upper_rows], eye[self._lower_rows], self._platform_rows]
        )
        self._n_rate, self._n_upper, self._n_lower = len(self._rate_rows), len(self._upper_rows), len(self._lower_rows)
        self._prepare(n)
        self._no_rows, self._no_lower = np.zeros((0, n)), np.zeros(0)
        self._compiled: Any = None if native is None else native.limited_qp(self.compiled_constants(robot.nv))

    def _prepare(self, n: int) -> None:
        """Constants and work arrays of :meth:`apply` (fixed by the limits and the options)."""
        o = self.options
        ne, nr, nup, nlo = len(self._effort_rows), self._n_rate, self._n_upper, self._n_lower
        ns = len(self._soft_matrix)
        self._ne = ne
        self._effort_sel = _selector(self._effort_rows)
        self._rate_sel = _selector(self._rate_rows)
        self._upper_sel, self._lower_sel = _selector(self._upper_rows), _selector(self._lower_rows)
        self._upper_coords = _selector(self._coord_index[self._upper_rows])
        self._lower_coords = _selector(self._coord_index[self._lower_rows])
        self._neg_effort = -self._effort
        self._neg_rate = -self._rate
        self._horizon = max(self.dt_s, o.rate_horizon_s)
        k = o.position_rate
        self._k_squared, self._two_k = k * k, 2.0 * k
        self._speed_rows = self._platform_kind == 0
        # [effort rows; soft rows] of every row at once: their bounds (row 0 lower, row 1 upper), the values
        # at u*, and the tolerance of each side (-tol below, +tol above)
        self._bounds = b = np.empty((2, ne + ns))
        b[0, :ne], b[1, :ne] = self._neg_effort, self._effort
        up, low, plat = ne + nr, ne + nr + nup, ne + nr + nup + nlo  # where the soft rows' kinds start
        b[0, up:low] = -np.inf  # upper position rows: no lower bound
        b[1, low:plat] = np.inf  # lower position rows: no upper bound
        self._soft_lo, self._soft_hi = b[0, ne:], b[1, ne:]
        # views of the bounds that change with the state
        self._rate_lo, self._rate_hi = b[0, ne:up], b[1, ne:up]
        self._upper_bounds, self._lower_bounds = b[1, up:low], b[0, low:plat]
        self._platform_lo, self._platform_hi = b[0, plat:], b[1, plat:]
        speed, bound, dt = self._speed_rows, self._platform_bound, self.dt_s
        self._platform_rate = np.where(speed, 1.0 / dt, 0.0)  # the platform bounds' change per unit of the row now
        self._platform_hi_at_rest = np.where(speed, bound / dt, bound)
        self._platform_lo_at_rest = -self._platform_hi_at_rest
        self._values = np.empty(ne + ns)
        self._slack = np.empty((2, ne + ns))
        self._excess = np.empty((2, ne + ns))  # (lo - values; values - hi)
        self._signed_tolerance = np.array([[-o.tolerance], [o.tolerance]])
        # the QP: constant input term of the Hessian, its rows [H_effort; soft; clearance] below, zero gradient
        self._input_term = 2.0 * o.input_weight * np.eye(n)
        weights = [o.end_effector_weight] * self.dims + [o.reference_point_weight] * 2
        self._task_weights = 2.0 * np.array(weights)
        # the QP's rows (A, lower, upper, sense): effort and soft rows, then room for clearance rows
        self._n_fixed_rows = ne + ns
        self._qp_buffers: tuple[FloatArray, FloatArray, FloatArray, NDArray[np.int32]] = (
            np.vstack([np.zeros((ne, n)), self._soft_matrix]),
            np.empty(ne + ns),
            np.full(ne + ns, 1e30),
            np.zeros(ne + ns, dtype=np.int32),
        )
        self._zero = np.zeros(n)

    def compiled_constants(self, nv: int) -> dict[str, Any]:
        """The constants of the rows and of the QP, as the compiled :meth:`apply` takes them (``nv``: the robot's
        velocity dimension, the length of ``coords``)."""
        o = self.options
        return {
            "n": len(self._zero),
            "nv": int(nv),
            "dims": self.dims,
            "effort_rows": self._effort_rows.astype(np.int32),
            "effort": self._effort,
            "rate_rows": self._rate_rows.astype(np.int32),
            "rate": self._rate,
            "horizon": self._horizon,
            "upper_rows": self._upper_rows.astype(np.int32),
            "upper": self._upper,
            "upper_coords": self._coord_index[self._upper_rows].astype(np.int32),
            "lower_rows": self._lower_rows.astype(np.int32),
            "lower": self._lower,
            "lower_coords": self._coord_index[self._lower_rows].astype(np.int32),
            "k2": self._k_squared,
            "two_k": self._two_k,
            "platform": np.ascontiguousarray(self._platform_rows, dtype=float),
            "platform_rate": self._platform_rate,
            "platform_hi_at_rest": self._platform_hi_at_rest,
            "tolerance": o.tolerance,
            "task_weights": self._task_weights,
            "input_term": 2.0 * o.input_weight,
        }

    # ------------------------------------------------------------------ the bounds of the rows
    def soft_bounds(self, nu: FloatArray, coords: FloatArray) -> tuple[FloatArray, FloatArray]:
        """(lower, upper) bounds on ``soft_matrix @ u`` at state (``coords``, ``nu``): rates, positions, platform."""
        self._fill_bounds(nu, coords)
        return self._soft_lo.copy(), self._soft_hi.copy()

    def _fill_bounds(self, nu: FloatArray, coords: FloatArray) -> None:
        """:meth:`soft_bounds` into ``self._soft_lo`` and ``self._soft_hi`` (views of the work array
        ``self._bounds``). Rates: ((-+nu_max (1 - m)) - nu) / max(dt, T); positions: k^2 (q_lim - q) - 2 k qd;
        platform: (-+bound - now) / dt for a speed, -+bound for an acceleration (infinite sides stay infinite)."""
        rate_nu, horizon = nu[self._rate_sel], self._horizon
        for rate, out in ((self._neg_rate, self._rate_lo), (self._rate, self._rate_hi)):  # (-+nu_max - nu) / T
            np.subtract(rate, rate_nu, out=out)
            out /= horizon
        kk, two_k = self._k_squared, self._two_k
        for bound, coord_sel, nu_sel, out in (
            (self._upper, self._upper_coords, self._upper_sel, self._upper_bounds),
            (self._lower, self._lower_coords, self._lower_sel, self._lower_bounds),
        ):  # k^2 (q_lim - q) - 2 k qd
            gap = bound - coords[coord_sel]
            gap *= kk
            np.subtract(gap, two_k * nu[nu_sel], out=out)
        if len(self._platform_rows):  # -+bound / dt - now / dt for a speed, -+bound - 0 now for an acceleration
            now = self._platform_rows.dot(nu)
            now *= self._platform_rate
            np.subtract(self._platform_lo_at_rest, now, out=self._platform_lo)
            np.subtract(self._platform_hi_at_rest, now, out=self._platform_hi)

    # ------------------------------------------------------------------ the law
    def apply(
        self,
        u_star: FloatArray,
        tau_star: FloatArray,
        phi: FloatArray,
        nu: FloatArray,
        coords: FloatArray,
        inertia: Callable[[], FloatArray],
        extra: ClearanceRows | None = None,
    ) -> tuple[FloatArray, FloatArray, Relaxation]:
        """(u, tau, relaxation) for the unconstrained law's (u*, tau*) at state (``coords``, ``nu``).

        Args:
            u_star, tau_star: the unconstrained input and its torques tau* = H u* + S^T h [N m or N].
            phi: the decoupling matrix, (dims + 2, n_nu).
            nu, coords: the state the law saw.
            inertia: returns H = S^T M S at that state; called only when a limit binds.
            extra: clearance rows ``matrix @ u >= lower`` (:func:`mobman.control.clearance.barrier_rows`), treated
                as the rate, position and platform rows are.
        """
        if self._compiled is not None:
            return self._apply_compiled(u_star, tau_star, phi, nu, coords, inertia, extra)
        self._fill_bounds(nu, coords)
        ne, values = self._ne, self._values
        values[:ne] = tau_star[self._effort_sel]
        soft_now = values[ne:]
        np.dot(self._soft_matrix, u_star, out=soft_now)
        extra_now = None
        if extra is not None and len(extra.lower):
            extra_now = extra.matrix.dot(u_star)
            if self._within_all() and _at_least(extra_now, extra.lower, self.options.tolerance):
                return u_star, tau_star, _FREE
        elif self._within_all():
            return u_star, tau_star, _FREE
        big_h = inertia()
        bias = tau_star - big_h.dot(u_star)
        lo, hi = self._soft_lo - soft_now, self._soft_hi - soft_now
        delta, violation, binding = self._solve_qp(big_h, tau_star, phi, lo, hi, extra, extra_now)
        u = u_star + delta
        tau = big_h.dot(u) + bias
        rows = self._effort_sel
        tau[rows] = np.minimum(np.maximum(tau[rows], self._neg_effort), self._effort)  # solver rounding: clip
        d = self.dims
        e, r = phi[:d].dot(delta), phi[d:].dot(delta)
        return u, tau, Relaxation(True, math.sqrt(e.dot(e)), math.sqrt(r.dot(r)), violation, binding)  # 2-norms

    def _apply_compiled(
        self,
        u_star: FloatArray,
        tau_star: FloatArray,
        phi: FloatArray,
        nu: FloatArray,
        coords: FloatArray,
        inertia: Callable[[], FloatArray],
        extra: ClearanceRows | None,
    ) -> tuple[FloatArray, FloatArray, Relaxation]:
        """:meth:`apply` on the compiled kernels: the bounds, the tests and the QP's rows there, DAQP here."""
        compiled = self._compiled
        matrix, lower = (self._no_rows, self._no_lower) if extra is None else (extra.matrix, extra.lower)
        if compiled.free(u_star, tau_star, nu, coords, matrix, lower):
            return u_star, tau_star, _FREE
        hessian, a, upper_qp, lower_qp, sense = compiled.assemble(inertia(), phi)
        x = self._daqp(hessian, a, upper_qp, lower_qp, sense, len(lower) > 0)
        u, tau, e, r, violation, binding = compiled.finish(x)
        return u, tau, Relaxation(True, e, r, violation, binding)

    def _daqp(
        self,
        hessian: FloatArray,
        a: FloatArray,
        upper: FloatArray,
        lower: FloatArray,
        sense: NDArray[np.int32],
        clearance_rows: bool,
    ) -> FloatArray:
        """delta of the QP (rows ``a``: effort, soft, then clearance rows): all hard; if that fails, with
        ``clearance_rows`` first the rate, position and platform rows soft, then every row but the efforts."""
        ne, n_soft = self._ne, len(self._soft_matrix)
        x, _, flag, _ = self._solve(hessian, self._zero, a, upper, lower, sense, primal_tol=1e-10)
        if flag != _OPTIMAL and clearance_rows:  # first soften the rate, position and platform rows only
            sense[ne : ne + n_soft] = _SOFT
            x, _, flag, _ = self._solve(hessian, self._zero, a, upper, lower, sense, primal_tol=1e-10)
            flag = _OPTIMAL if flag == _SOFT_OPTIMAL else flag
        if flag != _OPTIMAL:  # the rows cannot all be met with the efforts: make them soft
            sense[ne:] = _SOFT
            x, _, flag, _ = self._solve(hessian, self._zero, a, upper, lower, sense, primal_tol=1e-10)
            if flag not in (_OPTIMAL, _SOFT_OPTIMAL):
                # a run reports it with the time and the partial log (mobman.sim.runner.Simulation.run)
                raise MobmanError(f"the limited whole-body QP failed (DAQP exit flag {flag})")
        return np.asarray(x, dtype=float)

    def _within_all(self) -> bool:
        """Whether the values at u* (``self._values``: effort rows, then soft rows) meet their bounds
        (``self._bounds``), all rows at once: lo - tol s <= values <= hi + tol s with s = max(1, |bound|),
        the tolerance of :class:`LimitOptions` (an infinite bound always holds)."""
        bounds, slack, values, excess = self._bounds, self._slack, self._values, self._excess
        # first without the slack: lo - values <= 0 and values - hi <= 0 (in floating point) imply
        # lo <= values <= hi, hence the test below; anything else (a bound exceeded, NaN) goes to that test
        np.subtract(bounds[0], values, out=excess[0])
        np.subtract(values, bounds[1], out=excess[1])
        if np.maximum.reduce(excess, axis=None, initial=-np.inf) <= 0.0:  # no rows at all: within
            return True
        np.abs(bounds, out=slack)
        np.maximum(slack, 1.0, out=slack)
        slack *= self._signed_tolerance
        slack += bounds
        return bool((values <= slack[1]).all() and (values >= slack[0]).all())

    def _solve_qp(
        self,
        big_h: FloatArray,
        tau_star: FloatArray,
        phi: FloatArray,
        soft_lo: FloatArray,
        soft_hi: FloatArray,
        extra: ClearanceRows | None = None,
        extra_now: FloatArray | None = None,
    ) -> tuple[FloatArray, float, int]:
        """delta = u - u* of the QP (rows in delta), the largest soft-row violation and how many clearance rows
        bind (``extra``: the clearance rows, ``extra_now``: their values at u*)."""
        o = self.options
        # 2 (W_e Phi_e^T Phi_e + W_r Phi_r^T Phi_r + W_u I) = Phi^T (2 W) Phi + 2 W_u I
        hessian = (phi.T * self._task_weights).dot(phi)
        hessian += self._input_term
        ne, rows = self._ne, self._effort_sel
        n_extra = 0 if extra is None or extra_now is None else len(extra_now)
        a, lower, upper, sense = self._qp_rows(n_extra)
        tau_star_rows = tau_star[rows]
        a[:ne] = big_h[rows]
        np.subtract(self._neg_effort, tau_star_rows, out=lower[:ne])
        np.subtract(self._effort, tau_star_rows, out=upper[:ne])
        n_rows = ne + len(self._soft_matrix)
        _finite(soft_lo, out=lower[ne:n_rows])
        _finite(soft_hi, out=upper[ne:n_rows])
        if n_extra and extra is not None and extra_now is not None:  # after the soft rows: a x >= lower - a u*
            a[n_rows:] = extra.matrix
            _finite(np.subtract(extra.lower, extra_now, out=lower[n_rows:]), out=lower[n_rows:])
        x = self._daqp(hessian, a, upper, lower, sense, extra_now is not None)
        soft_rows = a[ne:].dot(x)
        soft_upper, soft_lower = upper[ne:], lower[ne:]
        largest = np.maximum.reduce  # np.max without its Python wrapper
        violation = float(
            max(largest(soft_rows - soft_upper, initial=0.0), largest(soft_lower - soft_rows, initial=0.0))
        )
        binding = 0
        if n_extra:
            gap = soft_rows[-n_extra:] - soft_lower[-n_extra:]
            binding = int(np.count_nonzero(gap <= o.tolerance * np.maximum(1.0, np.abs(soft_lower[-n_extra:]))))
        return x, violation, binding

    def _qp_rows(self, n_extra: int) -> tuple[FloatArray, FloatArray, FloatArray, NDArray[np.int32]]:
        """Views of the work arrays of the QP's rows, with ``n_extra`` clearance rows after the effort and soft rows:
        (A, lower, upper, sense), the extra rows' upper bounds absent (1e30) and every sense 0 (hard)."""
        fixed = self._n_fixed_rows
        n = fixed + n_extra
        if n > len(self._qp_buffers[1]):  # more clearance rows than ever: larger buffers, keeping the constant rows
            constant = self._qp_buffers[0][:fixed]
            a = np.vstack([constant, np.zeros((2 * n - fixed, constant.shape[1]))])
            self._qp_buffers = (a, np.empty(2 * n), np.full(2 * n, 1e30), np.zeros(2 * n, dtype=np.int32))
        a, lower, upper, sense = self._qp_buffers
        upper[fixed:n] = 1e30
        sense[:n] = 0
        return a[:n], lower[:n], upper[:n], sense[:n]


def _at_least(values: FloatArray, lower: FloatArray, tolerance: float) -> bool:
    """Whether ``values >= lower`` within ``tolerance`` relative to the bound (absolute below 1), as
    :meth:`LimitedInput._within_all` tests its rows."""
    return bool((values >= lower - tolerance * np.maximum(1.0, np.abs(lower))).all())


def _finite(bound: FloatArray, out: FloatArray | None = None) -> FloatArray:
    """DAQP's representation of an absent bound (it takes +-1e30 as infinite): ``bound`` clipped to
    [-1e30, 1e30] (as ``np.clip``, without its Python wrapper), into ``out`` if given."""
    return np.minimum(np.maximum(bound, -1e30, out=out), 1e30, out=out)


def _platform_rows(
    limits: RobotLimits, base_from_wheels: FloatArray, p0: FloatArray, n: int
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Rows on u of P0's forward acceleration and the yaw acceleration, one per platform limit given,
    with their kind (0: a speed over the next period, 1: an acceleration) and bound."""
    g = base_from_wheels
    forward = np.zeros(n)
    forward[:2] = g[0] - p0[1] * g[2]  # P0's forward velocity per wheel rate: v_x - omega p0_y
    yaw = np.zeros(n)
    yaw[:2] = g[2]
    p = limits.platform
    rows, kinds, bounds = [], [], []
    for value, row, kind in (
        (p.linear_speed_m_s, forward, 0),
        (p.angular_speed_rad_s, yaw, 0),
        (p.linear_acceleration_m_s2, forward, 1),
        (p.angular_acceleration_rad_s2, yaw, 1),
    ):
        if value is not None:
            rows.append(row)
            kinds.append(kind)
            bounds.append(float(value))
    if not rows:
        return np.zeros((0, n)), np.zeros(0, dtype=int), np.zeros(0)
    return np.array(rows), np.array(kinds, dtype=int), np.array(bounds)


class LimitedWholeBodyController:
    """:class:`mobman.control.whole_body.WholeBodyController` under the robot's limits: its input u* goes
    through :class:`LimitedInput` (compensation "full" only).

    Args:
        base: the unconstrained whole-body law.
        limits: the robot's limits (:func:`mobman.description.limits.no_limits` for clearances alone).
        dt_s: the control period [s].
        options: weights and the barrier rate of the QP.
        distances: the distances to keep (:class:`mobman.core.distances.DistanceModel`), as rows of the QP
            (:mod:`mobman.control.clearance`); None: none.
        clearance: margins and barrier rate of those rows (default :class:`ClearanceOptions`).
    """

    def __init__(
        self,
        base: WholeBodyController,
        limits: RobotLimits,
        *,
        dt_s: float,
        options: LimitOptions | None = None,
        distances: DistanceModel | None = None,
        clearance: ClearanceOptions | None = None,
    ):
        if base.compensation != "full":
            raise InputError(f"the limited law needs compensation 'full', got {base.compensation!r}")
        self.base = base
        dyn = base.dynamics
        native = base.native
        self._native = native if isinstance(native, LimitedKernel) else None
        self.limited = LimitedInput(
            base.robot,
            limits,
            dyn.constraints.base_from_wheels,
            dt_s=dt_s,
            ee_dims=base.dims,
            options=options,
            native=self._native,
        )
        self.outputs = base.outputs
        self._dynamics = dyn
        self.distances = distances
        self.clearance = clearance or ClearanceOptions()
        self._detour_radius = 0.0
        self._zero2 = np.zeros(2)
        self._kp_r, self._kd_r = compact_gain(base.kp_r), compact_gain(base.kd_r)  # as the base law multiplies them
        self._obstacles = () if distances is None else distances.obstacles
        if distances is not None and self.clearance.detour and distances.obstacles:
            pr = np.asarray(base.outputs.outputs[-1].offset_m[:2])
            self._detour_radius = detour_radius_m(distances.footprint, pr, self.clearance.margin_m)
        self._rows = None if distances is None else rows_source(distances)
        # on the compiled kernels: the law on the moved target in one call, and H from there
        self._native_detour = None
        if self._native is not None and self._detour_radius:
            self._native_detour = self._native.detour(self._obstacles, self._detour_radius)

    def compute(self, q: FloatArray, nu: FloatArray, target: PathSample, coords: FloatArray) -> ControlOutput:
        """:meth:`WholeBodyController.compute` (with Pr's target moved round the obstacles, C3 of
        :mod:`mobman.control.clearance`), then the QP when u* breaks a limit or a clearance row."""
        native = self._native
        if native is None:
            out = self.base.compute(q, nu, target, coords)
            u_star, tau_star, inertia, moved = self._detour(out, q)
        else:  # the same law, the detour (if any) inside the compiled call
            result, moved = native.whole_body_detoured(q, nu, coords, *target, self._native_detour)
            out = ControlOutput(result[0], result[1], result[2], OutputState(*result[3]), result[4], result[5])
            u_star, tau_star, inertia = out.u, out.tau, functools.partial(native.reduced_inertia, q)
        rows = None if self._rows is None else self._rows(q, nu, self._dynamics.S, self.clearance)
        u, tau, relaxation = self.limited.apply(u_star, tau_star, out.outputs.phi, nu, coords, inertia, rows)
        if moved:  # relaxation._replace(limited=True, detour_m=moved), without its Python overhead
            relaxation = Relaxation(True, *relaxation[1:5], moved)
        return ControlOutput(tau, u, out.v_cmd, out.outputs, out.sigma_min, out.damped, relaxation)

    def _detour(
        self, out: ControlOutput, q: FloatArray
    ) -> tuple[FloatArray, FloatArray, Callable[[], FloatArray], float]:
        """(u*, tau*, H at q, |delta|) of the law on Pr's moved target (C3): unchanged while no obstacle is within R."""
        dyn = self._dynamics
        inertia = functools.partial(dyn.reduced_inertia, q)
        state = out.outputs
        if not self._detour_radius:
            return out.u, out.tau, inertia, 0.0
        delta, delta_rate = pr_detour(state.y[:2], state.y_dot[:2], self._obstacles, self._detour_radius)
        size = math.hypot(delta[0], delta[1])
        if size == 0.0:
            return out.u, out.tau, inertia, 0.0
        base = self.base
        shift = np.zeros(len(state.y))
        zero = self._zero2  # Pr's PD of eq. (23) on the moved target adds Kp_r delta + Kd_r delta'
        shift[base.dims :] = commanded_acceleration(self._kp_r, self._kd_r, delta, delta_rate, zero, zero, zero)
        du = base.solver(state.phi, shift)[0]
        big_h = inertia()
        return out.u + du, out.tau + big_h.dot(du), lambda: big_h, size
