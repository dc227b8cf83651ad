import numpy as np
import pytest

import mobman.core.paper_coordinates as pc
import mobman.description.paper_model as paper_model
from mobman.core.constraints import RollingConstraints
from mobman.description.parameters import PlatformParameters
from tests.conftest import random_coords

TOL = 1e-12  # A and S entries are O(1); products of a few O(1) terms in double precision


@pytest.mark.parametrize("robot_name", ["paper_robot", "panda_on_platform", "tiago"])
def test_rolling_constraints_annihilate_the_null_space_basis(robot_name, request, rng):
    robot = request.getfixturevalue(robot_name)
    cons = RollingConstraints(robot)
    for _ in range(50):
        q = robot.configuration(random_coords(robot, rng))
        assert np.abs(cons.matrix(q) @ cons.S).max() < TOL
        assert np.abs(cons.stacked_no_slip_matrix(q) @ cons.S).max() < TOL


def test_stacked_no_slip_rows_have_rank_three(paper_robot, rng):
    cons = RollingConstraints(paper_robot)
    q = paper_robot.configuration(random_coords(paper_robot, rng))
    assert np.linalg.matrix_rank(cons.stacked_no_slip_matrix(q), tol=1e-9) == 3
    assert np.linalg.matrix_rank(cons.matrix(q), tol=1e-9) == 3


def test_independent_velocities_are_the_wheel_and_arm_rates(paper_robot):
    cons = RollingConstraints(paper_robot)
    s = cons.S
    np.testing.assert_array_equal(s[paper_robot.nu_v_indices], np.eye(paper_robot.n_nu))


def test_base_block_is_the_differential_drive_map(paper_robot):
    p = PlatformParameters()
    g = RollingConstraints(paper_robot).base_from_wheels
    # forward speed r (w_r + w_l) / 2, no side slip, yaw rate r (w_r - w_l) / (2 b)
    expected = np.array([[p.r / 2, p.r / 2], [0.0, 0.0], [p.c, -p.c]])
    np.testing.assert_allclose(g, expected, atol=1e-15)


def test_pinocchio_basis_read_in_paper_coordinates_is_the_seeds_basis(paper_robot, rng):
    p = PlatformParameters()
    cons = RollingConstraints(paper_robot)
    platform = paper_robot.platform_only()
    s_platform = RollingConstraints(platform).S
    for _ in range(20):
        qp = rng.uniform(-3, 3, 5)
        t = pc.velocity_map(platform, qp)
        # v = T qdot_paper and v = S nu, so T S_paper = S
        np.testing.assert_allclose(t @ paper_model.null_space_basis(p, qp), s_platform, atol=TOL)
    assert cons.S.shape == (paper_robot.nv, paper_robot.n_nu)


def test_seed_constraint_matrix_annihilates_the_seed_basis(rng):
    p = PlatformParameters(d=0.17, b=0.4, r=0.09)
    for _ in range(20):
        qp = rng.uniform(-3, 3, 5)
        assert np.abs(paper_model.constraint_matrix(p, qp) @ paper_model.null_space_basis(p, qp)).max() < TOL


def test_drift_term_matches_a_finite_difference_of_s_along_the_motion(rng):
    p = PlatformParameters()
    h = 1e-6  # central difference: truncation O(h^2) ~ 1e-12, round-off O(eps / h) ~ 1e-10
    for _ in range(20):
        qp = rng.uniform(-3, 3, 5)
        nu = rng.normal(size=2)
        qdot = paper_model.null_space_basis(p, qp) @ nu
        fd = (
            (paper_model.null_space_basis(p, qp + h * qdot) - paper_model.null_space_basis(p, qp - h * qdot))
            @ nu
            / (2 * h)
        )
        np.testing.assert_allclose(paper_model.null_space_drift(p, qp, nu), fd, atol=1e-8)


def test_drift_is_zero_in_pinocchio_coordinates_because_s_is_constant(paper_robot, rng):
    cons = RollingConstraints(paper_robot)
    q = paper_robot.configuration(random_coords(paper_robot, rng))
    assert not np.any(cons.drift(q, rng.normal(size=paper_robot.n_nu)))
