"""What every row provider gives the limited law's QP, and the state it gives it for.

The QP of :mod:`mobman.control.constrained` chooses u near the unconstrained input u* subject to rows

    lower <= A u <= upper        (one row per limit; -inf or +inf where a side is absent)

Each provider holds one kind of row. The law first asks every provider for its :meth:`RowProvider.bounds`:
the values A u* of its rows at u* and their bounds. When every row holds at u* (within the tolerance of
:func:`within`), u* is returned as it is and no matrix is formed; otherwise the QP asks each provider for its
:meth:`RowProvider.matrix` A at the same state (the effort rows' A is H, formed only then).

Rows that cannot all be met are relaxed in the order of their :class:`Level`: efforts never, then the rate,
position and platform rows, then the clearances.
"""

from __future__ import annotations

import enum
from collections.abc import Callable, Sequence
from typing import NamedTuple, Protocol

import numpy as np

from mobman._types import FloatArray


class Level(enum.IntEnum):
    """How a row gives way when the rows cannot all be met together.

    Attributes:
        HARD: never relaxed (the efforts: with H positive definite they can always be met).
        SOFT: made soft first (rates, the platform, the velocity interface's twist and accelerations).
        SOFT_LAST: made soft only if softening the SOFT rows is not enough (positions: the physical stops; clearances).
    """

    HARD = 0
    SOFT = 1
    SOFT_LAST = 2


class RowState(NamedTuple):
    """The state the rows are formed for.

    Attributes:
        q: Pinocchio's configuration the law saw, (nq,).
        nu: the independent velocities the law saw [rad/s or m/s], (n_nu,).
        coords: the same configuration in minimal coordinates, (nv,).
        u_star: the unconstrained law's input u* = nu' [rad/s^2 or m/s^2], (n_nu,).
        tau_star: its torques tau* = H u* + S^T h [N m or N], (n_nu,).
        inertia: returns H = S^T M(q) S, (n_nu, n_nu); computed on the first call only.
    """

    q: FloatArray
    nu: FloatArray
    coords: FloatArray
    u_star: FloatArray
    tau_star: FloatArray
    inertia: Callable[[], FloatArray]


class Bounds(NamedTuple):
    """The rows of one provider at u*: ``lower <= values`` and ``values <= upper`` are what must hold.

    Attributes:
        values: A u*, (k,).
        lower: lower bounds, -inf where a row has none, (k,).
        upper: upper bounds, +inf where a row has none, (k,).
    """

    values: FloatArray
    lower: FloatArray
    upper: FloatArray


class RowProvider(Protocol):
    """One kind of row of the limited law's QP.

    Attributes:
        name: the kind, for messages and the record (``"efforts"``, ``"rates"``, ...).
        level: how its rows give way (:class:`Level`).
        counts_binding: whether the law reports how many of its rows bind at the solution
            (:attr:`mobman.control.constrained.Relaxation.clearance_rows`).
    """

    name: str
    level: Level
    counts_binding: bool

    def bounds(self, state: RowState) -> Bounds:
        """The values of its rows at u* and their bounds at ``state``."""
        ...

    def matrix(self, state: RowState) -> FloatArray:
        """A, (k, n_nu), of its rows on u at ``state``; asked after :meth:`bounds` at the same state."""
        ...


class MatrixRows:
    """Rows whose matrix A does not depend on the state (joint selections, the platform's rows).

    A u* is the values, and :meth:`matrix` returns A.
    """

    def __init__(self, matrix: FloatArray):
        self._matrix = np.array(matrix, dtype=float)
        self._matrix.flags.writeable = False

    def matrix(self, state: RowState) -> FloatArray:
        """A, constant."""
        return self._matrix


def stacked(bounds: Sequence[Bounds]) -> Bounds:
    """The rows of several providers as one :class:`Bounds`, in their order."""
    return Bounds(
        np.concatenate([b.values for b in bounds]),
        np.concatenate([b.lower for b in bounds]),
        np.concatenate([b.upper for b in bounds]),
    )


def selector(indices: np.ndarray) -> slice | np.ndarray:
    """``indices`` as a slice where they are consecutive (a view instead of a copy), else as they are."""
    n = len(indices)
    if n and np.array_equal(indices, np.arange(indices[0], indices[0] + n)):
        return slice(int(indices[0]), int(indices[0]) + n)
    return indices


def within(bounds: Bounds, tolerance: float) -> bool:
    """Whether ``lower - t s <= values <= upper + t s`` with s = max(1, |bound|) and t = ``tolerance``.

    A row counts as met when it is violated by at most ``tolerance`` relative to its bound (absolute below 1). An
    infinite side always holds.
    """
    values, lower, upper = bounds
    if not len(values):
        return True
    if (values >= lower).all() and (values <= upper).all():  # exactly within: the common case, no slack needed
        return True
    slack_lo = lower - tolerance * np.maximum(1.0, np.abs(lower))
    slack_hi = upper + tolerance * np.maximum(1.0, np.abs(upper))
    return bool((values >= slack_lo).all() and (values <= slack_hi).all())
