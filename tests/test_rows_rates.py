"""Rate rows (mobman.control.rows.rates) against what they promise: -(1 - m) nud_max <= nu + u T <= (1 - m) nud_max.

* With u on a bound, one step of the rate over the horizon, nu + u T, lands on (1 - m) nud_max (or its negative)
  with T = max(dt, rate_horizon_s), the limits read from Pinocchio's model (``velocityLimit``). The bound is
  ((1 - m) nud_max - nu) / T, so the step recovers the limit up to rounding: half an ulp of |(1 - m) nud_max - nu|
  <= 2 max(|nu|, nud_max) for each of the subtraction, the division and the product with T, half an ulp for the
  last sum, and one for (1 - m) itself: tolerance 6 eps max(|nu|, nud_max) (observed: at most 2.4).
* A joint whose velocity limit is removed has no row; the matrix picks the limited joints' entries of u.
* A rate beyond its limit gets bounds that both bring it back (an upper bound below 0 for a rate above nud_max).
"""

import numpy as np
import pytest

from mobman.control.constrained import LimitOptions, limit_rows
from mobman.control.rows.base import Level, RowState
from mobman.control.rows.rates import RateRows
from mobman.core.constraints import RollingConstraints
from mobman.description.limits import urdf_limits

EPS = np.finfo(float).eps


def _model_velocities(robot):
    """The velocity limit of each joint of nu, straight from Pinocchio's model (0 or huge: none)."""
    m = robot.model
    out = []
    for name in robot.nu_joint_names:
        x = float(m.velocityLimit[m.joints[m.getJointId(name)].idx_v])
        out.append(x if 0.0 < x < 1e10 else np.inf)
    return np.array(out)


def _rates(robot, limits, dt_s, options):
    rows = limit_rows(robot, limits, RollingConstraints(robot).base_from_wheels, dt_s=dt_s, options=options)
    (rates,) = [r for r in rows if isinstance(r, RateRows)]
    return rates


def _state(robot, nu, u):
    coords = robot.neutral_coordinates()
    return RowState(robot.configuration(coords), nu, coords, u, np.zeros(robot.n_nu), lambda: None)


@pytest.mark.parametrize("dt_s, horizon_s", [(1e-3, 0.005), (0.02, 0.005), (2e-3, 2e-3)])
@pytest.mark.parametrize("name", ["tiago", "paper_robot"])
def test_on_its_bound_a_rate_reaches_its_limit_less_the_margin_over_the_horizon(name, dt_s, horizon_s, request, rng):
    robot = request.getfixturevalue(name)
    options = LimitOptions(rate_horizon_s=horizon_s, rate_margin=0.03)
    rates = _rates(robot, urdf_limits(robot), dt_s, options)
    assert rates.level == Level.SOFT and not rates.counts_binding
    velocity = _model_velocities(robot)
    limited = np.flatnonzero(np.isfinite(velocity))
    np.testing.assert_array_equal(rates.joints, limited)
    horizon = max(dt_s, horizon_s)
    target = 0.97 * velocity[limited]
    for _ in range(5):
        nu = rng.uniform(-1.0, 1.0, robot.n_nu) * np.where(np.isfinite(velocity), velocity, 1.0)
        bounds = rates.bounds(_state(robot, nu, rng.normal(size=robot.n_nu)))
        tol = 6 * EPS * np.maximum(np.abs(nu[limited]), velocity[limited])
        assert np.all(np.abs(nu[limited] + bounds.upper * horizon - target) <= tol)
        assert np.all(np.abs(nu[limited] + bounds.lower * horizon + target) <= tol)
        assert np.all(bounds.lower < bounds.upper)


def test_the_values_and_the_matrix_are_the_limited_joints_entries_of_u(tiago, rng):
    rates = _rates(tiago, urdf_limits(tiago), 1e-3, None)
    u = rng.normal(size=tiago.n_nu)
    state = _state(tiago, np.zeros(tiago.n_nu), u)
    bounds = rates.bounds(state)
    np.testing.assert_array_equal(bounds.values, u[rates.joints])
    np.testing.assert_array_equal(rates.matrix(state) @ u, u[rates.joints])


def test_a_joint_without_a_velocity_limit_has_no_row(tiago, rng):
    names = tiago.nu_joint_names
    free = (names[1], names[2], names[7])  # the left wheel, the torso, arm_5
    rates = _rates(tiago, urdf_limits(tiago, velocity=dict.fromkeys(free)), 1e-3, None)
    kept = [j for j, n in enumerate(names) if n not in free]
    np.testing.assert_array_equal(rates.joints, kept)
    u = rng.normal(size=tiago.n_nu)
    state = _state(tiago, rng.normal(size=tiago.n_nu), u)
    bounds = rates.bounds(state)
    assert len(bounds.values) == len(bounds.lower) == len(bounds.upper) == len(kept)
    matrix = rates.matrix(state)
    assert matrix.shape == (len(kept), tiago.n_nu)
    assert not matrix[:, [names.index(n) for n in free]].any()
    none = _rates(tiago, urdf_limits(tiago, velocity=dict.fromkeys(names)), 1e-3, None)
    assert none.bounds(state).values.shape == (0,) and none.matrix(state).shape == (0, tiago.n_nu)


@pytest.mark.parametrize("beyond", [1.5, -1.5, 1.0 + 1e-6])
def test_a_rate_beyond_its_limit_gets_bounds_that_bring_it_back(tiago, beyond):
    """Every joint at ``beyond`` times its limit: every u the rows allow slows it down (both bounds have the sign
    opposite to the rate), and u on either bound brings it within the limit over the horizon."""
    options = LimitOptions(rate_margin=0.02, rate_horizon_s=0.005)
    rates = _rates(tiago, urdf_limits(tiago), 1e-3, options)
    velocity = _model_velocities(tiago)
    nu = beyond * velocity
    bounds = rates.bounds(_state(tiago, nu, np.zeros(tiago.n_nu)))
    sign = np.sign(beyond)
    assert np.all(sign * bounds.upper < 0) and np.all(sign * bounds.lower < 0)
    for bound in (bounds.lower, bounds.upper):
        after = nu + bound * 0.005
        assert np.all(np.abs(after) <= 0.98 * velocity * (1 + 4 * EPS))
