"""Where a plan's solve starts: the decision vector x = (z_0..z_N, u_0..u_{N-1}, s_0..s_N) of the plan's problem.

* :func:`shifted_start`: the last plan shifted by the whole nodes since it was made (a warm start);
* :func:`held_start`: P0 held where it is, no inputs (a cold start);
* :func:`lateral_start`: P0 placed so that Pr runs beside the hand's predicted path, ``offset_m`` to its left
  (negative: its right), its heading along the hand's travel, blended in from the state now over
  :data:`BLEND_S`. The solver is local: a warm plan that went into a pocket stays there. Started beside the path
  on either side, the same problem finds the ways round, and the cheapest plan is kept
  (:meth:`mobman.planning.ocp.PlatformOcp.solve`).

The slacks start at 0; the states need not satisfy the dynamics (the solver closes the gaps).
"""

from __future__ import annotations

import math

import numpy as np

from mobman._types import FloatArray
from mobman.se2 import rotate

#: How long the lateral start takes to go from the state now onto its track beside the hand's path [s].
BLEND_S = 1.5
#: A hand's step below this [m] gives no direction: the heading is kept.
STILL_M = 1e-6


def held_start(z0: FloatArray, nodes: int, n_controls: int) -> FloatArray:
    """P0 held at ``z0`` at every node, no inputs, no slacks (``n_controls``: 2 N)."""
    return np.concatenate((np.tile(z0, nodes + 1), np.zeros(n_controls + 2 * (nodes + 1))))


def shifted_start(x: FloatArray, elapsed_s: float, z0: FloatArray, nodes: int, dt_s: float) -> FloatArray:
    """The solution ``x`` of a plan made ``elapsed_s`` [s] ago, shifted by the whole nodes since.

    Its first node is ``z0``; the nodes shifted in repeat the last state with no input.
    """
    n = nodes
    shift = min(max(int(round(elapsed_s / dt_s)), 0), n)
    states = x[: 5 * (n + 1)].reshape(n + 1, 5)
    controls = x[5 * (n + 1) : 5 * (n + 1) + 2 * n].reshape(n, 2)
    states = np.vstack((states[shift:], np.repeat(states[-1:], shift, axis=0)))
    controls = np.vstack((controls[shift:], np.zeros((shift, 2))))
    states[0] = z0
    return np.concatenate((states.ravel(), controls.ravel(), np.zeros(2 * (n + 1))))


def lateral_start(
    z0: FloatArray, hand_m: FloatArray, offset_m: float, reference_point_m: FloatArray, nodes: int, dt_s: float
) -> FloatArray:
    """P0's states with Pr ``offset_m`` [m] left of the hand's path (module docstring), no inputs, no slacks.

    ``hand_m`` (N+1, 4): the hand's (x, y) [m] and unit direction of travel at the nodes, as the plan's problem takes
    it; ``reference_point_m``: Pr (x, y) in P [m].
    """
    n = nodes
    hand = np.asarray(hand_m, dtype=float)
    heading = np.empty(n + 1)
    last = float(z0[2])
    for k in range(n + 1):  # the hand's direction, unwrapped from P0's heading now; kept where the hand is still
        dx, dy = hand[k, 2:4]
        if math.hypot(dx, dy) > STILL_M:
            last += math.remainder(math.atan2(dy, dx) - last, math.tau)
        heading[k] = last
    pr_w = rotate(heading, reference_point_m)  # Pr - P0 in W at each node
    track_x = hand[:, 0] - offset_m * hand[:, 3] - pr_w[:, 0]
    track_y = hand[:, 1] + offset_m * hand[:, 2] - pr_w[:, 1]
    w = np.clip(np.arange(n + 1) * dt_s / BLEND_S, 0.0, 1.0)
    states = np.zeros((n + 1, 5))
    states[:, 0] = (1.0 - w) * z0[0] + w * track_x
    states[:, 1] = (1.0 - w) * z0[1] + w * track_y
    states[:, 2] = (1.0 - w) * z0[2] + w * heading
    speed = np.linalg.norm(np.diff(states[:, :2], axis=0), axis=1) / dt_s
    states[:-1, 3] = speed
    states[-1, 3] = speed[-1]
    states[:-1, 4] = np.diff(states[:, 2]) / dt_s
    states[0] = z0
    return np.concatenate((states.ravel(), np.zeros(2 * n + 2 * (n + 1))))
