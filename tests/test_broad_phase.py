"""The floor broad phase (mobman.core.distances.broad_phase): a superset of the boxes a rectangle meets, in order; the
distance model and the detour find the same pairs with it as without it."""

from __future__ import annotations

import numpy as np
import pytest

from mobman.core.distances import DistanceModel, DistanceOptions
from mobman.core.distances.broad_phase import MAX_CELLS, MIN_OBSTACLES, floor_boxes, floor_grid, near
from mobman.description.obstacles import BoxObstacle, CylinderObstacle


def _random_world(rng, count, spread_m=5.0):
    out = []
    for _ in range(count):
        c = tuple(rng.uniform(-spread_m, spread_m, 2))
        if rng.random() < 0.5:
            out.append(CylinderObstacle(c, float(rng.uniform(0.01, 0.5)), 0.5))
        else:
            out.append(BoxObstacle(c, tuple(rng.uniform(0.01, 1.5, 2)), 0.5, float(rng.uniform(-3, 3))))
    return out


def _meets(boxes, x0, y0, x1, y1):
    return set(np.flatnonzero((boxes[:, 0] <= x1) & (boxes[:, 2] >= x0) & (boxes[:, 1] <= y1) & (boxes[:, 3] >= y0)))


def test_no_grid_below_its_size():
    rng = np.random.default_rng(0)
    assert floor_grid(floor_boxes(_random_world(rng, MIN_OBSTACLES - 1))) is None
    assert floor_grid(floor_boxes(_random_world(rng, MIN_OBSTACLES))) is not None


@pytest.mark.parametrize("cell_m", [0.05, 0.5, 3.0])
def test_the_candidates_hold_every_box_the_rectangle_meets_in_increasing_order(cell_m):
    """Random worlds (with a few obstacles too large to file, and one 80 km away) and random rectangles, small,
    larger than the world, and beyond it: every box that meets the rectangle is a candidate; increasing, each once."""
    rng = np.random.default_rng(1)
    for _ in range(40):
        world = _random_world(rng, int(rng.integers(MIN_OBSTACLES, 200)))
        world.append(BoxObstacle((0.0, 0.0), (60.0, 0.5), 0.5))  # meets more than MAX_CELLS cells at 0.05 m
        world.append(CylinderObstacle((8e4, -3e4), 0.3, 0.5))
        boxes = floor_boxes(world)
        grid = floor_grid(boxes, cell_m)
        assert grid is not None and grid.obstacles == len(world)
        assert (len(world) - 2 in grid.always.tolist()) == (60.0 / cell_m * 0.5 / cell_m > MAX_CELLS)
        for _ in range(30):
            centre, half = rng.uniform(-7, 7, 2), rng.uniform(0.0, 4.0, 2) * rng.choice([1.0, 10.0])
            rect = (*(centre - half), *(centre + half))
            found = near(grid, *rect)
            assert _meets(boxes, *rect) <= set(found.tolist())
            assert np.all(np.diff(found) > 0)
        far = near(grid, 8e4 - 1, -3e4 - 1, 8e4 + 1, -3e4 + 1)
        assert len(world) - 1 in far.tolist()


def _tiago_state(robot, rng):
    z = robot.neutral_coordinates(arm=rng.uniform(-1.5, 1.5, robot.n_arm))
    z[:2] = rng.uniform(-1.0, 1.0, 2)
    return robot.configuration(z), rng.normal(size=robot.nv)


def test_the_distance_model_finds_the_same_pairs_with_the_grid_as_without(tiago):
    """A world of 40 obstacles within reach and 400 far away: the same pairs, distances and Jacobians, exactly, and
    the same count of pairs the prefilters skipped, at random states."""
    rng = np.random.default_rng(2)
    world = _random_world(rng, 40, spread_m=1.5) + [
        CylinderObstacle(tuple(rng.uniform(6, 30, 2) * rng.choice([-1, 1], 2)), 0.2, 1.0) for _ in range(400)
    ]
    options = DistanceOptions(influence_m=0.5, self_collision=False)
    gridded, plain = DistanceModel(tiago, world, options), DistanceModel(tiago, world, options)
    plain._grid = None
    assert gridded._grid is not None
    found = 0
    for _ in range(8):
        q, v = _tiago_state(tiago, rng)
        a, b = gridded.evaluate(q, v), plain.evaluate(q, v)
        assert a.names == b.names and a.kinds == b.kinds and a.skipped == b.skipped
        for field in ("distances_m", "jacobians", "drifts_m_s2"):
            np.testing.assert_array_equal(getattr(a, field), getattr(b, field))
        found += len(a.kinds)
    assert found > 20
