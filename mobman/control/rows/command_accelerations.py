"""Command-acceleration rows of the velocity-level QP: each rate command within a step of the last one sent.

    nu_prev - a_max T <= nu_cmd <= nu_prev + a_max T

nu_prev is the rate command the law sent one command period T [s] before (:meth:`CommandAccelerationRows.accept`;
a run starts from rest, nu_prev = 0), a_max each joint's command acceleration limit [rad/s^2 or m/s^2]
(:attr:`mobman.description.drive_profile.JointDrive.acceleration`). The commands then ramp instead of stepping: a
path that starts at full speed from rest is taken up at the drives' pace, and no drive is asked for a change its
effort cannot make (a step the drives' PI meets saturated at its effort, with an overshoot beyond the joint's rate
limit).

Where a drive profile gives no limit, :func:`drive_accelerations` gives one from the drive:

    a_max,j = min( s min_i (tau_max,i - c_i - |g_i(q0)|) / |M_ij|,  nud_max,j / T_lag ),   M = H0 + diag(a)

Joint j accelerating alone at a_j asks M_ij a_j of every joint i (of itself the most, on its own inertia plus its
drive's armature a_j; of the others their share of its reaction: on TIAGo arm_1's turn pushes on the wheels with
0.84 kg m^2, as much as the wheels' own inertia). The first bound keeps each of those within the share s
(:data:`ACCELERATION_SHARE`) of what joint i's effort limit tau_max,i leaves after its Coulomb friction c_i and its
weight at the start posture, g = S^T g(q0); the rest is kept for the joints moving together and the drives'
tracking. The second takes the joint from rest to its rate limit nud_max,j no faster than the
drives' lag T_lag (:data:`mobman.control.servo.DRIVE_LAG_PERIODS` / w_s): a command that changes faster is a step
to the drive, which overshoots it (by 13.5 % for one joint alone, more through the coupling). A joint with neither
limit gets none (inf).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from mobman._types import FloatArray
from mobman.control.rows.base import Bounds, Level, MatrixRows, RowState, selector
from mobman.errors import InputError

#: s of :func:`drive_accelerations`: the share of a drive's free effort a command change may ask for [1]. Measured on
#: TIAGo's figure-eight at 1 m/s (MuJoCo, its drives, 100 Hz, 20 ms, odometry with fixes): the true rates reach 1.023
#: of their limits with 0.5 and 1.004 with 0.35, for the same end-effector error (2.57 and 2.60 mm RMS).
ACCELERATION_SHARE = 0.35


def drive_accelerations(
    inertia: FloatArray,
    armature: FloatArray,
    effort: FloatArray,
    friction: FloatArray,
    weight: FloatArray,
    rate: FloatArray,
    lag_s: float,
) -> FloatArray:
    """a_max per joint (module docstring) [rad/s^2 or m/s^2], inf where none.

    Args:
        inertia: H0 = S^T M(q0) S at the start posture, (n, n) [kg m^2, kg].
        armature: a per joint [kg m^2, kg], (n,).
        effort: tau_max per joint [N m, N] (inf: none), (n,).
        friction: c per joint [N m, N], (n,).
        weight: g = S^T g(q0) per joint [N m, N], (n,).
        rate: nud_max per joint [rad/s, m/s] (inf: none), (n,).
        lag_s: T_lag, the drives' lag [s] (> 0).
    """
    free = np.asarray(effort, dtype=float) - np.asarray(friction, dtype=float) - np.abs(weight)
    free = np.maximum(free, 0.0)  # a joint whose weight and friction take its effort: no room at all
    coupling = np.abs(np.asarray(inertia, dtype=float) + np.diag(armature))  # |M_ij|
    with np.errstate(divide="ignore", invalid="ignore"):
        per_pair = np.where(coupling > 0.0, free[:, None] / coupling, math.inf)  # row i, column j; inf/x: inf
    by_effort = ACCELERATION_SHARE * np.min(np.where(np.isnan(per_pair), math.inf, per_pair), axis=0)
    by_lag = np.asarray(rate, dtype=float) / float(lag_s)
    return np.asarray(np.minimum(by_effort, by_lag), dtype=float)


class CommandAccelerationRows(MatrixRows):
    """The rows of every joint of nu with a finite command acceleration limit, on the rate command.

    Args:
        accelerations: a_max per joint of nu [rad/s^2 or m/s^2] (> 0; inf: none), (n_nu,).
        dt_s: T, the command period [s] (> 0).

    Attributes:
        joints: indices in nu of the rows' joints.
        step: their largest change per command, a_max T [rad/s or m/s].
        previous: the last rate command sent, (n_nu,).
    """

    name = "command accelerations"
    level = Level.SOFT
    counts_binding = False

    def __init__(self, accelerations: ArrayLike, *, dt_s: float):
        a = np.array(accelerations, dtype=float, ndmin=1)
        if a.ndim != 1 or np.isnan(a).any() or (a <= 0.0).any():
            raise InputError(f"command accelerations must be > 0 per joint (inf: none), got {a}")
        if not (math.isfinite(dt_s) and dt_s > 0.0):
            raise InputError(f"dt_s must be finite and > 0, got {dt_s!r}")
        self.joints = np.flatnonzero(np.isfinite(a))
        self.step = a[self.joints] * float(dt_s)
        self._rows = selector(self.joints)
        self.previous = np.zeros(len(a))
        super().__init__(np.eye(len(a))[self.joints])

    def reset(self) -> None:
        """A run starts from rest."""
        self.previous = np.zeros(len(self.previous))

    def accept(self, nu_cmd: FloatArray) -> None:
        """Take ``nu_cmd`` as the rate command sent this period."""
        self.previous = np.array(nu_cmd, dtype=float)

    def bounds(self, state: RowState) -> Bounds:
        """The unconstrained command's entries (``state.u_star``) and nu_prev -+ a_max T."""
        last = self.previous[self._rows]
        return Bounds(state.u_star[self._rows], last - self.step, last + self.step)
