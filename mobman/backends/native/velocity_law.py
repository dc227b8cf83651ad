"""The compiled twin of the velocity-level law under limits: each command in one call of the kernels.

The reference is :class:`mobman.control.velocity_qp.LimitedVelocityLaw` (the velocity law of
:mod:`mobman.control.velocity` and the QP of :class:`mobman.control.constrained.LimitedInput` on the rows of
:mod:`mobman.control.rows.command_rates`, :mod:`~mobman.control.rows.command_positions`,
:mod:`~mobman.control.rows.command_accelerations`, :mod:`~mobman.control.rows.twist` and
:mod:`~mobman.control.rows.command_clearances`). :class:`NativeLimitedVelocityLaw` computes, in one call of
``Robot.velocity_law`` (``kernels_law.cpp``):

    y, Phi at (q, S nu);   w = [v_e; v_r] for the integral z;   nu* = Phi^#W (w - Phi nu_0) + nu_0
    (with an orientation task, :mod:`mobman.core.orientation`: its rows after Pr's in y and Phi, v_o = c_o - K_o e
    after v_r in w, from the same kinematic pass)
    nu_w = nu* + Phi^#W [0; g delta + delta']       (Pr's detour, C3, C4 of mobman.control.detour; nu* without one)

then the test of nu_w against the rows

    -(1 - m) nud_max <= nu <= (1 - m) nud_max                                         command rates
    -min(k h_lo, sqrt(c h_lo)) <= nu <= min(k h_up, sqrt(c h_up))                     command positions
    nu_prev - a_max T <= nu <= nu_prev + a_max T                                      command accelerations
    T nu[:2] inside the profile after the last twist command                          twist (HARD)
    J_d S nu >= lower                                                                 command clearances

(h_up = q_max - q, h_lo = q - q_min; the braking curve sqrt(c h), c = a / 2, only where h > 0 and the law has
accelerations; k h alone otherwise) and, when a row breaks, the QP's Hessian Phi^T (2 W) Phi + 2 W_u I, rows and
bounds in delta = nu - nu_w. Only DAQP's solve stays in Python. The rates, positions and accelerations each bound
one joint: the kernels merge them into one box per joint,

    max_i l_ij <= delta_j <= min_i u_ij        (i over the unit rows of joint j)

which DAQP takes as simple bounds beside the twist and clearance rows: the same feasible set, so the same unique
minimiser as the reference's first solve with every row hard. When a box is empty or that solve fails, the rows
unmerged go through the reference's :func:`mobman.control.qp_solve.daqp_delta` (its levels, the twist rows HARD,
and its retries). With an orientation task the position comes strictly first, as in the reference: its
:func:`mobman.control.qp_solve.prioritized_delta` on the rows unmerged and the position's Hessian
Phi_e^T (2 W_e) Phi_e + 2 W_u I, both formed by the kernels in the same call. ``VelocityQp.finish`` gives
nu = nu_w + delta, its twist and the relaxation (the largest violation among the rows that may give way, and
|Phi_o delta| of the orientation rows). The clearance rows come from the reference's provider
(:meth:`mobman.control.rows.command_clearances.CommandClearanceRows.rows`, with its braking curves, on the compiled
distances when the run built them).

The state is the reference's, updated as its :meth:`~mobman.control.velocity_qp.LimitedVelocityLaw.compute` does:
the arm_leads integral z (advanced by the reference law's
:meth:`~mobman.control.velocity.VelocityCoordinationLaw.advance`), the twist rows' last command
(:meth:`~mobman.control.rows.twist.TwistRows.accept`) and the acceleration rows' last rate command nu_prev
(:meth:`~mobman.control.rows.command_accelerations.CommandAccelerationRows.accept`). The twin is pinned to the
reference by ``tests/test_native_velocity.py``.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from mobman._types import FloatArray
from mobman.backends.native.laws import _Twin, hand_outputs
from mobman.backends.native.model import NativeModel
from mobman.control.constrained import (
    SOFT_KIND_TOLERANCE,
    Relaxation,
    soft_kind_of_rows,
)
from mobman.control.qp_solve import daqp_delta, prioritized_delta
from mobman.control.rows.base import Level, RowProvider
from mobman.control.rows.command_accelerations import CommandAccelerationRows
from mobman.control.rows.command_clearances import CommandClearanceRows
from mobman.control.rows.command_positions import CommandPositionRows
from mobman.control.rows.command_rates import CommandRateRows
from mobman.control.rows.twist import COMMAND_MARGIN, TwistRows
from mobman.control.velocity import VelocityCommand
from mobman.control.velocity_qp import LimitedVelocityLaw
from mobman.control.whole_body import PR_FEEDFORWARD, target_orientation
from mobman.core.outputs import OutputState
from mobman.description.base_profile import AxisProfile, BaseProfile
from mobman.errors import InputError
from mobman.paths import PathSample

_FREE = Relaxation(False, 0.0, 0.0, 0.0, 0, 0.0, 0, 0.0)
#: DAQP's exit flag for an optimal solution with every row met.
_DAQP_OPTIMAL = 1


def compilable(law: LimitedVelocityLaw) -> bool:
    """Whether the rows of ``law`` are those the compiled QP knows.

    Command rates, command positions, then at most its command accelerations, the twist rows of its profile and the
    command clearances, in that order.
    """
    rows = law.rows
    if len(rows) < 2 or not isinstance(rows[0], CommandRateRows) or not isinstance(rows[1], CommandPositionRows):
        return False
    rest = list(rows[2:])
    for own in (law.accelerations, law.twist):
        if own is not None:
            if not rest or rest[0] is not own:
                return False
            rest.pop(0)
    if any(isinstance(r, (CommandAccelerationRows, TwistRows)) for r in rest):
        return False
    return not rest or (len(rest) == 1 and isinstance(rest[0], CommandClearanceRows))


def _fixed_rows(law: LimitedVelocityLaw) -> list[tuple[RowProvider, int]]:
    """(provider, its number of rows) of the rows before the clearances, in the QP's order."""
    rates, positions = law.rows[0], law.rows[1]
    assert isinstance(rates, CommandRateRows) and isinstance(positions, CommandPositionRows)
    fixed: list[tuple[RowProvider, int]] = [(rates, len(rates.joints)), (positions, len(positions.joints))]
    if law.accelerations is not None:
        fixed.append((law.accelerations, len(law.accelerations.joints)))
    if law.twist is not None:
        fixed.append((law.twist, 2))
    return fixed


def _axis_row(axis: AxisProfile) -> list[float]:
    """(v_lo, v_hi, change, dec, acc, acc_rev, dec_rev) of one axis (``kernels.hpp`` ``TwistAxis``)."""
    v_lo, v_hi = axis.velocity_bounds()
    if axis.max_acceleration is None:
        return [v_lo, v_hi, 0.0, 0.0, 0.0, 0.0, 0.0]
    assert axis.max_deceleration is not None and axis.max_acceleration_reverse is not None
    assert axis.max_deceleration_reverse is not None  # AxisProfile fills them with max_acceleration
    return [v_lo, v_hi, 1.0, axis.max_deceleration, axis.max_acceleration, axis.max_acceleration_reverse,
            axis.max_deceleration_reverse]  # fmt: skip


def velocity_qp_constants(law: LimitedVelocityLaw, nv: int) -> dict[str, Any]:
    """The constants of the compiled law (``kernels.hpp`` ``VelocityQp``) from the reference ``law``."""
    if not compilable(law):
        raise InputError(
            "the compiled velocity law takes command rates, positions, accelerations, twist and clearance rows only"
        )
    free, rates, positions = law.law, law.rows[0], law.rows[1]
    assert isinstance(rates, CommandRateRows) and isinstance(positions, CommandPositionRows)
    g, o, i32 = free.gains, law.options, np.int32
    twist: TwistRows | None = law.twist
    accelerations: CommandAccelerationRows | None = law.accelerations
    levels = fixed_levels(law)
    profile: BaseProfile | None = law.profile
    axes = None
    if twist is not None and profile is not None:
        axes = np.array([_axis_row(profile.linear), _axis_row(profile.angular)])
    return {
        "n": free.robot.n_nu,
        "nv": int(nv),
        "dims": free.dims,
        "k_e": g.end_effector_per_s,
        "k_r": g.reference_point_per_s,
        "f": PR_FEEDFORWARD[free.coordination],
        "k_n": g.posture_per_s,
        "pr_gain": free.pr_error_gain_per_s,
        "preferred_arm_q": free.preferred_arm_q,
        "arm_coords": np.asarray(free.robot.arm_v_indices, dtype=i32),
        "weight_inv": free.solver.weight_inv,
        "eps": free.solver.damping_threshold,
        "redundant": free.redundant,
        "twist_from_wheels": np.ascontiguousarray(free.twist_from_wheels, dtype=float),
        "rate_rows": rates.joints.astype(i32),
        "rate": rates.rate,
        "position_rows": positions.joints.astype(i32),
        "position_coords": positions.coords.astype(i32),
        "position_lower": positions.lower_m,
        "position_upper": positions.upper_m,
        "position_rate": positions.rate,
        "position_braking": positions.braking,
        "acceleration_rows": (np.zeros(0, dtype=i32) if accelerations is None else accelerations.joints.astype(i32)),
        "acceleration_step": np.zeros(0) if accelerations is None else accelerations.step,
        "twist_axes": axes,
        "dt": free.dt_s if twist is None else twist.dt_s,
        "command_margin": COMMAND_MARGIN,
        "tolerance": o.tolerance,
        "hard": (levels == int(Level.HARD)).astype(i32),
        "task_weights": law.qp.task_weights,
        "input_term": 2.0 * o.input_weight,
        "orientation_rows": free.orientation_rows,
        "k_o": g.orientation_per_s,
    }


def fixed_levels(law: LimitedVelocityLaw) -> NDArray[np.int_]:
    """The :class:`~mobman.control.rows.base.Level` of each row before the clearances (the twist rows HARD)."""
    fixed = _fixed_rows(law)
    return np.repeat([int(r.level) for r, _ in fixed], [k for _, k in fixed]).astype(int)


class NativeLimitedVelocityLaw(_Twin):
    """:class:`mobman.control.velocity_qp.LimitedVelocityLaw` on the compiled kernels (module docstring).

    Args:
        reference: the law to compile: its rows must be command rates and positions, then at most its command
            accelerations, its twist rows and the command clearances (:func:`compilable`). Its constants are copied;
            its state (the arm_leads integral, the twist rows' last command, the acceleration rows' last rate
            command) stays in it.
        model: the kernels on the law's robot and S; the law sets the model's output points (one law per model).

    Attributes:
        reference: the reference law.
        robot, outputs, dims, dt_s: the reference's.
    """

    interface = "velocity"

    def __init__(self, reference: LimitedVelocityLaw, model: NativeModel):
        free = reference.law
        if model.robot is not free.robot or not np.array_equal(model.S, free.dynamics.S):
            raise InputError("the compiled model must be built on the law's robot and S")
        constants = velocity_qp_constants(reference, model.nv)
        model.set_points(free.outputs.point_placements())
        model.set_orientation(free.orientation)
        self._qp, self._law = model.velocity_qp(constants)
        self._orientation = free.orientation
        self.reference = reference
        self.robot, self.outputs, self.dims, self.dt_s = reference.robot, reference.outputs, reference.dims, free.dt_s
        self.model = model
        self._twist, self._accelerations = reference.twist, reference.accelerations
        clearances = [r for r in reference.rows if isinstance(r, CommandClearanceRows)]
        self._clearances = clearances[0] if clearances else None
        self._detour = None if reference.detour is None else model.detour(reference.detour)
        self._no_rows: FloatArray = np.zeros((0, free.robot.n_nu))
        self._no_lower: FloatArray = np.zeros(0)
        self._rest, self._still = np.zeros(2), np.zeros(free.robot.n_nu)
        self._fixed = fixed_levels(reference)
        fixed = _fixed_rows(reference)
        self._names = list(np.repeat([r.name for r, _ in fixed], [k for _, k in fixed]))  # the rows before C1's
        last = int(self._clearances.level) if self._clearances is not None else int(Level.SOFT_LAST)
        self._last_level = last
        self._levels_of: dict[int, NDArray[np.int_]] = {}
        self._senses: dict[int, NDArray[np.int32]] = {}  # DAQP's row senses, all hard (it leaves them unchanged)
        self._linear = np.zeros(free.robot.n_nu)  # the QP's linear term: none
        import daqp  # the QP solver (the reference's LimitedInput has checked it is there)

        self._daqp = daqp

    def reset(self) -> None:
        """Start a run: the reference's state (its law's integral, its twist and acceleration rows' last commands)."""
        self.reference.reset()

    def resume(self, nu_cmd: FloatArray) -> None:
        """Take up after a gap from the rates ``nu_cmd``: the rows it shares with the reference step from them.

        :meth:`mobman.control.velocity_qp.LimitedVelocityLaw.resume`.
        """
        self.reference.resume(nu_cmd)

    def _levels(self, n_clearances: int) -> NDArray[np.int_]:
        """The level of each row of the QP, [rates, positions, accelerations, twist; clearances] (kept per count).

        Read-only, at most 64 counts kept.
        """
        levels = self._levels_of.get(n_clearances)
        if levels is None:
            levels = np.concatenate([self._fixed, np.full(n_clearances, self._last_level)])
            levels.flags.writeable = False
            if len(self._levels_of) < 64:
                self._levels_of[n_clearances] = levels
        return levels

    def _solve(self, problem: tuple[Any, ...], n_last: int, phi: FloatArray) -> FloatArray:
        """delta of the QP the kernels formed: on the merged boxes, else as the reference (module docstring).

        ``phi``: the law's Phi, whose position rows the solve with an orientation task holds first.
        """
        hessian, a, upper, lower, boxed, first = problem
        if first is not None:  # orientation rows: the position strictly first, on the rows unmerged
            return prioritized_delta(hessian, first, phi[: self.dims], a, upper, lower, self._levels(n_last))
        if boxed:
            sense = self._senses.get(len(upper))
            if sense is None:
                sense = np.zeros(len(upper), dtype=np.int32)
                if len(self._senses) < 64:
                    self._senses[len(upper)] = sense
            x, _, flag, _ = self._daqp.solve(hessian, self._linear, a, upper, lower, sense, primal_tol=1e-10)
            if flag == _DAQP_OPTIMAL:
                return np.asarray(x, dtype=float)
        a, upper, lower = self._qp.rows()
        return daqp_delta(hessian, a, upper, lower, self._levels(n_last))

    def compute(self, q: FloatArray, nu: FloatArray, target: PathSample, coords: FloatArray) -> VelocityCommand:
        """:meth:`LimitedVelocityLaw.compute`, compiled (a plan for Pr is the reference's only: refused here)."""
        if target.platform is not None:
            raise InputError("the compiled velocity law takes no plan for Pr: run a planned velocity law on Python")
        free_law, twist_rows, acceleration_rows = self.reference.law, self._twist, self._accelerations
        matrix, lower = (self._no_rows, self._no_lower) if self._clearances is None else self._clearances.rows(q, nu)
        previous = self._rest if twist_rows is None else twist_rows.previous
        last = self._still if acceleration_rows is None else acceleration_rows.previous
        if self._orientation is None:
            status, sigma, result = self._law(
                self._qp, q, nu, coords, target.position, target.velocity, free_law.pr_integral, previous, last,
                matrix, lower, self._detour,
            )  # fmt: skip
            hand = None
        else:  # the orientation task's rows after Pr's, in the same call
            orientation = target_orientation(self._orientation, target)
            status, sigma, result, hand = self._law(
                self._qp, q, nu, coords, target.position, target.velocity, free_law.pr_integral, previous, last,
                matrix, lower, *orientation, self._detour,
            )  # fmt: skip
        if status:
            raise self.model.solve_error(status, sigma)
        nu_free, twist_free, w, outs, damped, nu_cmd, twist, moved, problem = result
        out = OutputState(*outs) if hand is None else hand_outputs(outs, hand)
        if problem is None:
            relaxation = _FREE if not moved else Relaxation(True, 0.0, 0.0, 0.0, 0, moved, 0)
        else:
            x = self._solve(problem, len(lower), out.phi)
            nu_cmd, twist, e, r, violation, binding, o = self._qp.finish(x)
            kind = 0
            if violation > SOFT_KIND_TOLERANCE:  # which kind of row gave way most (LimitedInput._solve_qp)
                a, upper, lower_qp = self._qp.rows()
                names = self._names + ["command clearances"] * len(lower)
                kind = soft_kind_of_rows(names, a, x, upper, lower_qp, self._levels(len(lower)))
            relaxation = Relaxation(True, e, r, violation, binding, moved, kind, o)
        free = VelocityCommand(nu_free, twist_free, w, out, sigma, damped, 1.0, relaxation)
        free_law.advance(free, not relaxation.limited)
        if twist_rows is not None:
            twist_rows.accept(twist)
        if acceleration_rows is not None:  # the command sent: nu_w when no row broke
            acceleration_rows.accept(nu_cmd)
        if not relaxation.limited:
            return free
        return VelocityCommand(nu_cmd, twist, w, out, sigma, damped, 1.0, relaxation)


__all__ = ["NativeLimitedVelocityLaw", "compilable", "fixed_levels", "velocity_qp_constants"]
