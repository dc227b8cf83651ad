"""Clearance rows: the platform and the arm keep off obstacles, the arm off itself (C1).

One row per pair within its influence distance, J_d S u >= -c - 2 k J_d S nu - k^2 (d - d_m); the formula and
its derivation are in :mod:`mobman.control.clearance` (:func:`mobman.control.clearance.barrier_rows`). The rows
give way last: only if softening the rate, position and platform rows is not enough. The law reports how many
bind at its solution.
"""

from __future__ import annotations

import numpy as np

from mobman._types import FloatArray
from mobman.control.clearance import ClearanceOptions, ClearanceRows, rows_source
from mobman.control.rows.base import Bounds, Level, RowState
from mobman.core.distances.model import DistanceModel
from mobman.errors import InputError


class ClearanceRowsProvider:
    """The rows (C1) of every pair ``distances`` finds within its influence.

    Args:
        distances: the distances to keep (:class:`mobman.core.distances.DistanceModel`, or its compiled twin).
        s_matrix: S, (nv, n_nu) (constant in mobman's coordinates).
        options: margins and barrier rates.

    Attributes:
        distances, options: as given.
        last: the rows at the last state asked (:class:`mobman.control.clearance.ClearanceRows`).
    """

    name = "clearances"
    level = Level.SOFT_LAST
    counts_binding = True

    def __init__(self, distances: DistanceModel, s_matrix: FloatArray, options: ClearanceOptions):
        self.distances = distances
        self.options = options
        self._s = np.asarray(s_matrix, dtype=float)
        self._source = rows_source(distances)
        self.last: ClearanceRows | None = None

    def bounds(self, state: RowState) -> Bounds:
        """J_d S u* of each pair and its lower bound (no upper bound)."""
        rows = self._source(state.q, state.nu, self._s, self.options)
        self.last = rows
        lower = rows.lower
        return Bounds(rows.matrix.dot(state.u_star), lower, np.full(len(lower), np.inf))

    def matrix(self, state: RowState) -> FloatArray:
        """J_d S of each pair at the state of the last :meth:`bounds`."""
        if self.last is None:
            raise InputError("the clearance rows' matrix is asked before their bounds (bounds() first)")
        return self.last.matrix
