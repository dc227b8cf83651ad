"""Effort rows (mobman.control.rows.efforts) against the dynamics they bound, -tau_max <= H u + S^T h <= tau_max.

* The matrix is d tau / d u, taken by central differences of the recursive Newton-Euler torque
  ``ReducedDynamics.linearizing_torque_at`` (no mass matrix involved), while the provider returns rows of H from
  the composite rigid-body algorithm. tau is affine in u, so the differences have no truncation error; their error
  is the rounding of the two torques, a few ulps of the largest torque each, divided by the step 2 h. The
  tolerance is 64 eps max|tau| / h (observed: below 1 eps max|tau| / h on TIAGo and the paper robot).
* The values at u* are tau*'s entries of the joints with a finite effort, and the bounds are the efforts read
  from Pinocchio's model directly (``effortLimit``); both are compared exactly (nothing is computed on them).
* A joint whose effort limit is removed has no row; ``clip`` clips in place and leaves the rest bit for bit.
"""

import numpy as np
import pytest

from mobman.control.rows.base import Level, RowState
from mobman.control.rows.efforts import EffortRows
from mobman.core.dynamics import ReducedDynamics
from mobman.description.limits import urdf_limits

EPS = np.finfo(float).eps
STEP = 1.0  # h of the central differences: tau is affine in u, so any step is exact but for rounding


def _random_state(robot, dyn, rng):
    """(q, v = S nu, nu, coords, u) with the platform, the arm and the rates drawn at random."""
    coords = robot.neutral_coordinates()
    coords[:3] = rng.uniform(-1.0, 1.0, 3)
    coords[robot.arm_v_indices] = rng.uniform(-1.0, 1.0, robot.n_arm)
    q = robot.configuration(coords)
    nu = rng.normal(size=robot.n_nu)
    return q, dyn.S @ nu, nu, coords, rng.normal(size=robot.n_nu)


def _torque_jacobian(dyn, q, v, u):
    """d tau / d u by central differences, and the largest torque met on the way."""
    n = len(u)
    jac = np.empty((n, n))
    largest = 0.0
    for j in range(n):
        step = np.zeros(n)
        step[j] = STEP
        plus, minus = dyn.linearizing_torque_at(q, v, u + step), dyn.linearizing_torque_at(q, v, u - step)
        jac[:, j] = (plus - minus) / (2.0 * STEP)
        largest = max(largest, np.abs(plus).max(), np.abs(minus).max())
    return jac, largest


def _model_efforts(robot):
    """The effort limit of each joint of nu, straight from Pinocchio's model (0 or huge: none)."""
    m = robot.model
    out = []
    for name in robot.nu_joint_names:
        x = float(m.effortLimit[m.joints[m.getJointId(name)].idx_v])
        out.append(x if 0.0 < x < 1e10 else np.inf)
    return np.array(out)


def _state(dyn, q, v, nu, coords, u):
    tau = dyn.linearizing_torque_at(q, v, u)
    return RowState(q, nu, coords, u, tau, lambda: dyn.reduced_inertia(q))


@pytest.mark.parametrize("name", ["tiago", "paper_robot"])
def test_the_matrix_is_the_torques_derivative_in_u(name, request, rng):
    robot = request.getfixturevalue(name)
    dyn = ReducedDynamics(robot, "full")
    rows = EffortRows(urdf_limits(robot))
    assert rows.level == Level.HARD and not rows.counts_binding
    for _ in range(4):
        q, v, nu, coords, u = _random_state(robot, dyn, rng)
        state = _state(dyn, q, v, nu, coords, u)
        rows.bounds(state)
        jac, largest = _torque_jacobian(dyn, q, v, u)
        matrix = rows.matrix(state)
        assert matrix.shape == (len(rows.joints), robot.n_nu)
        np.testing.assert_allclose(matrix, jac[rows.joints], rtol=0, atol=64 * EPS * largest / STEP)


@pytest.mark.parametrize("name", ["tiago", "paper_robot"])
def test_the_values_are_the_torques_and_the_bounds_the_urdf_efforts(name, request, rng):
    robot = request.getfixturevalue(name)
    dyn = ReducedDynamics(robot, "full")
    effort = _model_efforts(robot)
    limited = np.flatnonzero(np.isfinite(effort))
    rows = EffortRows(urdf_limits(robot))
    np.testing.assert_array_equal(rows.joints, limited)
    q, v, nu, coords, u = _random_state(robot, dyn, rng)
    state = _state(dyn, q, v, nu, coords, u)
    bounds = rows.bounds(state)
    np.testing.assert_array_equal(bounds.values, state.tau_star[limited])
    np.testing.assert_array_equal(bounds.upper, effort[limited])
    np.testing.assert_array_equal(bounds.lower, -effort[limited])


def test_a_joint_without_an_effort_limit_has_no_row(tiago, rng):
    dyn = ReducedDynamics(tiago, "full")
    names = tiago.nu_joint_names
    free = (names[0], names[5])  # the right wheel and an arm joint
    rows = EffortRows(urdf_limits(tiago, effort=dict.fromkeys(free)))
    kept = [j for j, n in enumerate(names) if n not in free]
    np.testing.assert_array_equal(rows.joints, kept)
    q, v, nu, coords, u = _random_state(tiago, dyn, rng)
    state = _state(dyn, q, v, nu, coords, u)
    bounds = rows.bounds(state)
    assert len(bounds.values) == len(bounds.lower) == len(bounds.upper) == len(kept)
    np.testing.assert_array_equal(bounds.values, state.tau_star[kept])
    jac, largest = _torque_jacobian(dyn, q, v, u)
    np.testing.assert_allclose(rows.matrix(state), jac[kept], rtol=0, atol=64 * EPS * largest / STEP)
    none = EffortRows(urdf_limits(tiago, effort=dict.fromkeys(names)))
    assert len(none.joints) == 0
    empty = none.bounds(state)
    assert empty.values.shape == empty.lower.shape == empty.upper.shape == (0,)
    assert none.matrix(state).shape == (0, tiago.n_nu)


def test_clip_clips_in_place_at_the_limits_only(tiago):
    names = tiago.nu_joint_names
    limits = urdf_limits(tiago, effort={names[3]: None})  # arm_1 without a limit
    effort = limits.joints.arrays()[0]
    rows = EffortRows(limits)
    tau = np.array([7.0, -7.0, 100.0, 1e4, -39.5, 0.25, -17.86, 3.0 + 1e-12, -1e6, 6.6])
    before = tau.copy()
    assert rows.clip(tau) is None
    expected = before.copy()
    limited = np.isfinite(effort)
    expected[limited] = np.clip(before[limited], -effort[limited], effort[limited])
    np.testing.assert_array_equal(tau, expected)
    assert tau[3] == 1e4  # the joint without a limit is left alone
    assert tau[2] == 100.0 and tau[5] == 0.25  # values within their limits are left bit for bit
    assert tau[0] == 6.0 and tau[1] == -6.0 and tau[7] == 3.0 and tau[8] == -6.6
