"""The whole-body law under hard limits: the input closest to what the decoupling-matrix law asks.

The unconstrained law (:class:`mobman.control.whole_body.WholeBodyController`) gives u* with
Phi u* = w, the commanded output accelerations less Phidot nu (eq. 22). Under limits the law
takes instead, each control period, the solution of the quadratic program

    min_u   W_e |Phi_e (u - u*)|^2 + W_o |Phi_o (u - u*)|^2 + W_r |Phi_r (u - u*)|^2 + W_u |u - u*|^2
    s.t.    -tau_max <= H u + S^T h <= tau_max                          effort (eq. 18)
            -(1 - m) nud_max <= nu + u T <= (1 - m) nud_max             rates (T, m: options)
            u_j <= k^2 (q_max - q_j) - 2 k qd_j,  and the same at q_min   positions (barrier)
            |v_P0 + a_P0(u) dt| <= v_max,  |a_P0(u)| <= a_max, and for the yaw   platform (optional)
            J_d S u >= -c - 2 k d' - k^2 (d - d_m)                                clearances (optional, C1 of
                                                                                  mobman.control.clearance)

Phi_e, Phi_o, Phi_r are the end effector's position rows, its orientation rows (when the law has an orientation
task, :mod:`mobman.core.orientation`) and Pr's rows of Phi, so Phi_e (u - u*) is the part of the end effector's
commanded acceleration that is not delivered [m/s^2]. The weights W_e >> W_o >> W_r >> W_u (default 1e6, 3e4, 1e3, 1)
order the tasks: the end effector's position first, its orientation second, Pr third, the posture and least-norm
choice of u* last. A task is relaxed only where the limits leave no other choice, and the lower-priority one first.

With an orientation task the position comes strictly first (:func:`mobman.control.qp_solve.prioritized_delta`): a
first QP keeps the position's rows as close as the limits allow (W_e and W_u only), a second one, with Phi_e (u - u*)
held at the first one's, weighs the orientation, Pr and the inputs. Weights alone would let the position take a share
of the orientation's shortfall of the order of W_o / W_e times the rows' coupling: measured on TIAGo with a tool axis
and one arm joint's acceleration capped at half of what u* asks (200 random states), the position gave way by a
median 6.8 % of what the orientation gave up with W_o = 3e4, 2.4 % with 1e4; position first, 0.08 %. The second QP
runs only in the periods the limits bind; Pr and the orientation stay weighted (W_o / W_r = 30).

When u* satisfies every row it is the unique minimizer (objective 0), and it is returned as it
is: the closed loop keeps the linear error dynamics e'' + Kd e' + Kp e = 0 of eq. (23).

Position limits enter as a second-order barrier on h = q_max - q >= 0 (and q - q_min): the row
h'' + 2 k h' + k^2 h >= 0 keeps h >= 0 for a joint that does not approach its limit faster than
k h. Effort rows are hard: with H positive definite they can always be met. Rate, position,
platform and clearance rows are hard when they can be met together with the efforts; otherwise
the rate and platform rows become soft (DAQP's soft constraints) first, then the position rows (the
joints' physical stops) and the clearance rows too, and the violation is reported with the kind of
row that gave way most (:attr:`Relaxation.soft_kind`).

The QP is solved by DAQP (a dual active-set solver: exact at the solution, about 10 us for the
10 inputs of TIAGo).

Each kind of row is a provider of :mod:`mobman.control.rows` (efforts, rates, positions, platform,
clearances); :class:`LimitedInput` stacks the providers it is given and solves the QP in delta = u - u*.
The compiled twin of this law is :class:`mobman.backends.native.laws.NativeLimitedLaw`.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from mobman._types import FloatArray
from mobman._validation import finite_float
from mobman.control.clearance import ClearanceOptions
from mobman.control.decoupling import pr_input_shift
from mobman.control.detour import Detour, detour_of, pr_detour
from mobman.control.gains import commanded_acceleration, compact_gain
from mobman.control.linearizing import ControlOutput
from mobman.control.plan_tracking import planned_input_shift
from mobman.control.qp_solve import daqp_bounds, daqp_delta, prioritized_delta
from mobman.control.rows.base import Bounds, Level, RowProvider, RowState, stacked, within
from mobman.control.rows.clearances import ClearanceRowsProvider
from mobman.control.rows.efforts import EffortRows
from mobman.control.rows.platform import PlatformRows
from mobman.control.rows.positions import PositionRows
from mobman.control.rows.rates import RateRows
from mobman.control.whole_body import WholeBodyController
from mobman.core.distances.model import DistanceModel
from mobman.core.model import MobileManipulator
from mobman.description.limits import RobotLimits, no_limits
from mobman.errors import InputError, MobmanError
from mobman.paths import PathSample

#: How many row-count patterns :class:`LimitedInput` keeps the rows' kinds for.
_KINDS_KEPT = 256


@dataclass(frozen=True)
class LimitOptions:
    """How the limits enter the QP of the module docstring.

    Attributes:
        end_effector_weight: W_e [s^4/m^2].
        reference_point_weight: W_r [s^4/m^2].
        orientation_weight: W_o [s^4/rad^2 for the full rotation's rows; s^4 for the tool axis's, whose rows are sines].
        input_weight: W_u on u - u* [s^4/rad^2].
        position_rate: k of the position barrier [1/s] (> 0).
        rate_horizon_s: T of the rate rows [s]: a rate may approach its limit no faster than with the time
            constant T (a first-order barrier; a rate at the limit then needs no braking beyond what holds it
            there). At least the control period.
        rate_margin: m, the share of each rate limit kept free [1]: the torques are held over a control
            period while the acceleration drifts with the state (up to 1.4e-3 rad/s per period for TIAGo's
            wrist on the wiggle path), so the rows aim below the limit.
        position_margin: how far inside each position limit the barrier aims [rad or m]. The torques are held
            over a control period while the acceleration they give drifts with the state, so the joint's mean
            acceleration over the period differs from the u the row bounds by some d; the barrier
            h'' + 2 k h' + k^2 h >= -d then settles at h = -d / k^2 beyond its aim. Measured: TIAGo's wrist
            (arm_5_joint) driven onto its limit round a box on the circle, d = 0.8 rad/s^2 sustained, passed the
            limit by 1.6 mrad with a margin of 1e-5 and 0.6 mrad with 1e-3; 3e-3 keeps it (tests/test_verdict.py).
        tolerance: a row counts as met when it is violated by at most this (relative to its bound, or
            absolute below 1) [1].
    """

    end_effector_weight: float = 1e6
    reference_point_weight: float = 1e3
    orientation_weight: float = 3e4
    input_weight: float = 1.0
    position_rate: float = 20.0
    rate_horizon_s: float = 0.005
    rate_margin: float = 0.02
    position_margin: float = 3e-3
    tolerance: float = 1e-9

    def __post_init__(self) -> None:
        margin = finite_float("rate_margin", self.rate_margin, nonnegative=True)
        if margin >= 1.0:
            raise InputError(f"rate_margin must be < 1, got {margin}")
        finite_float("position_margin", self.position_margin, nonnegative=True)
        names = ("end_effector_weight", "reference_point_weight", "orientation_weight", "input_weight", "position_rate",
                 "rate_horizon_s")  # fmt: skip
        for name in (*names, "tolerance"):
            finite_float(name, getattr(self, name), positive=True)


class Relaxation(NamedTuple):
    """What the limits changed at one sample.

    Attributes:
        limited: whether u* broke a limit or a clearance row (the QP then chose u), or Pr's target was moved
            round an obstacle (:mod:`mobman.control.detour`, C3, C4).
        end_effector_m_s2: |Phi_e (u - u*)|, the end effector's commanded acceleration not delivered [m/s^2].
        reference_point_m_s2: |Phi_r (u - u*)|, the same for Pr [m/s^2].
        soft_violation: the largest violation of a rate, position, platform or clearance row that could not be
            met together with the efforts, in the row's unit per second (0 when every row holds).
        clearance_rows: how many clearance rows (:mod:`mobman.control.clearance`) bind at u (0 without them).
        detour_m: |delta|, how far Pr's target was moved out of the grown obstacles (C3 of
            :mod:`mobman.control.clearance`) [m].
        soft_kind: the kind of the row violated most when ``soft_violation`` exceeds :data:`SOFT_KIND_TOLERANCE`,
            as its index in :data:`SOFT_KINDS` (0: none).
        orientation_rad_s2: |Phi_o (u - u*)|, the hand's commanded orientation-error acceleration not delivered
            [rad/s^2, or 1/s^2 for a tool axis] (0 without an orientation task).
    """

    limited: bool
    end_effector_m_s2: float
    reference_point_m_s2: float
    soft_violation: float
    clearance_rows: int = 0
    detour_m: float = 0.0
    soft_kind: int = 0
    orientation_rad_s2: float = 0.0


_FREE = Relaxation(False, 0.0, 0.0, 0.0, 0, 0.0, 0, 0.0)

#: The kinds of rows a limited law may soften, by the name of their provider (:mod:`mobman.control.rows`); a
#: :attr:`Relaxation.soft_kind` is an index into it, 0 for none.
SOFT_KINDS = (
    "", "rates", "positions", "platform", "clearances", "command rates", "command positions", "command accelerations",
    "twist", "command clearances",
)  # fmt: skip
#: A violation above this [the row's unit per second] names the kind of row softened (the QP's rounding is ~1e-14;
#: the same threshold on both backends, whose violations agree to ~1e-9 relative).
SOFT_KIND_TOLERANCE = 1e-9


def soft_kind_of_rows(
    names: Sequence[str], a: FloatArray, x: FloatArray, upper: FloatArray, lower: FloatArray, levels: NDArray[np.int_]
) -> int:
    """:func:`soft_kind` of the QP rows ``lower <= a x <= upper`` named ``names``, HARD ones (``levels``) left out."""
    values = a.dot(x)
    excess = np.maximum(values - upper, lower - values)
    excess[levels == Level.HARD] = -np.inf
    return soft_kind(names, excess)


def soft_kind(names: Sequence[str], excess: FloatArray) -> int:
    """The :data:`SOFT_KINDS` index of the row with the largest ``excess`` above :data:`SOFT_KIND_TOLERANCE`, else 0.

    ``names``: each row's provider name; ``excess``: each row's violation (-inf for rows that may not give way).
    """
    if not len(excess):
        return 0
    k = int(np.argmax(excess))
    return SOFT_KINDS.index(names[k]) if excess[k] > SOFT_KIND_TOLERANCE and names[k] in SOFT_KINDS else 0


def limit_rows(
    robot: MobileManipulator,
    limits: RobotLimits,
    base_from_wheels: FloatArray,
    *,
    dt_s: float,
    options: LimitOptions | None = None,
) -> tuple[RowProvider, ...]:
    """The rows of ``limits`` in the QP's order: efforts, rates, positions, platform (:mod:`mobman.control.rows`).

    Args:
        robot: the robot (nu = wheels, then arm joints).
        limits: its limits (:func:`mobman.description.limits.urdf_limits`), for the joints of nu.
        base_from_wheels: G, the platform-frame (forward, lateral, yaw) rates per wheel rate, (3, 2).
        dt_s: control period [s]: rates are held within their limits over the next period.
        options: the rates' horizon and margin, the positions' barrier rate and margin.
    """
    nu_names = robot.nu_joint_names
    if tuple(limits.joints.joint_names) != nu_names:
        raise InputError(
            f"the limits are for joints {list(limits.joints.joint_names)}, the robot's nu is {list(nu_names)}"
        )
    o = options or LimitOptions()
    dt = finite_float("dt_s", dt_s, positive=True)
    return (
        EffortRows(limits),
        RateRows(limits, horizon_s=max(dt, o.rate_horizon_s), margin=o.rate_margin),
        PositionRows(robot, limits, rate=o.position_rate, margin=o.position_margin),
        PlatformRows(limits, base_from_wheels, robot.drive.axle_midpoint_m, robot.n_nu, dt_s=dt),
    )


class LimitedInput:
    """The QP of the module docstring on the rows of ``rows``.

    Args:
        rows: the row providers (:mod:`mobman.control.rows`), stacked in this order; at most one
            :class:`~mobman.control.rows.efforts.EffortRows` (it also clips the torques at the solution).
        n_nu: the number of inputs.
        ee_dims: end-effector rows of Phi (2 or 3); Pr's 2 rows follow.
        options: the task weights and the tolerance.
        orientation_rows: the orientation task's rows of Phi, after Pr's (0, 2 or 3).

    Attributes:
        rows, options, dims, n_nu: as given.
        task_weights: 2 W per output row, the QP's Hessian being Phi^T diag(task_weights) Phi + 2 W_u I.
    """

    def __init__(
        self,
        rows: Sequence[RowProvider],
        *,
        n_nu: int,
        ee_dims: int,
        options: LimitOptions | None = None,
        orientation_rows: int = 0,
    ):
        try:
            import daqp  # noqa: F401  (the QP solver; a dependency of mobman)
        except ImportError:
            raise MobmanError("the limited law needs the QP solver DAQP: pip install daqp") from None
        self.rows = tuple(rows)
        efforts = [r for r in self.rows if isinstance(r, EffortRows)]
        if len(efforts) > 1:
            raise InputError("the limited law takes at most one provider of effort rows")
        self._efforts = efforts[0] if efforts else None
        if any(r.counts_binding and r.level == Level.HARD for r in self.rows):
            raise InputError("rows whose binding is counted must be able to give way (level SOFT or SOFT_LAST)")
        self.options = options or LimitOptions()
        self.dims = ee_dims
        self.n_nu = int(n_nu)
        o = self.options
        self.orientation_rows = int(orientation_rows)
        weights = [o.end_effector_weight] * ee_dims + [o.reference_point_weight] * 2
        weights += [o.orientation_weight] * self.orientation_rows
        self.task_weights = 2.0 * np.array(weights)
        self._input_term = 2.0 * o.input_weight * np.eye(n_nu)
        self._kinds_by_counts: dict[tuple[int, ...], tuple[NDArray[np.int_], NDArray[np.bool_]]] = {}

    @classmethod
    def for_limits(
        cls,
        robot: MobileManipulator,
        limits: RobotLimits,
        base_from_wheels: FloatArray,
        *,
        dt_s: float,
        ee_dims: int,
        options: LimitOptions | None = None,
        orientation_rows: int = 0,
    ) -> LimitedInput:
        """The QP on the rows of ``limits`` (:func:`limit_rows`)."""
        rows = limit_rows(robot, limits, base_from_wheels, dt_s=dt_s, options=options)
        return cls(rows, n_nu=robot.n_nu, ee_dims=ee_dims, options=options, orientation_rows=orientation_rows)

    def apply(self, state: RowState, phi: FloatArray) -> tuple[FloatArray, FloatArray, Relaxation]:
        """(u, tau, relaxation) for the unconstrained law's (u*, tau*) of ``state``.

        Args:
            state: the state the law saw, u* and tau* = H u* + S^T h [N m or N], and H on demand.
            phi: the decoupling matrix, (dims + 2 + orientation rows, n_nu).
        """
        solved = self._delta(state, phi)
        if solved is None:  # u* breaks no row: the law of eq. (22) as it is
            return state.u_star, state.tau_star, _FREE
        delta, relaxation = solved
        big_h = state.inertia()
        bias = state.tau_star - big_h.dot(state.u_star)
        u = state.u_star + delta
        tau = big_h.dot(u) + bias
        if self._efforts is not None:
            self._efforts.clip(tau)  # the solver's rounding
        return u, tau, relaxation

    def solve(self, state: RowState, phi: FloatArray) -> tuple[FloatArray, Relaxation]:
        """(the unknown, relaxation) for the unconstrained ``state.u_star``, without torques.

        This is the QP of a law whose unknown is not an acceleration (the velocity-level law of
        :mod:`mobman.control.velocity_qp`, whose rows take no effort provider); the relaxations are then the
        outputs' velocities not delivered [m/s].
        """
        solved = self._delta(state, phi)
        if solved is None:
            return state.u_star, _FREE
        delta, relaxation = solved
        return state.u_star + delta, relaxation

    def _delta(self, state: RowState, phi: FloatArray) -> tuple[FloatArray, Relaxation] | None:
        """(delta = u - u*, relaxation) of the QP, or None when u* breaks no row."""
        bounds = [r.bounds(state) for r in self.rows]
        every = stacked(bounds)  # (values, lower, upper) of every row
        if within(every, self.options.tolerance):
            return None
        delta, violation, binding, kind = self._solve_qp(state, phi, bounds, every)
        d = self.dims
        e, r, o = phi[:d].dot(delta), phi[d : d + 2].dot(delta), phi[d + 2 :].dot(delta)
        norm = math.sqrt
        return delta, Relaxation(True, norm(e.dot(e)), norm(r.dot(r)), violation, binding, 0.0, kind, norm(o.dot(o)))

    def _kinds(self, counts: tuple[int, ...]) -> tuple[NDArray[np.int_], NDArray[np.bool_]]:
        """The level of each row and whether it is binding-counted, for providers with ``counts`` rows each.

        Kept per counts: they recur from period to period.
        """
        kinds = self._kinds_by_counts.get(counts)
        if kinds is None:
            levels = np.repeat([int(r.level) for r in self.rows], counts)
            kinds = levels, np.repeat([r.counts_binding for r in self.rows], counts)
            if len(self._kinds_by_counts) < _KINDS_KEPT:
                self._kinds_by_counts[counts] = kinds
        return kinds

    def _solve_qp(
        self, state: RowState, phi: FloatArray, bounds: Sequence[Bounds], every: Bounds
    ) -> tuple[FloatArray, float, int, int]:
        """delta = u - u*, the largest violation of a row that may give way, the counted rows that bind, its kind.

        The kind: of the row violated most (:func:`soft_kind`).

        The rows in delta: lower - A u* <= A delta <= upper - A u*. The count is of the rows of a binding-counted kind
        that bind. ``bounds``: each provider's, ``every``: all of them stacked.
        """
        values = every.values
        lower = daqp_bounds(every.lower - values)
        upper = daqp_bounds(every.upper - values)
        a = np.vstack([r.matrix(state) for r in self.rows])
        levels, counted = self._kinds(tuple(len(b.values) for b in bounds))
        # 2 (W_e Phi_e^T Phi_e + W_r Phi_r^T Phi_r + W_u I) = Phi^T (2 W) Phi + 2 W_u I
        hessian = (phi.T * self.task_weights).dot(phi)
        hessian += self._input_term
        if self.orientation_rows:  # the position strictly first, then the orientation, Pr and the inputs by weight
            position = phi[: self.dims]
            first = (position.T * self.task_weights[: self.dims]).dot(position) + self._input_term
            x = prioritized_delta(hessian, first, position, a, upper, lower, levels)
        else:
            x = daqp_delta(hessian, a, upper, lower, levels)
        may_give = levels != Level.HARD
        rows_at_x = a[may_give].dot(x)
        largest = np.maximum.reduce
        violation = float(
            max(largest(rows_at_x - upper[may_give], initial=0.0), largest(lower[may_give] - rows_at_x, initial=0.0))
        )
        binding = 0
        if counted.any():
            low = lower[counted]
            gap = rows_at_x[counted[may_give]] - low  # the counted rows are among those that may give way
            binding = int(np.count_nonzero(gap <= self.options.tolerance * np.maximum(1.0, np.abs(low))))
        kind = 0
        if violation > SOFT_KIND_TOLERANCE:  # which kind of row gave way most
            names = np.repeat([r.name for r in self.rows], [len(b.values) for b in bounds])[may_give]
            kind = soft_kind(list(names), np.maximum(rows_at_x - upper[may_give], lower[may_give] - rows_at_x))
        return x, violation, binding, kind


class LimitedWholeBodyController:
    """:class:`mobman.control.whole_body.WholeBodyController` under the robot's limits.

    Its input u* goes through :class:`LimitedInput` (compensation "full" only).

    Args:
        base: the unconstrained whole-body law.
        limits: the robot's limits (None, or :func:`mobman.description.limits.no_limits`, for clearances alone).
        dt_s: the control period [s].
        options: weights and the barrier rate of the QP.
        distances: the distances to keep (:class:`mobman.core.distances.DistanceModel`), as rows of the QP
            (:mod:`mobman.control.rows.clearances`) and through the detour of Pr's target; None: none.
        clearance: margins and barrier rate of those rows (default :class:`ClearanceOptions`).
        extra_rows: further row providers, stacked after those of the limits and the clearances.

    Attributes:
        rows: the row providers of its QP, in their order.
    """

    interface = "torque"

    def __init__(
        self,
        base: WholeBodyController,
        limits: RobotLimits | None = None,
        *,
        dt_s: float,
        options: LimitOptions | None = None,
        distances: DistanceModel | None = None,
        clearance: ClearanceOptions | None = None,
        extra_rows: Sequence[RowProvider] = (),
    ):
        if base.compensation != "full":
            raise InputError(f"the limited law needs compensation 'full', got {base.compensation!r}")
        self.base = base
        dyn = base.dynamics
        self.robot, self.dims, self.outputs, self._dynamics = base.robot, base.dims, base.outputs, dyn
        self.dt_s = finite_float("dt_s", dt_s, positive=True)
        self.limits = limits if limits is not None else no_limits(base.robot)
        self.options = options or LimitOptions()
        self.distances = distances
        self.clearance = clearance or ClearanceOptions()
        rows = list(limit_rows(base.robot, self.limits, dyn.constraints.base_from_wheels, dt_s=dt_s, options=options))
        if distances is not None:
            rows.append(ClearanceRowsProvider(distances, dyn.S, self.clearance))
        rows.extend(extra_rows)
        self.limited = LimitedInput(
            rows, n_nu=base.robot.n_nu, ee_dims=base.dims, options=self.options, orientation_rows=base.orientation_rows
        )
        self.rows = self.limited.rows
        self._zero2 = np.zeros(2)
        self._kp_r, self._kd_r = compact_gain(base.kp_r), compact_gain(base.kd_r)  # as the base law multiplies them
        self.detour: Detour | None = detour_of(distances, base.outputs, self.clearance)

    def reset(self) -> None:
        """Start a run (the law holds no state between periods)."""

    def compute(self, q: FloatArray, nu: FloatArray, target: PathSample, coords: FloatArray) -> ControlOutput:
        """:meth:`WholeBodyController.compute`, then the QP when u* breaks a limit or a clearance row.

        The law runs with Pr's target moved round the obstacles (C3, C4 of :mod:`mobman.control.detour`).
        """
        out = self.base.compute(q, nu, target, coords)
        if target.platform is None:
            u_star, tau_star, inertia, moved = self._detour(out, q)
        else:  # a plan leads Pr (P5 of mobman.control.plan_tracking); the detour is off
            inertia = _once(functools.partial(self._dynamics.reduced_inertia, q))
            du = planned_input_shift(self.base, out.outputs, out.v_cmd, target.platform)
            u_star, tau_star, moved = out.u + du, out.tau + inertia().dot(du), 0.0
        state = RowState(q, nu, coords, u_star, tau_star, inertia)
        u, tau, relaxation = self.limited.apply(state, out.outputs.phi)
        if moved:  # relaxation._replace(limited=True, detour_m=moved), without its Python overhead
            relaxation = Relaxation(True, *relaxation[1:5], moved, *relaxation[6:])
        return ControlOutput(tau, u, out.v_cmd, out.outputs, out.sigma_min, out.damped, relaxation)

    def _detour(
        self, out: ControlOutput, q: FloatArray
    ) -> tuple[FloatArray, FloatArray, Callable[[], FloatArray], float]:
        """(u*, tau*, H at q, |delta|) of the law on Pr's moved target (C3): unchanged while no obstacle is within R."""
        inertia = _once(functools.partial(self._dynamics.reduced_inertia, q))
        state = out.outputs
        if self.detour is None:
            return out.u, out.tau, inertia, 0.0
        delta, delta_rate = pr_detour(state.y[:2], state.y_dot[:2], self.detour)
        size = math.hypot(delta[0], delta[1])
        if size == 0.0:
            return out.u, out.tau, inertia, 0.0
        zero = self._zero2  # Pr's PD of eq. (23) on the moved target adds Kp_r delta + Kd_r delta'
        shift = commanded_acceleration(self._kp_r, self._kd_r, delta, delta_rate, zero, zero, zero)
        du = pr_input_shift(self.base.solver, state.phi, self.base.dims, shift)
        return out.u + du, out.tau + inertia().dot(du), inertia, size


def _once(compute: Callable[[], FloatArray]) -> Callable[[], FloatArray]:
    """``compute`` called at most once: later calls return the first result."""
    cache: list[FloatArray] = []

    def value() -> FloatArray:
        if not cache:
            cache.append(compute())
        return cache[0]

    return value
