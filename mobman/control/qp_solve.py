"""DAQP's solves of the limited laws' QPs: one QP, or the position strictly first (two QPs).

:func:`daqp_delta` solves min 1/2 delta^T H delta s.t. lower <= A delta <= upper with every row hard, then, when that
fails, the rows that may give way softened level by level (:class:`mobman.control.rows.base.Level`).
:func:`prioritized_delta` puts the end effector's position strictly before the other tasks (the laws with an
orientation task, :mod:`mobman.control.constrained`): a first QP on the position's and the inputs' terms only, then
the whole Hessian with the position's rows held within :data:`POSITION_BAND` of the first's. Both the reference laws
and their compiled twins call these: DAQP's solve is the one step the twins leave to Python.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from mobman._types import FloatArray
from mobman.control.rows.base import Level
from mobman.errors import MobmanError

#: DAQP's constraint senses and exit flags (1: optimal; 2: optimal with soft rows violated).
_SOFT = 8
#: How far the second QP of :func:`prioritized_delta` may move the position's rows from the first one's, relative to
#: them (absolute below 1) [1]. An exact equality left DAQP degenerate rows it called infeasible in about 7 % of the
#: QP periods at the states of tests/test_native_orientation.py; on TIAGo holding its whole orientation on the
#: figure-eight at 1 m/s through the velocity interface (4001 QP periods) a band of 1e-8 failed in 18, 1e-7 in 13,
#: 1e-6 in none (and in 2 of the 722 second solves of tests/test_native_orientation.py).
POSITION_BAND = 1e-6
_OPTIMAL, _SOFT_OPTIMAL = 1, 2
#: DAQP's representation of an absent bound.
_DAQP_INFINITY = 1e30


def daqp_delta(
    hessian: FloatArray, a: FloatArray, upper: FloatArray, lower: FloatArray, levels: NDArray[np.int_]
) -> FloatArray:
    """delta of the QP min 1/2 delta^T hessian delta s.t. lower <= a delta <= upper, solved by DAQP.

    All rows hard; if that fails, with SOFT_LAST rows present, first the SOFT rows soft, then every row but the HARD
    ones (``levels``: the :class:`~mobman.control.rows.base.Level` of each row).
    """
    return _daqp_solve(hessian, a, upper, lower, levels)[0]


def prioritized_delta(
    hessian: FloatArray,
    first_hessian: FloatArray,
    position_rows: FloatArray,
    a: FloatArray,
    upper: FloatArray,
    lower: FloatArray,
    levels: NDArray[np.int_],
) -> FloatArray:
    """delta of :func:`daqp_delta` with the end effector's position strictly before the other tasks.

    Two QPs on the rows: the first minimizes ``first_hessian`` (the position's and the inputs' terms, 2 W_e Phi_e^T
    Phi_e + 2 W_u I, ``position_rows`` = Phi_e), so the position gives way only as far as the rows force it; the
    second minimizes ``hessian`` (all the tasks' terms) with Phi_e delta held within :data:`POSITION_BAND` of the
    first one's (relative, absolute below 1; an exact equality leaves DAQP degenerate rows it may call infeasible)
    and the rows softened as the first needed them. When the second fails, the single QP of ``hessian``
    (:func:`daqp_delta`: the tasks by weight alone).
    """
    return _prioritized(hessian, first_hessian, position_rows, a, upper, lower, levels)[0]


def _prioritized(
    hessian: FloatArray,
    first_hessian: FloatArray,
    position_rows: FloatArray,
    a: FloatArray,
    upper: FloatArray,
    lower: FloatArray,
    levels: NDArray[np.int_],
) -> tuple[FloatArray, bool]:
    """(delta, whether the second QP solved) of :func:`prioritized_delta`."""
    import daqp  # the QP solver; a dependency of mobman (LimitedInput says so when it is missing)

    x1, sense = _daqp_solve(first_hessian, a, upper, lower, levels)
    kept = position_rows.dot(x1)
    band = POSITION_BAND * np.maximum(1.0, np.abs(kept))
    rows = np.vstack((a, position_rows))
    senses = np.concatenate((sense, np.zeros(len(kept), dtype=np.int32)))
    zero = np.zeros(len(hessian))
    x, _, flag, _ = daqp.solve(hessian, zero, rows, np.concatenate((upper, kept + band)),
                               np.concatenate((lower, kept - band)), senses, primal_tol=1e-10)  # fmt: skip
    if flag in (_OPTIMAL, _SOFT_OPTIMAL):
        return np.asarray(x, dtype=float), True
    return daqp_delta(hessian, a, upper, lower, levels), False


def _daqp_solve(
    hessian: FloatArray, a: FloatArray, upper: FloatArray, lower: FloatArray, levels: NDArray[np.int_]
) -> tuple[FloatArray, NDArray[np.int32]]:
    """(delta, the senses it was solved with) of :func:`daqp_delta`."""
    import daqp  # the QP solver; a dependency of mobman (LimitedInput says so when it is missing)

    zero = np.zeros(len(hessian))
    sense = np.zeros(len(levels), dtype=np.int32)
    x, _, flag, _ = daqp.solve(hessian, zero, a, upper, lower, sense, primal_tol=1e-10)
    if flag != _OPTIMAL and (levels == Level.SOFT_LAST).any():  # first soften the SOFT rows only
        sense[levels == Level.SOFT] = _SOFT
        x, _, flag, _ = daqp.solve(hessian, zero, a, upper, lower, sense, primal_tol=1e-10)
        flag = _OPTIMAL if flag == _SOFT_OPTIMAL else flag
    if flag != _OPTIMAL:  # the rows cannot all be met with the efforts: make them soft
        sense[levels != Level.HARD] = _SOFT
        x, _, flag, _ = daqp.solve(hessian, zero, a, upper, lower, sense, primal_tol=1e-10)
        if flag not in (_OPTIMAL, _SOFT_OPTIMAL):
            # a run reports it with the time and the partial log (mobman.sim.runner.Simulation.run)
            raise MobmanError(f"the limited whole-body QP failed (DAQP exit flag {flag})")
    return np.asarray(x, dtype=float), sense


def daqp_bounds(bound: FloatArray) -> FloatArray:
    """DAQP's representation of an absent bound: ``bound`` clipped to [-1e30, 1e30], in place."""
    return np.minimum(np.maximum(bound, -_DAQP_INFINITY, out=bound), _DAQP_INFINITY, out=bound)
