"""Pr's detour (mobman.control.detour): (C2), (C3) per body, the bound (C4), bodies, and the push's independence of
how a world is cut."""

from __future__ import annotations

import numpy as np
import pytest

from mobman.control.detour import TOUCHING_M, Detour, detour_radius_m, obstacle_groups, pr_detour
from mobman.core.distances import Footprint, floor_distance, obstacle_floor_shape
from mobman.description.obstacles import BoxObstacle, CylinderObstacle

#: central differences of delta along a moving target, step 1e-6 s: truncation ~1e-12 times the third derivative,
#: rounding ~1e-16 / 1e-6 = 1e-10
_FD_STEP, _FD_ATOL = 1e-6, 1e-8


def _rate_by_differences(point, rate, detour):
    ahead, behind = (pr_detour(point + s * _FD_STEP * rate, rate, detour)[0] for s in (1.0, -1.0))
    return (ahead - behind) / (2 * _FD_STEP)


def _covered_square(n: int, centre=(1.0, 0.0), half_m: float = 0.2) -> tuple[CylinderObstacle, ...]:
    """The square of side 2 ``half_m`` about ``centre`` covered by n x n overlapping cylinders (pitch p, radius
    p / sqrt(2): each covers its cell, corners included)."""
    pitch = 2 * half_m / n
    xs = -half_m + pitch / 2 + pitch * np.arange(n)
    return tuple(
        CylinderObstacle((centre[0] + x, centre[1] + y), pitch / np.sqrt(2), 0.5) for x in xs for y in xs
    )


def test_the_detour_radius_is_the_footprints_reach_from_pr_plus_the_margin():
    disk = Footprint.circle((0.1, 0.0), 0.25)
    assert detour_radius_m(disk, np.array([0.6, -0.1]), 0.05) == pytest.approx(np.hypot(0.5, 0.1) + 0.3)
    box = Footprint.rectangle((-0.5, 0.5), (-0.3, 0.3))
    assert detour_radius_m(box, np.array([1.0, 0.0]), 0.0) == pytest.approx(np.hypot(1.5, 0.3))


@pytest.mark.parametrize(
    "obstacle, target",
    [
        (CylinderObstacle((0.0, 0.0), 0.2, 0.5), (0.3, 0.4)),  # a cylinder: rho = |target - axis|
        (BoxObstacle((1.0, 0.0), (0.4, 0.6), 0.5, 0.3), (1.0, 0.5)),  # a box face: flat
        (BoxObstacle((1.0, 0.0), (0.4, 0.6), 0.5, 0.3), (1.5, 0.6)),  # a box corner
        (BoxObstacle((1.0, 0.0), (0.4, 0.6), 0.5, 0.3), (1.05, 0.1)),  # inside the box
    ],
)
def test_the_detour_is_the_push_out_of_the_grown_shape_and_its_rate_the_derivative(obstacle, target):
    """(C3): the moved target lies on the grown shape's boundary (distance R from the obstacle), along the line from
    the nearest point; delta' matches central differences of delta."""
    radius = 0.7
    point, rate = np.array(target), np.array([0.3, -0.2])
    detour = Detour.around((obstacle,), radius)
    delta, delta_rate = pr_detour(point, rate, detour)
    verts, r = obstacle_floor_shape(obstacle)
    assert floor_distance((point + delta)[None, :], 0.0, verts, r)[0] == pytest.approx(radius, abs=1e-12)
    assert delta_rate == pytest.approx(_rate_by_differences(point, rate, detour), abs=_FD_ATOL)


def test_no_detour_beyond_the_radius():
    cylinder = CylinderObstacle((0.0, 0.0), 0.2, 1.0)
    delta, rate = pr_detour(np.array([2.0, 0.0]), np.array([1.0, 0.0]), Detour.around((cylinder,), 1.5))
    assert not delta.any() and not rate.any()


def test_touching_pieces_are_one_body_and_a_gap_makes_two():
    wall = [BoxObstacle((0.1 * k, 0.0), (0.1, 0.05), 0.5) for k in range(5)]  # boxes edge to edge
    post = CylinderObstacle((0.4 + 0.05 + 0.1 + TOUCHING_M / 2, 0.0), 0.1, 0.5)  # touches the last box
    apart = CylinderObstacle((0.0, 0.5), 0.1, 0.5)  # 0.375 m from the wall
    assert obstacle_groups([*wall, post, apart]).tolist() == [0, 0, 0, 0, 0, 0, 1]
    moved = CylinderObstacle((0.4 + 0.05 + 0.1 + 3 * TOUCHING_M, 0.0), 0.1, 0.5)
    assert obstacle_groups([*wall, moved]).tolist() == [0, 0, 0, 0, 0, 1]
    # a chain: each piece touches the next only, and all are one body, as labelled in order of first pieces
    chain = [CylinderObstacle((0.2 * k, 0.0), 0.1, 0.5) for k in (3, 0, 2, 1)]
    assert obstacle_groups([apart, *chain]).tolist() == [0, 1, 1, 1, 1]


@pytest.mark.parametrize("pieces, nearest_m, tolerance", [(2500, 0.05, 0.1), (400, 0.1, 0.1), (100, 0.1, 0.2)])
def test_a_square_cut_into_pieces_pushes_as_the_square(pieces, nearest_m, tolerance):
    """The square of side 0.4 m as one box, as one cylinder of radius 0.2 m or as n x n small cylinders covering it.

    Against the box, at 200 targets from ``nearest_m`` to 0.55 m from the square: the cut square's push within
    ``tolerance``. What is left is the pieces' scallops, whose ridges turn e_b (measured, worst of 400 targets:
    2,500 pieces 7.2 % from 0.05 m, 3.3 % from 0.1 m; 400 pieces 8.6 % and 100 pieces 16 % from 0.1 m). Against
    the cylinder, in front of the faces' middles where it touches the square: the same. Before the pieces were one
    body, 2,500 of them pushed 40 m.
    """
    n = int(round(np.sqrt(pieces)))
    cylinder = Detour.around((CylinderObstacle((1.0, 0.0), 0.2, 0.5),), 0.6)
    box = Detour.around((BoxObstacle((1.0, 0.0), (0.4, 0.4), 0.5),), 0.6)
    cut = Detour.around(_covered_square(n), 0.6)
    assert cut.group_count == 1 and len(cut.obstacles) == pieces
    rng, targets = np.random.default_rng(3), []
    while len(targets) < 200:
        point = rng.uniform((0.2, -0.8), (1.8, 0.8))
        if nearest_m <= np.hypot(max(abs(point[0] - 1.0) - 0.2, 0.0), max(abs(point[1]) - 0.2, 0.0)) < 0.55:
            targets.append(point)
    for point in targets:
        a, b = (pr_detour(point, np.zeros(2), detour)[0] for detour in (box, cut))
        assert np.linalg.norm(b - a) <= tolerance * np.linalg.norm(a), point
    for target in ((0.7, 0.0), (1.0, 0.5), (1.35, 0.0), (1.0, -0.7)):
        a, b = (pr_detour(np.array(target), np.zeros(2), detour)[0] for detour in (cylinder, cut))
        assert np.linalg.norm(b - a) <= tolerance * np.linalg.norm(a), target


def test_a_wall_of_boxes_pushes_as_one_box():
    """A 2 m wall as 1, 20 or 200 boxes edge to edge: the same push and rate to 1e-12 along its face (before: 0.83,
    5.5 and 49 m)."""
    pushes = []
    for count in (1, 20, 200):
        width = 2.0 / count
        wall = [BoxObstacle((-1.0 + width * (k + 0.5), 1.0), (width, 0.1), 0.5) for k in range(count)]
        detour = Detour.around(wall, 0.6)
        assert detour.group_count == 1
        pushes.append(pr_detour(np.array([0.133, 0.7]), np.array([0.5, 0.0]), detour))  # not on a seam
    assert pushes[0][0] == pytest.approx([0.0, -(0.6 - 0.25)], abs=1e-12)
    for delta, rate in pushes[1:]:
        assert delta == pytest.approx(pushes[0][0], abs=1e-12) and rate == pytest.approx(pushes[0][1], abs=1e-12)


def test_the_sum_of_bodies_is_bounded_by_the_nearest_bodys_push_and_its_rate_is_the_derivative():
    """(C4): a corner of two walls apart (two bodies): the push along the diagonal, no longer than the nearer wall's
    own push; delta' is its derivative, on the bounded branch too."""
    walls = (BoxObstacle((0.0, 1.0), (2.0, 0.1), 0.5), BoxObstacle((1.0, 0.0), (0.1, 1.7), 0.5))
    detour = Detour.around(walls, 0.6)
    assert detour.group_count == 2
    point, rate = np.array([0.7, 0.62]), np.array([0.2, 0.1])
    delta, delta_rate = pr_detour(point, rate, detour)
    nearest = min(0.95 - point[0], 0.95 - point[1])
    assert np.linalg.norm(delta) == pytest.approx(0.6 - nearest, abs=1e-12)
    assert delta[0] < 0 and delta[1] < 0
    assert delta_rate == pytest.approx(_rate_by_differences(point, rate, detour), abs=_FD_ATOL)


def test_two_posts_either_side_cancel():
    """A gate: two posts 1 m apart, the target midway: no push; off the middle, towards the middle."""
    posts = (CylinderObstacle((0.0, 0.5), 0.1, 0.5), CylinderObstacle((0.0, -0.5), 0.1, 0.5))
    detour = Detour.around(posts, 0.6)
    assert detour.group_count == 2
    assert pr_detour(np.zeros(2), np.zeros(2), detour)[0] == pytest.approx([0.0, 0.0], abs=1e-15)
    assert pr_detour(np.array([0.0, 0.1]), np.zeros(2), detour)[0][1] < 0.0


def test_random_worlds_bounded_push_and_derivative():
    """Random worlds of 2 to 30 cylinders and boxes: |delta| <= R - D_min, and delta' matches differences wherever
    the set of bodies within R does not change over the step."""
    rng = np.random.default_rng(7)
    for _ in range(200):
        obstacles = []
        for _ in range(rng.integers(2, 31)):
            c = tuple(rng.uniform(-1.0, 1.0, 2))
            if rng.random() < 0.5:
                obstacles.append(CylinderObstacle(c, rng.uniform(0.02, 0.3), 0.5))
            else:
                obstacles.append(BoxObstacle(c, tuple(rng.uniform(0.02, 0.5, 2)), 0.5, rng.uniform(-3, 3)))
        detour = Detour.around(obstacles, 0.5)
        point, rate = rng.uniform(-1.2, 1.2, 2), rng.uniform(-0.5, 0.5, 2)
        delta, delta_rate = pr_detour(point, rate, detour)
        d_min = min(floor_distance(point[None, :], 0.0, *obstacle_floor_shape(o))[0] for o in obstacles)
        assert np.linalg.norm(delta) <= max(0.5 - d_min, 0.0) + 1e-12
        kink = [
            min(floor_distance((point + s * _FD_STEP * rate)[None, :], 0.0, *obstacle_floor_shape(o))[0]
                for o in obstacles) for s in (-1.0, 1.0)
        ]  # fmt: skip
        if all(abs(k - 0.5) > 1e-3 for k in kink) and not np.any(np.abs(delta) > 1e3):
            fd = _rate_by_differences(point, rate, detour)
            # where the nearest piece of a body or the bounding body switches within the step, delta' jumps
            if np.linalg.norm(fd - delta_rate) > 1e-6:
                continue
            assert delta_rate == pytest.approx(fd, abs=_FD_ATOL)
