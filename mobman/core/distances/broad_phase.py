"""A broad phase in the floor plane: which obstacles can be near a rectangle, from a sparse grid of cells.

Every period the distance model and Pr's detour need the obstacles near the robot, not all of them: a world of
10,000 obstacles far away should cost what an empty one does. :func:`floor_grid` files each obstacle's floor
bounding box (its floor shape, :func:`mobman.core.distances.floor.obstacle_floor_shape`, grown by its radius) in
the square cells of side ``cell_m`` it meets; :func:`near` returns the obstacles filed in the cells a query rectangle
meets, in increasing index order, a superset of those whose box meets the rectangle. The exact tests come after
it, so a run gives the same pairs, in the same order, with or without the grid.

The grid is sparse: only the cells that hold an obstacle are kept, as sorted cell keys with the obstacles of each
(a compressed row layout). An obstacle that meets more than :data:`MAX_CELLS` cells is not filed; it is a
candidate of every query (``always``), as are all obstacles of a world smaller than :data:`MIN_OBSTACLES`
(then :func:`floor_grid` gives None and the caller takes every obstacle). The compiled distances and detour read
the same arrays (:mod:`mobman.backends.native`), built here once.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np

from mobman._types import FloatArray, IntArray
from mobman.core.distances.floor import obstacle_floor_shape
from mobman.core.distances.shapes import ObstacleLike

#: A cell's side [m]: about a third of the robot's reach, so a query meets a few dozen cells.
CELL_M = 0.5
#: Below this many obstacles there is no grid: testing each is cheaper than a query.
MIN_OBSTACLES = 16
#: An obstacle whose box meets more cells than this is a candidate of every query instead of being filed.
MAX_CELLS = 1024
#: Cell indices are kept within +-2^20 (524 km at 0.5 m cells); a key is (ix + 2^20) 2^21 + (iy + 2^20).
_HALF_RANGE = 1 << 20


class FloorGrid(NamedTuple):
    """The obstacles filed by the floor cells their bounding boxes meet (:func:`floor_grid`).

    Attributes:
        cell_m: the cells' side [m].
        keys: the sorted keys of the cells that hold an obstacle (int64).
        starts: cell ``keys[j]`` holds ``members[starts[j]:starts[j + 1]]`` (int64, len(keys) + 1).
        members: obstacle indices, increasing within each cell (int64).
        always: the obstacles that are candidates of every query, increasing (int64).
        obstacles: how many obstacles the grid was built for.
    """

    cell_m: float
    keys: IntArray
    starts: IntArray
    members: IntArray
    always: IntArray
    obstacles: int


def floor_boxes(obstacles: Sequence[ObstacleLike]) -> FloatArray:
    """Each obstacle's floor bounding box, (N, 4): x_min, y_min, x_max, y_max in W [m]."""
    boxes = np.zeros((len(obstacles), 4))
    for row, obstacle in zip(boxes, obstacles):
        vertices, radius = obstacle_floor_shape(obstacle)
        row[:2], row[2:] = vertices.min(axis=0) - radius, vertices.max(axis=0) + radius
    return boxes


def _cell_range(low_m: float, high_m: float, cell_m: float) -> tuple[int, int]:
    """The cell indices [first, last] that [low, high] meets, clipped to the keys' range."""
    first = math.floor(low_m / cell_m) if math.isfinite(low_m) else -_HALF_RANGE
    last = math.floor(high_m / cell_m) if math.isfinite(high_m) else _HALF_RANGE - 1
    return max(first, -_HALF_RANGE), min(last, _HALF_RANGE - 1)


def _key(ix: IntArray | int, iy: IntArray | int) -> IntArray | int:
    return (ix + _HALF_RANGE) * (2 * _HALF_RANGE) + (iy + _HALF_RANGE)


def floor_grid(boxes: FloatArray, cell_m: float = CELL_M) -> FloorGrid | None:
    """The grid of ``boxes`` (:func:`floor_boxes`), or None for fewer than :data:`MIN_OBSTACLES` of them."""
    if len(boxes) < MIN_OBSTACLES:
        return None
    filed_keys: list[IntArray] = []
    filed_ids: list[IntArray] = []
    always: list[int] = []
    for k, (x0, y0, x1, y1) in enumerate(np.asarray(boxes, dtype=float).tolist()):
        (ix0, ix1), (iy0, iy1) = _cell_range(x0, x1, cell_m), _cell_range(y0, y1, cell_m)
        cells = (ix1 - ix0 + 1) * (iy1 - iy0 + 1)
        if cells > MAX_CELLS or max(abs(x0), abs(y0), abs(x1), abs(y1)) >= _HALF_RANGE * cell_m:
            always.append(k)
            continue
        ix, iy = np.meshgrid(np.arange(ix0, ix1 + 1), np.arange(iy0, iy1 + 1), indexing="ij")
        filed_keys.append(np.asarray(_key(ix.ravel(), iy.ravel()), dtype=np.int64))
        filed_ids.append(np.full(cells, k, dtype=np.int64))
    keys = np.concatenate(filed_keys) if filed_keys else np.zeros(0, dtype=np.int64)
    ids = np.concatenate(filed_ids) if filed_ids else np.zeros(0, dtype=np.int64)
    order = np.lexsort((ids, keys))  # by cell, then by obstacle
    keys, ids = keys[order], ids[order]
    unique, first = np.unique(keys, return_index=True)
    starts = np.append(first, len(keys)).astype(np.int64)
    return FloorGrid(float(cell_m), unique.astype(np.int64), starts, ids, np.array(always, dtype=np.int64), len(boxes))


def near(grid: FloorGrid, x_min: float, y_min: float, x_max: float, y_max: float) -> IntArray:
    """The candidates near the rectangle [x_min, x_max] x [y_min, y_max] in W [m]: increasing indices, each once.

    The obstacles filed in the cells the rectangle meets, and the ``always`` ones.
    """
    (ix0, ix1), (iy0, iy1) = _cell_range(x_min, x_max, grid.cell_m), _cell_range(y_min, y_max, grid.cell_m)
    if ix1 < ix0 or iy1 < iy0 or not len(grid.keys):
        return grid.always
    if (ix1 - ix0 + 1) * (iy1 - iy0 + 1) > len(grid.keys):  # a rectangle larger than the world's filed cells
        ix = grid.keys // (2 * _HALF_RANGE) - _HALF_RANGE
        iy = grid.keys % (2 * _HALF_RANGE) - _HALF_RANGE
        rows = np.flatnonzero((ix >= ix0) & (ix <= ix1) & (iy >= iy0) & (iy <= iy1))
    else:  # per column ix, the filed cells from (ix, iy0) to (ix, iy1) are consecutive keys
        columns = np.arange(ix0, ix1 + 1)
        first = np.searchsorted(grid.keys, _key(columns, iy0))
        last = np.searchsorted(grid.keys, _key(columns, iy1), side="right")
        spans = [np.arange(a, b) for a, b in zip(first.tolist(), last.tolist()) if b > a]
        rows = np.concatenate(spans) if spans else np.zeros(0, dtype=np.int64)
    if not len(rows):
        return grid.always
    parts = [grid.members[grid.starts[j] : grid.starts[j + 1]] for j in rows.tolist()]
    return np.unique(np.concatenate([grid.always, *parts]))


__all__ = ["CELL_M", "MAX_CELLS", "MIN_OBSTACLES", "FloorGrid", "floor_boxes", "floor_grid", "near"]
