"""Command-clearance rows of the velocity-level QP: the platform and the arm keep off obstacles, the arm off itself.

For each pair within its influence distance, with d its distance, d_m its margin and J_d its distance Jacobian
(:mod:`mobman.core.distances`), the first-order barrier

    J_d S nu_cmd >= -k (d + T J_d S nu - d_m)

makes d' >= -k (d - d_m) for a robot whose joints follow their commands at once (T = 0): a pair closes no faster
than exp(-k t) towards its margin. The drives follow a new command only after a lag, during which the pair goes on
closing at its measured rate J_d S nu: T [s] (``lag_s``) counts that distance against the pair's headroom.

With command acceleration limits a_j (:mod:`mobman.control.rows.command_accelerations`) a pair's closing cannot be
stopped at once either: its rate J_d S nu changes by at most sum_j |(J_d S)_j| a_j per second. As for the joint
positions (:mod:`mobman.control.rows.command_positions`) the barrier is then also a braking curve: with
h = d + T J_d S nu - d_m > 0

    J_d S nu_cmd >= -min(k h, sqrt(c h)),   c = sum_j |(J_d S)_j| a_j / 2

With a base controller's profile the wheels cannot brake at each one's own limit: the twist (v, omega) changes by at
most (a_v, a_omega), its deceleration limits, so the wheels' share of c is |J_d S_w W| (a_v, a_omega) / 2 instead
(S_w the wheels' columns, W the wheel rates per unit twist), the bound a straight approach meets (before, the wheels'
own limit, sized for turning and accelerating at once, let TIAGo reach a post at 0.83 m/s it could not stop from).

k and d_m are those of the torque law's rows (C1 of :mod:`mobman.control.clearance`: ``barrier_rate`` for the
footprint's pairs, ``arm_barrier_rate`` for the arm's, the margins of
:class:`mobman.control.clearance.ClearanceOptions`). The rows give way last, and the law reports how many bind.
"""

from __future__ import annotations

import numpy as np

from mobman._types import FloatArray
from mobman.control.clearance import ClearanceOptions, pair_constants
from mobman.control.rows.base import Bounds, Level, RowState
from mobman.core.distances.model import DistanceModel
from mobman.errors import InputError


class CommandClearanceRows:
    """The rows of every pair ``distances`` finds within its influence, on the rate command.

    Args:
        distances: the distances to keep (:class:`mobman.core.distances.model.DistanceModel`, or its compiled twin).
        s_matrix: S, (nv, n_nu).
        options: margins and barrier rates.
        lag_s: T, how long the drives take to follow a new command [s] (>= 0; 0: at once).
        accelerations: the command acceleration limit a_j per joint of nu [rad/s^2 or m/s^2] (inf: none), for the
            braking curves; None: none.
        twist_braking: with ``accelerations``: the base profile's deceleration limits (a_v [m/s^2], a_omega
            [rad/s^2]) and W, the wheel rates per unit twist (2, 2), for the wheels' share of the braking curves
            (module docstring); None: the wheels' own a_j.

    Attributes:
        distances, options, lag_s: as given.
        last_matrix: J_d S of the pairs at the last state asked, (m, n_nu).
    """

    name = "command clearances"
    level = Level.SOFT_LAST
    counts_binding = True

    def __init__(
        self,
        distances: DistanceModel,
        s_matrix: FloatArray,
        options: ClearanceOptions,
        lag_s: float = 0.0,
        accelerations: FloatArray | None = None,
        twist_braking: tuple[tuple[float, float], FloatArray] | None = None,
    ):
        self.distances, self.options, self.lag_s = distances, options, float(lag_s)
        self._accelerations = None if accelerations is None else np.asarray(accelerations, dtype=float)
        self._twist_braking = None
        if twist_braking is not None and self._accelerations is not None:
            limits, wheels_from_twist = twist_braking
            self._twist_braking = (np.asarray(limits, dtype=float), np.asarray(wheels_from_twist, dtype=float))
        self._s = np.asarray(s_matrix, dtype=float)
        self.last_matrix: FloatArray | None = None

    def rows(self, q: FloatArray, nu: FloatArray) -> tuple[FloatArray, FloatArray]:
        """(J_d S, -k (d + T J_d S nu - d_m)) of each pair at (q, nu): the rows J_d S nu_cmd >= lower, (m, n_nu), (m,).

        Also kept as :attr:`last_matrix`.
        """
        found = self.distances.evaluate(q, self._s.dot(nu))
        if not found.kinds:
            self.last_matrix = np.zeros((0, self._s.shape[1]))
            return self.last_matrix, np.zeros(0)
        jac = np.asarray(found.jacobians).dot(self._s)
        margin, two_k, _ = pair_constants(found.kinds, self.options)
        self.last_matrix = jac
        lag = self.lag_s * jac.dot(nu)  # how far each pair closes before the drives follow a new command
        headroom = np.asarray(found.distances_m) + lag - margin
        closing = 0.5 * two_k * headroom  # k h
        if self._accelerations is not None:  # the braking curve sqrt(c h) where h > 0 (module docstring)
            with np.errstate(invalid="ignore"):
                if self._twist_braking is None:
                    c = 0.5 * np.abs(jac).dot(self._accelerations)  # inf where a joint without a limit moves the pair
                else:  # the wheels' share through the twist's deceleration limits
                    limits, wheels_from_twist = self._twist_braking
                    wheels = np.abs(jac[:, :2].dot(wheels_from_twist)).dot(limits)
                    c = 0.5 * (wheels + np.abs(jac[:, 2:]).dot(self._accelerations[2:]))
            braking = np.sqrt(np.where(np.isnan(c), np.inf, c) * np.maximum(headroom, 0.0))
            closing = np.where(headroom > 0.0, np.minimum(closing, braking), closing)
        return jac, -closing

    def bounds(self, state: RowState) -> Bounds:
        """J_d S nu* of each pair and its lower bound -k (d + T J_d S nu - d_m) (no upper bound)."""
        jac, lower = self.rows(state.q, state.nu)
        return Bounds(jac.dot(state.u_star), lower, np.full(len(lower), np.inf))

    def matrix(self, state: RowState) -> FloatArray:
        """J_d S of each pair at the state of the last :meth:`bounds`."""
        if self.last_matrix is None:
            raise InputError("the clearance rows' matrix is asked before their bounds (bounds() first)")
        return self.last_matrix
