"""The compiled twins of the torque-level laws: each control period in one call of the kernels.

The reference laws are the Python classes of :mod:`mobman.control`; a twin here is built from a reference law
(it reads the law's constants: gains, weights, posture, rows) and computes the same command with the kernels of
:class:`mobman.backends.native.model.NativeModel`:

* :class:`NativeWholeBodyLaw`: :class:`mobman.control.whole_body.WholeBodyController` ("full" compensation),
  outputs, eq. (23), the decoupling solve of eq. (22) and the torque of eq. (18) in one call; with an orientation
  task (:mod:`mobman.core.orientation`) the hand's rotation and angular motion come from the same kinematic pass and
  the task's rows (e = log3(R_d^T R) or the tool axis's, with Jlog3 and its rate) follow Pr's in the same call;
* :class:`NativeLimitedLaw`: :class:`mobman.control.constrained.LimitedWholeBodyController` on the rows of
  :func:`mobman.control.constrained.limit_rows` and the clearances: the unconstrained law on Pr's moved target
  in one call, the clearance rows in one call of the compiled distances, the rows' bounds, the test of u* and
  the QP's assembly in one call; only DAQP's solve runs in Python, as in the reference;
* :class:`mobman.backends.native.velocity_law.NativeLimitedVelocityLaw` (in its own module):
  :class:`mobman.control.velocity_qp.LimitedVelocityLaw`, the velocity law, Pr's detour, the rows' test and the
  QP's assembly in one call.

:func:`compiled_law` picks the implementation of a run's law once, when the run is built. The twins are pinned
to the references by ``tests/test_native.py``, ``tests/test_native_distances.py`` and
``tests/test_native_velocity.py``.
"""

from __future__ import annotations

import functools
from typing import Any

import numpy as np
from numpy.typing import NDArray

from mobman._types import FloatArray
from mobman.backends.native.model import Backend, NativeModel, Outputs, native_model
from mobman.control.clearance import ClearanceRows, rows_source
from mobman.control.constrained import (
    SOFT_KIND_TOLERANCE,
    LimitedInput,
    LimitedWholeBodyController,
    Relaxation,
    soft_kind_of_rows,
)
from mobman.control.law import Law
from mobman.control.linearizing import ControlOutput
from mobman.control.plan_tracking import planned_input_shift
from mobman.control.qp_solve import daqp_delta, prioritized_delta
from mobman.control.rows.base import Level, RowState
from mobman.control.rows.clearances import ClearanceRowsProvider
from mobman.control.rows.efforts import EffortRows
from mobman.control.rows.platform import PlatformRows
from mobman.control.rows.positions import PositionRows
from mobman.control.rows.rates import RateRows
from mobman.control.velocity_qp import LimitedVelocityLaw
from mobman.control.whole_body import WholeBodyController, target_orientation
from mobman.core.orientation import HandMotion
from mobman.core.outputs import OutputState
from mobman.errors import InputError
from mobman.paths import PathSample

_FREE = Relaxation(False, 0.0, 0.0, 0.0, 0, 0.0, 0, 0.0)
_new_tuple = tuple.__new__
#: The row kinds the compiled QP knows, in its order (the clearances, if any, follow).
_COMPILED_ROWS = (EffortRows, RateRows, PositionRows, PlatformRows)


def _block_diagonal(k_e: FloatArray, k_r: FloatArray) -> FloatArray:
    """blockdiag(K_e, K_r), the stacked gain of [a_e; a_r]."""
    full = np.zeros((len(k_e) + len(k_r),) * 2)
    full[: len(k_e), : len(k_e)] = k_e
    full[len(k_e) :, len(k_e) :] = k_r
    return full


def _set_law(model: NativeModel, law: WholeBodyController) -> None:
    """Hand the constants of ``law`` to ``model`` (the kernels copy them): points, orientation task, then gains."""
    if law.compensation != "full":
        raise InputError(f"the compiled whole-body law has compensation 'full' only, got {law.compensation!r}")
    if model.robot is not law.robot or not np.array_equal(model.S, law.dynamics.S):
        raise InputError("the compiled model must be built on the law's robot and S")
    model.set_points(law.outputs.point_placements())
    model.set_orientation(law.orientation)
    model.set_whole_body_law(
        law.dims,
        _block_diagonal(law.kp_e, law.kp_r),
        _block_diagonal(law.kd_e, law.kd_r),
        law.gains.posture_kp,
        law.gains.posture_kd,
        law.preferred_arm_q,
        law.robot.arm_v_indices,
        law.solver.weight_inv,
        law.solver.damping_threshold,
        law.redundant,
        law.pr_feedforward,
        None if law.orientation is None else (law.kp_o, law.kd_o),
    )


def hand_outputs(outs: Outputs, hand: tuple[FloatArray, ...]) -> OutputState:
    """The :class:`OutputState` of the kernels' outputs (y, y', J, Phi, Phidot nu) and the hand's motion.

    Built as ``NamedTuple._make`` builds them, without its length check (the kernels' tuples have the fields' counts):
    0.2 us less per period than the classes' constructors.
    """
    return _new_tuple(OutputState, (*outs, _new_tuple(HandMotion, hand)))


class _Twin:
    """What a compiled twin shares: it reads the reference law's attributes and, like it, holds no state."""

    reference: Any

    def __getattr__(self, name: str) -> Any:
        """The reference law's attribute ``name`` (its gains, options, rows ...): the twin computes what it computes."""
        if name == "reference":  # not yet set (during construction)
            raise AttributeError(name)
        return getattr(self.reference, name)

    def reset(self) -> None:
        """Start a run (the law holds no state between periods)."""


class NativeWholeBodyLaw(_Twin):
    """:class:`mobman.control.whole_body.WholeBodyController` ("full" compensation) in one compiled call.

    Args:
        reference: the law to compile; its constants are copied (later changes to it are not seen).
        model: the kernels on the law's robot and S; the law takes its points and constants (one law per model).

    Attributes:
        reference: the reference law.
        robot, outputs, dims: the reference's.
    """

    interface = "torque"

    def __init__(self, reference: WholeBodyController, model: NativeModel):
        _set_law(model, reference)
        self.reference = reference
        self.robot, self.outputs, self.dims = reference.robot, reference.outputs, reference.dims
        self.model = model
        self._whole_body = model.whole_body
        self._orientation = reference.orientation

    def compute(self, q: FloatArray, nu: FloatArray, target: PathSample, coords: FloatArray) -> ControlOutput:
        """:meth:`WholeBodyController.compute`, compiled."""
        if self._orientation is not None:
            return self._compute_oriented(q, nu, target, coords)
        tau, u, v_cmd, out, sigma_min, damped = self._whole_body(
            q, nu, coords, target.position, target.velocity, target.acceleration
        )
        return ControlOutput(tau, u, v_cmd, OutputState(*out), sigma_min, damped)

    def _compute_oriented(self, q: FloatArray, nu: FloatArray, target: PathSample, coords: FloatArray) -> ControlOutput:
        """The law with its orientation task: the task's rows after Pr's, the outputs with the hand's motion."""
        assert self._orientation is not None
        orientation = target.orientation
        if orientation is None:
            orientation = target_orientation(self._orientation, target)  # raises the reference's error
        result, _, hand = self.model.whole_body_oriented(
            q, nu, coords, target.position, target.velocity, target.acceleration, orientation
        )
        tau, u, v_cmd, out, sigma_min, damped = result
        return ControlOutput(tau, u, v_cmd, hand_outputs(out, hand), sigma_min, damped)


def qp_constants(limited: LimitedInput, nv: int) -> dict[str, Any]:
    """The constants of the compiled QP (``kernels.cpp`` ``LimitedQp``) from the rows of ``limited``.

    The rows are efforts, rates, positions and platform, in that order (as :func:`mobman.control.constrained.limit_rows`
    gives them).
    """
    fixed = limited.rows[: len(_COMPILED_ROWS)]
    if not all(isinstance(r, kind) for r, kind in zip(fixed, _COMPILED_ROWS)) or len(fixed) != len(_COMPILED_ROWS):
        raise InputError("the compiled limited law takes the rows of limit_rows (then the clearances) only")
    efforts, rates, positions, platform = fixed
    assert isinstance(efforts, EffortRows) and isinstance(rates, RateRows)
    assert isinstance(positions, PositionRows) and isinstance(platform, PlatformRows)
    o = limited.options
    i32 = np.int32
    return {
        "n": limited.n_nu,
        "nv": int(nv),
        "dims": limited.dims,
        "effort_rows": efforts.joints.astype(i32),
        "effort": efforts.effort,
        "rate_rows": rates.joints.astype(i32),
        "rate": rates.rate,
        "horizon": rates.horizon_s,
        "upper_rows": positions.upper_joints.astype(i32),
        "upper": positions.upper,
        "upper_coords": positions.upper_coords.astype(i32),
        "lower_rows": positions.lower_joints.astype(i32),
        "lower": positions.lower,
        "lower_coords": positions.lower_coords.astype(i32),
        "k2": positions.rate * positions.rate,
        "two_k": 2.0 * positions.rate,
        "platform": np.ascontiguousarray(platform.rows, dtype=float),
        "platform_rate": platform.rate_per_s,
        "platform_hi_at_rest": platform.upper_at_rest,
        "tolerance": o.tolerance,
        "task_weights": limited.task_weights,
        "input_term": 2.0 * o.input_weight,
    }


class CompiledQp:
    """:meth:`mobman.control.constrained.LimitedInput.apply` on the compiled kernels.

    For the rows of :func:`mobman.control.constrained.limit_rows` and clearance rows given at each call: the rows'
    bounds, the test of u* and the QP's assembly in one call each, DAQP's solve in Python
    (:func:`mobman.control.qp_solve.daqp_delta`; with an orientation task's rows in Phi the position strictly
    first, :func:`mobman.control.qp_solve.prioritized_delta`, on the position's Hessian the kernels form in the
    same call).

    Args:
        limited: the reference QP; its first rows must be those of ``limit_rows`` (efforts, rates, positions,
            platform), in that order.
        model: the kernels on the robot.
    """

    def __init__(self, limited: LimitedInput, model: NativeModel):
        constants = qp_constants(limited, model.nv)
        self._qp = model.limited_qp(constants)
        self._n_effort = len(constants["effort_rows"])
        positions = len(constants["upper_rows"]) + len(constants["lower_rows"])
        counts = [self._n_effort, len(constants["rate_rows"]), positions, len(constants["platform"])]
        self._names = list(np.repeat(["efforts", "rates", "positions", "platform"], counts))  # the rows before C1's
        by_name = {r.name: int(r.level) for r in limited.rows}
        self._fixed_levels = np.array([by_name[n] for n in self._names], dtype=int)
        self._no_rows, self._no_lower = np.zeros((0, limited.n_nu)), np.zeros(0)
        self._levels_of: dict[tuple[int, int], NDArray[np.int_]] = {}
        self._dims = limited.dims

    def _levels(self, n_rows: int, n_clearances: int) -> NDArray[np.int_]:
        """The level of each row of the QP, [efforts; rates, positions, platform; clearances] (kept per count).

        Those of the reference's providers: efforts HARD, rates and platform SOFT, positions and clearances SOFT_LAST.
        """
        levels = self._levels_of.get((n_rows, n_clearances))
        if levels is None:
            levels = np.concatenate([self._fixed_levels, np.full(n_clearances, int(Level.SOFT_LAST))])
            levels.flags.writeable = False
            if len(self._levels_of) < 64:
                self._levels_of[(n_rows, n_clearances)] = levels
        return levels

    def apply(
        self, state: RowState, phi: FloatArray, clearances: ClearanceRows | None = None
    ) -> tuple[FloatArray, FloatArray, Relaxation]:
        """(u, tau, relaxation) as :meth:`LimitedInput.apply` with the rows (C1) ``clearances`` after the others."""
        matrix, lower = (self._no_rows, self._no_lower) if clearances is None else (clearances.matrix, clearances.lower)
        qp = self._qp
        if qp.free(state.u_star, state.tau_star, state.nu, state.coords, matrix, lower):
            return state.u_star, state.tau_star, _FREE
        hessian, a, upper_qp, lower_qp, _, first = qp.assemble(state.inertia(), phi)
        levels = self._levels(len(a), len(lower))
        if first is None:
            x = daqp_delta(hessian, a, upper_qp, lower_qp, levels)
        else:  # orientation rows: the position strictly first (LimitedInput._solve_qp)
            x = prioritized_delta(hessian, first, phi[: self._dims], a, upper_qp, lower_qp, levels)
        u, tau, e, r, violation, binding, o = qp.finish(x)
        kind = 0
        if violation > SOFT_KIND_TOLERANCE:  # which kind of row gave way most (LimitedInput._solve_qp)
            names = self._names + ["clearances"] * len(lower)
            kind = soft_kind_of_rows(names, a, x, upper_qp, lower_qp, self._levels(len(a), len(lower)))
        return u, tau, Relaxation(True, e, r, violation, binding, 0.0, kind, o)


class NativeLimitedLaw(_Twin):
    """:class:`mobman.control.constrained.LimitedWholeBodyController` on the compiled kernels (module docstring).

    Args:
        reference: the law to compile: its rows must be those of :func:`mobman.control.constrained.limit_rows`,
            then at most the clearances (:class:`mobman.control.rows.clearances.ClearanceRowsProvider`).
        model: the kernels on the law's robot and S (one law per model).

    Attributes:
        reference: the reference law.
        robot, outputs, dims, distances, clearance: the reference's (the distances form the clearance rows; the
            compiled distances, :class:`mobman.backends.native.distances.NativeDistanceModel`, in one call).
    """

    interface = "torque"

    def __init__(self, reference: LimitedWholeBodyController, model: NativeModel):
        if not _compilable_rows(reference):
            raise InputError("the compiled limited law takes the rows of limit_rows, then the clearances only")
        base = reference.base
        _set_law(model, base)
        self.reference = reference
        self.robot, self.outputs, self.dims = reference.robot, reference.outputs, reference.dims
        self.model = model
        self.distances, self.clearance = reference.distances, reference.clearance
        self.qp = CompiledQp(reference.limited, model)
        self._detour = None if reference.detour is None else model.detour(reference.detour)
        has_clearances = len(reference.rows) > len(_COMPILED_ROWS)
        self._rows = rows_source(self.distances) if has_clearances and self.distances is not None else None
        self._s = base.dynamics.S
        self._orientation = base.orientation

    def compute(self, q: FloatArray, nu: FloatArray, target: PathSample, coords: FloatArray) -> ControlOutput:
        """:meth:`LimitedWholeBodyController.compute`, compiled."""
        model = self.model
        detour = self._detour if target.platform is None else None  # a plan leads Pr: the detour is off
        if self._orientation is None:
            result, moved = model.whole_body_detoured(q, nu, coords, *target[:3], detour)
            out = OutputState(*result[3])
        else:  # the orientation task's rows after Pr's, in the same call
            orientation = target_orientation(self._orientation, target)
            result, moved, hand = model.whole_body_oriented(q, nu, coords, *target[:3], orientation, detour)
            out = hand_outputs(result[3], hand)
        rows = None if self._rows is None else self._rows(q, nu, self._s, self.clearance)
        u_star, tau_star, inertia = result[1], result[0], functools.partial(model.reduced_inertia, q)
        if target.platform is not None:  # Pr on the plan (P5 of mobman.control.plan_tracking), in Python
            du = planned_input_shift(self.reference.base, out, result[2], target.platform)
            u_star, tau_star = u_star + du, tau_star + inertia().dot(du)
        state = RowState(q, nu, coords, u_star, tau_star, inertia)
        u, tau, relaxation = self.qp.apply(state, out.phi, rows)
        if moved:
            relaxation = Relaxation(True, *relaxation[1:5], moved, *relaxation[6:])
        return ControlOutput(tau, u, result[2], out, result[4], result[5], relaxation)


def compiled_law(law: Law, backend: Backend = "auto") -> Law:
    """The implementation of ``law`` a run uses, chosen once when the run is built.

    With ``backend`` ``"auto"`` (the kernels when they are built and support the robot) or ``"native"`` (build them
    if needed; fail if impossible), a whole-body law with "full" compensation becomes :class:`NativeWholeBodyLaw`
    and a limited law on the rows of :func:`mobman.control.constrained.limit_rows` (and the clearances)
    :class:`NativeLimitedLaw` (on the distances the law was given: the run builder chooses them for the same
    ``backend``, :func:`mobman.backends.native.distances.distance_model`); a limited velocity law
    (:class:`mobman.control.velocity_qp.LimitedVelocityLaw`) on command rates, positions, its twist rows and the
    command clearances becomes :class:`mobman.backends.native.velocity_law.NativeLimitedVelocityLaw`. Any other law
    (other compensations, the unconstrained velocity law, other rows), and every law with ``"python"``, is returned
    as it is.
    """
    if isinstance(law, WholeBodyController) and law.compensation == "full":
        model = native_model(law.robot, law.dynamics.S, backend)
        return law if model is None else NativeWholeBodyLaw(law, model)
    if isinstance(law, LimitedWholeBodyController) and _compilable_rows(law):
        model = native_model(law.robot, law.base.dynamics.S, backend)
        if model is None:
            return law
        return NativeLimitedLaw(law, model)
    if isinstance(law, LimitedVelocityLaw):
        from mobman.backends.native.velocity_law import NativeLimitedVelocityLaw, compilable  # it builds on _Twin

        if not compilable(law):
            return law
        model = native_model(law.robot, law.law.dynamics.S, backend)
        return law if model is None else NativeLimitedVelocityLaw(law, model)
    return law


def _compilable_rows(law: LimitedWholeBodyController) -> bool:
    """Whether the rows of ``law`` are those the compiled QP knows."""
    rows = law.rows
    n = len(_COMPILED_ROWS)
    fixed_ok = len(rows) >= n and all(isinstance(r, kind) for r, kind in zip(rows, _COMPILED_ROWS))
    extra = rows[n:]
    return fixed_ok and (not extra or (len(extra) == 1 and isinstance(extra[0], ClearanceRowsProvider)))
