"""Position rows (mobman.control.rows.positions) against the barrier property they exist for.

* The closed loop q'' = bound(q, q'), the input held on the row's bound, is integrated by RK4 at 1e-4 s for 0.3 s
  for every position-limited joint of TIAGo at once (the provider evaluated at every stage), from states
  approaching the limit no faster than k h (h the headroom to the limit moved inside by the margin; the limits read
  from Pinocchio's model). The headroom stays > 0 with no tolerance: the exact loop is
  h(t) = (h0 + (h0' + k h0) t) e^(-k t) > 0, RK4 follows it to a relative 1e-9 (checked; observed 4e-12, its
  global error at k dt = 2e-3), and the smallest headroom met, e^(-6) 1e-3 = 2.5e-6, is far above the rounding
  of q (~1e-15). A joint approaching at 3 k h crosses by the exact 2 e^(-1.5) h0 (to 1e-6 relative: the minimum
  is sampled every 1e-4 s), so the check can fail.
* Upper rows have -inf lower sides and lower rows +inf upper sides; the matrix picks the limited joints' entries of
  u (the joints found from the model's limits), and each row moves with its own joint's position (found through
  Pinocchio's q, not the minimal coordinates) by -k^2 and with its rate by -2 k.
"""

import math

import numpy as np
import pytest

from mobman.control.constrained import LimitOptions, limit_rows
from mobman.control.rows.base import Level, RowState
from mobman.control.rows.positions import PositionRows
from mobman.core.constraints import RollingConstraints
from mobman.description.limits import urdf_limits

K = 20.0
MARGIN = 1e-3
DT = 1e-4
DURATION_S = 0.3


def _rows(robot, limits=None):
    limits = limits or urdf_limits(robot)
    options = LimitOptions(position_rate=K, position_margin=MARGIN)
    rows = limit_rows(robot, limits, RollingConstraints(robot).base_from_wheels, dt_s=1e-3, options=options)
    (positions,) = [r for r in rows if isinstance(r, PositionRows)]
    return positions


def _model_limits(robot):
    """(joints with an upper limit, their limits, joints with a lower limit, theirs), from Pinocchio's model."""
    m = robot.model
    up, up_at, lo, lo_at = [], [], [], []
    for j, name in enumerate(robot.nu_joint_names):
        joint = m.joints[m.getJointId(name)]
        if joint.nq != 1:  # continuous: no position limit
            continue
        hi, low = float(m.upperPositionLimit[joint.idx_q]), float(m.lowerPositionLimit[joint.idx_q])
        if abs(hi) < 1e10:
            up.append(j)
            up_at.append(hi)
        if abs(low) < 1e10:
            lo.append(j)
            lo_at.append(low)
    return np.array(up), np.array(up_at), np.array(lo), np.array(lo_at)


def _closed_loop(robot, rows, side, headroom0, approach0):
    """The smallest headroom over the run and the largest deviation from the exact loop, with every joint of
    ``side`` ("upper" or "lower") starting ``headroom0`` inside its margin-moved limit, approaching it at
    ``approach0`` (arrays over those joints), its input on the row's bound."""
    up, up_at, lo, lo_at = _model_limits(robot)
    n_up = len(up)
    if side == "upper":
        joints, limit, sign, pick = up, up_at - MARGIN, 1.0, slice(0, n_up)
    else:
        joints, limit, sign, pick = lo, lo_at + MARGIN, -1.0, slice(n_up, None)
    cols = np.asarray(robot.nu_v_indices)[joints]
    coords = robot.neutral_coordinates()
    q = robot.configuration(coords)
    nu = np.zeros(robot.n_nu)
    zero = np.zeros(robot.n_nu)

    def accel(x, xd):
        coords[cols], nu[joints] = x, xd
        b = rows.bounds(RowState(q, nu, coords, zero, zero, lambda: None))
        return (b.upper if side == "upper" else b.lower)[pick]

    x, xd = limit - sign * headroom0, sign * approach0
    smallest, deviation = np.inf, 0.0
    slope = K * headroom0 - approach0
    for step in range(1, int(round(DURATION_S / DT)) + 1):
        a1 = accel(x, xd)
        x2, v2 = x + 0.5 * DT * xd, xd + 0.5 * DT * a1
        a2 = accel(x2, v2)
        x3, v3 = x + 0.5 * DT * v2, xd + 0.5 * DT * a2
        a3 = accel(x3, v3)
        x4, v4 = x + DT * v3, xd + DT * a3
        a4 = accel(x4, v4)
        x = x + DT / 6.0 * (xd + 2 * v2 + 2 * v3 + v4)
        xd = xd + DT / 6.0 * (a1 + 2 * a2 + 2 * a3 + a4)
        headroom = sign * (limit - x)
        t = step * DT
        exact = (headroom0 + slope * t) * math.exp(-K * t)
        smallest = min(smallest, float(headroom.min()))
        deviation = max(deviation, float((np.abs(headroom - exact) / headroom0).max()))
    return smallest, deviation


#: (h0 [m or rad], approach / (k h0)) of the runs: each side's eight joints take eight of them, every approach at the
#: critical k h0 on both sides; 0: at rest, -1: moving away
UPPER_STARTS = [(0.2, 1.0), (0.02, 1.0), (1e-3, 1.0), (0.2, 0.5), (0.02, 0.5), (1e-3, 0.5), (0.2, 0.0), (0.02, -1.0)]
LOWER_STARTS = [(0.2, 1.0), (0.02, 1.0), (1e-3, 1.0), (0.02, 0.0), (1e-3, 0.0), (0.2, -1.0), (1e-3, -1.0), (0.2, 0.5)]


@pytest.mark.parametrize("side, starts", [("upper", UPPER_STARTS), ("lower", LOWER_STARTS)])
def test_a_joint_approaching_no_faster_than_k_h_never_passes_its_limit(tiago, side, starts):
    rows = _rows(tiago)
    assert len(_model_limits(tiago)[0 if side == "upper" else 2]) == len(starts)
    start, factor = np.array(starts).T
    smallest, deviation = _closed_loop(tiago, rows, side, start, factor * K * start)
    assert smallest > 0.0
    assert deviation < 1e-9


def test_a_joint_approaching_faster_than_k_h_passes_its_limit(tiago):
    """The check above can fail: at 3 k h the exact loop overshoots by 2 e^(-1.5) h0 = 0.446 h0."""
    rows = _rows(tiago)
    n = len(_model_limits(tiago)[0])
    start = np.full(n, 0.02)
    smallest, deviation = _closed_loop(tiago, rows, "upper", start, 3.0 * K * start)
    assert smallest == pytest.approx(-2.0 * math.exp(-1.5) * 0.02, rel=1e-6)
    assert deviation < 1e-9


def test_upper_rows_have_no_lower_side_and_lower_rows_no_upper_side(tiago, rng):
    rows = _rows(tiago)
    assert rows.level == Level.SOFT_LAST and not rows.counts_binding
    up, _, lo, _ = _model_limits(tiago)
    coords = tiago.neutral_coordinates()
    nu = rng.normal(size=tiago.n_nu)
    b = rows.bounds(RowState(tiago.configuration(coords), nu, coords, rng.normal(size=tiago.n_nu), nu, lambda: None))
    n_up = len(up)
    assert len(b.values) == n_up + len(lo)
    assert np.all(b.lower[:n_up] == -np.inf) and np.all(np.isfinite(b.upper[:n_up]))
    assert np.all(b.upper[n_up:] == np.inf) and np.all(np.isfinite(b.lower[n_up:]))


@pytest.mark.parametrize("name", ["tiago", "paper_robot"])
def test_the_matrix_selects_the_limited_joints(name, request, rng):
    robot = request.getfixturevalue(name)
    rows = _rows(robot)
    up, _, lo, _ = _model_limits(robot)
    np.testing.assert_array_equal(rows.upper_joints, up)
    np.testing.assert_array_equal(rows.lower_joints, lo)
    u = rng.normal(size=robot.n_nu)
    coords = robot.neutral_coordinates()
    state = RowState(robot.configuration(coords), np.zeros(robot.n_nu), coords, u, u, lambda: None)
    expected = np.concatenate([u[up], u[lo]])
    np.testing.assert_array_equal(rows.matrix(state) @ u, expected)
    np.testing.assert_array_equal(rows.bounds(state).values, expected)
    assert set(np.unique(rows.matrix(state))) <= {0.0, 1.0}


def test_each_row_moves_with_its_own_joints_position_and_rate(tiago, rng):
    """Each joint moved through Pinocchio's q (its idx_q) and its rate: only its own rows move, by -k^2 dq and by
    -2 k dqd (to rounding of the bounds, ~1e-12 for bounds of ~1e3 1/s^2)."""
    rows = _rows(tiago)
    up, _, lo, _ = _model_limits(tiago)
    owner = np.concatenate([up, lo])
    m = tiago.model
    q0 = tiago.configuration(tiago.neutral_coordinates(arm=0.1 * rng.uniform(-1.0, 1.0, tiago.n_arm)))
    nu0 = np.zeros(tiago.n_nu)

    def bounds(q, nu):
        b = rows.bounds(RowState(q, nu, tiago.coordinates(q), nu0, nu0, lambda: None))
        return np.where(np.isfinite(b.upper), b.upper, b.lower)

    base = bounds(q0, nu0)
    dq, dqd = 0.01, 0.03
    for j in sorted(set(owner)):
        q = q0.copy()
        q[m.joints[m.getJointId(tiago.nu_joint_names[j])].idx_q] += dq
        np.testing.assert_allclose(bounds(q, nu0) - base, np.where(owner == j, -K * K * dq, 0.0), rtol=0, atol=1e-12)
        nu = nu0.copy()
        nu[j] = dqd
        np.testing.assert_allclose(bounds(q0, nu) - base, np.where(owner == j, -2 * K * dqd, 0.0), rtol=0, atol=1e-12)


def test_a_joint_without_a_position_limit_has_no_row(tiago):
    names = tiago.nu_joint_names
    rows = _rows(tiago, urdf_limits(tiago, upper={names[2]: None}, lower={names[4]: None, names[5]: None}))
    up, _, lo, _ = _model_limits(tiago)
    np.testing.assert_array_equal(rows.upper_joints, [j for j in up if j != 2])
    np.testing.assert_array_equal(rows.lower_joints, [j for j in lo if j not in (4, 5)])
    assert 0 not in rows.upper_joints and 1 not in rows.lower_joints  # the wheels are continuous
