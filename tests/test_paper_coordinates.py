import numpy as np
import pytest

import mobman.core.paper_coordinates as pc
import mobman.description.paper_model as paper_model
from mobman.core.dynamics import ReducedDynamics
from mobman.description.parameters import PaperRobotParameters, PlatformParameters
from mobman.description.robots import paper_robot

TOL = 1e-10  # entries of M are O(10); Pinocchio's crba is exact up to round-off


@pytest.fixture(scope="module")
def platform_dynamics():
    return ReducedDynamics(paper_robot(), "paper")


def test_paper_coordinates_round_trip(paper_robot, rng):
    for _ in range(20):
        qp = rng.uniform(-3, 3, 5)
        arm = rng.uniform(-3, 3, 2)
        z = pc.from_paper(paper_robot, qp, arm)
        np.testing.assert_allclose(pc.to_paper(paper_robot, z), qp, atol=1e-14)


def test_pinocchio_mass_matrix_equals_the_consistent_closed_form(platform_dynamics, rng):
    p = PlatformParameters()
    for _ in range(30):
        qp = rng.uniform(-3, 3, 5)
        np.testing.assert_allclose(
            pc.mass_matrix(platform_dynamics, qp), paper_model.consistent_mass_matrix(p, qp), atol=TOL
        )


def test_pinocchio_velocity_terms_equal_the_consistent_closed_form(platform_dynamics, rng):
    p = PlatformParameters()
    for _ in range(30):
        qp, qd = rng.uniform(-3, 3, 5), rng.normal(size=5)
        np.testing.assert_allclose(
            pc.velocity_terms(platform_dynamics, qp, qd), paper_model.consistent_velocity_terms(p, qp, qd), atol=TOL
        )


@pytest.mark.parametrize("d", [0.3, -0.15, 0.0])
def test_closed_form_holds_for_other_platforms(d, rng):
    params = PaperRobotParameters().replace(d=d, b=0.5, r=0.1, m_c=20.0, I_c=4.0)
    dyn = ReducedDynamics(paper_robot(params), "paper")
    for _ in range(10):
        qp = rng.uniform(-3, 3, 5)
        np.testing.assert_allclose(
            pc.mass_matrix(dyn, qp), paper_model.consistent_mass_matrix(params.platform, qp), atol=TOL
        )


def test_printed_eq_13_differs_from_pinocchio_by_the_documented_reduced_inertia(platform_dynamics, rng):
    p = PlatformParameters()
    for _ in range(10):
        qp = rng.uniform(-3, 3, 5)
        s = paper_model.null_space_basis(p, qp)
        h_pinocchio = s.T @ pc.mass_matrix(platform_dynamics, qp) @ s
        h_printed = s.T @ paper_model.printed_mass_matrix(p, qp) @ s
        diff = h_printed - h_pinocchio
        # (m d^2 r^2 / (2 b^2)) [[1, -1], [-1, 1]] = 0.0576 [[1, -1], [-1, 1]] for the default platform
        np.testing.assert_allclose(diff, paper_model.printed_reduced_inertia_error(p), atol=TOL)
        assert paper_model.printed_reduced_inertia_error(p)[0, 0] == pytest.approx(32 * 0.09 * 0.0225 / (2 * 0.5625))
    # and the printed matrix itself is not Pinocchio's
    assert np.abs(paper_model.printed_mass_matrix(p, qp) - pc.mass_matrix(platform_dynamics, qp)).max() > 1.0


def test_both_consistent_conventions_give_the_same_reduced_inertia(rng):
    p = PlatformParameters()
    for _ in range(10):
        qp = rng.uniform(-3, 3, 5)
        s = paper_model.null_space_basis(p, qp)
        # origin at P0: x0 = xc - d cos phi; M13 = -m_c d sin phi, yaw inertia I_c + m_c d^2 + 2 m_w b^2 + 2 I_m
        c, sn = np.cos(qp[2]), np.sin(qp[2])
        m0 = np.diag(
            [p.total_mass, p.total_mass, p.I_c + p.m_c * p.d**2 + 2 * p.m_w * p.b**2 + 2 * p.I_m, p.I_w, p.I_w]
        )
        m0[0, 2] = m0[2, 0] = -p.m_c * p.d * sn
        m0[1, 2] = m0[2, 1] = p.m_c * p.d * c
        s0 = s.copy()
        s0[0] = s[0] + p.d * sn * s[2]
        s0[1] = s[1] - p.d * c * s[2]
        np.testing.assert_allclose(s0.T @ m0 @ s0, s.T @ paper_model.consistent_mass_matrix(p, qp) @ s, atol=TOL)


def test_decoupling_matrix_determinant_closed_form():
    p = PlatformParameters()
    for xr, yr in [(0.8, -0.5), (-0.6, 0.2), (0.0, 0.0)]:
        phi = 0.37
        c, s, k = np.cos(phi), np.sin(phi), p.c
        mat = k * np.array(
            [
                [(p.b - yr) * c - (p.d + xr) * s, (p.b + yr) * c + (p.d + xr) * s],
                [(p.b - yr) * s + (p.d + xr) * c, (p.b + yr) * s - (p.d + xr) * c],
            ]
        )
        assert np.linalg.det(mat) == pytest.approx(-(p.r**2) * (p.d + xr) / (2 * p.b), abs=1e-15)
