"""Where a plan's solve starts (mobman.planning.starts): the warm shift, the cold hold, the tracks beside the path."""

from __future__ import annotations

import math

import numpy as np

from mobman.core.platform_plan import platform_point
from mobman.planning.starts import BLEND_S, held_start, lateral_start, shifted_start

PR_M = np.array([0.626, -0.077])
NODES, DT_S = 30, 0.2


def _split(x):
    states = x[: 5 * (NODES + 1)].reshape(NODES + 1, 5)
    controls = x[5 * (NODES + 1) : 5 * (NODES + 1) + 2 * NODES].reshape(NODES, 2)
    return states, controls, x[5 * (NODES + 1) + 2 * NODES :]


def test_a_start_beside_the_path_puts_pr_at_its_offset_left_of_the_hand_after_its_blend():
    """The hand along +Y at 0.3 m/s from where Pr is: past the blend, Pr is 0.45 m to the hand's left (-X), P0's
    heading is the hand's (pi/2, unwrapped from the start's 0) and its speed the hand's; before, P0 blends in from the
    state now, which is the first node. No inputs, no slacks: the same length as a cold start."""
    z0 = np.array([0.0, 0.0, 0.0, 0.0, 0.0])
    taus = DT_S * np.arange(NODES + 1)
    hand = np.column_stack((np.full_like(taus, PR_M[0]), PR_M[1] + 0.3 * taus, 0 * taus, np.ones_like(taus)))
    x = lateral_start(z0, hand, 0.45, PR_M, NODES, DT_S)
    assert x.shape == held_start(z0, NODES, 2 * NODES).shape
    states, controls, slacks = _split(x)
    np.testing.assert_array_equal(states[0], z0)
    assert not controls.any() and not slacks.any()
    past = taus >= BLEND_S
    assert past.sum() > NODES // 2
    for state, h in zip(states[past], hand[past]):
        np.testing.assert_allclose(platform_point(state, PR_M), (h[0] - 0.45, h[1]), atol=1e-12)
        assert state[2] == math.pi / 2
    np.testing.assert_allclose(states[past][:-1, 3], 0.3, atol=1e-12)
    right = _split(lateral_start(z0, hand, -0.45, PR_M, NODES, DT_S))[0]
    np.testing.assert_allclose(platform_point(right[-1], PR_M), (hand[-1, 0] + 0.45, hand[-1, 1]), atol=1e-12)


def test_a_still_hand_keeps_the_heading_the_platform_has():
    z0 = np.array([0.1, 0.2, 2.5, 0.0, 0.0])
    hand = np.tile([PR_M[0], PR_M[1], 0.0, 0.0], (NODES + 1, 1))
    states = _split(lateral_start(z0, hand, 0.3, PR_M, NODES, DT_S))[0]
    np.testing.assert_allclose(states[:, 2], 2.5)


def test_a_warm_start_is_the_last_plan_moved_on_by_its_whole_nodes():
    """A plan made 2.4 node spacings ago moves on by 2 nodes: its node 2 is now the first (replaced by the state
    now), the last node is repeated twice, the inputs shifted in are zero and the slacks start at 0."""
    states = np.arange(5 * (NODES + 1), dtype=float).reshape(NODES + 1, 5)
    controls = 1.0 + np.arange(2 * NODES, dtype=float).reshape(NODES, 2)
    x = np.concatenate((states.ravel(), controls.ravel(), np.ones(2 * (NODES + 1))))
    z0 = np.full(5, -1.0)
    moved, inputs, slacks = _split(shifted_start(x, 2.4 * DT_S, z0, NODES, DT_S))
    np.testing.assert_array_equal(moved[0], z0)
    np.testing.assert_array_equal(moved[1 : NODES - 1], states[3 : NODES + 1])
    np.testing.assert_array_equal(moved[-2:], np.repeat(states[-1:], 2, axis=0))
    np.testing.assert_array_equal(inputs[: NODES - 2], controls[2:])
    assert not inputs[NODES - 2 :].any() and not slacks.any()
