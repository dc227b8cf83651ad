"""RK4 in minimal coordinates: the stacked-state rate against the readable one, and fourth order."""

import numpy as np
import pytest

from mobman.core.dynamics import ReducedDynamics
from mobman.sim.integrators import _stacked_rate, integrate, integrate_state, state_rate
from tests.conftest import random_coords


@pytest.mark.parametrize("robot_name", ["paper_robot", "tiago"])
def test_stacked_rate_equals_state_rate(robot_name, request, rng):
    robot = request.getfixturevalue(robot_name)
    dyn = ReducedDynamics(robot, "full")
    for _ in range(10):
        coords, nu, tau = random_coords(robot, rng), rng.normal(size=robot.n_nu), rng.normal(size=robot.n_nu)
        rc, rn = state_rate(dyn, coords, nu, tau)
        stacked = _stacked_rate(dyn, np.concatenate([coords, nu]), tau, robot.nv)
        np.testing.assert_allclose(stacked, np.concatenate([rc, rn]), rtol=1e-13, atol=1e-13)


def test_rk4_is_fourth_order(paper_robot, rng):
    """Halving the step divides the error of a 0.1 s integration by ~16 (steps of 12.5 and 6.25 ms against
    a reference of 256 substeps; measured ratios 15.3 to 16.0 over seeds, 2^4 = 16)."""
    dyn = ReducedDynamics(paper_robot, "full")
    coords, nu = random_coords(paper_robot, rng), rng.normal(size=paper_robot.n_nu)
    tau = rng.normal(scale=5.0, size=paper_robot.n_nu)
    ref_c, ref_n = integrate(dyn, coords, nu, tau, 0.1, 256)
    errors = []
    for substeps in (8, 16):
        c, n = integrate(dyn, coords, nu, tau, 0.1, substeps)
        errors.append(max(np.abs(c - ref_c).max(), np.abs(n - ref_n).max()))
    assert 14.0 < errors[0] / errors[1] < 18.0
    x = integrate_state(dyn, np.concatenate([coords, nu]), tau, 0.2, 8)
    np.testing.assert_array_equal(x, np.concatenate(integrate(dyn, coords, nu, tau, 0.2, 8)))
