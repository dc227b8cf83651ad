"""Property tests over random platform parameters and states (hypothesis)."""

import math

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import mobman.core.paper_coordinates as pc
import mobman.description.paper_model as paper_model
from mobman.core.constraints import RollingConstraints
from mobman.core.dynamics import ReducedDynamics
from mobman.core.outputs import OutputMap, check_reference_point_regular, reference_point
from mobman.description.parameters import PaperRobotParameters
from mobman.description.robots import paper_robot
from mobman.errors import SingularityError
from mobman.sim.integrators import integrate

EPS = np.finfo(float).eps
SETTINGS = settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])

platforms = st.builds(
    lambda m_c, m_w, r, b, d, i_c: PaperRobotParameters().replace(m_c=m_c, m_w=m_w, r=r, b=b, d=d, I_c=i_c),
    m_c=st.floats(1.0, 200.0),
    m_w=st.floats(0.1, 10.0),
    r=st.floats(0.03, 0.5),
    b=st.floats(0.1, 1.0),
    d=st.floats(-0.8, 0.8),
    i_c=st.floats(0.1, 50.0),
)
angles = st.floats(-10.0, 10.0)
states = st.tuples(st.floats(-50.0, 50.0), st.floats(-50.0, 50.0), angles, angles, angles, angles, angles)
rates = st.lists(st.floats(-5.0, 5.0), min_size=4, max_size=4)


def _coords(robot, s):
    z = robot.neutral_coordinates(x=s[0], y=s[1], heading=s[2], arm=(s[5], s[6]))
    z[robot.wheel_v_indices] = (s[3], s[4])
    return z


@SETTINGS
@given(params=platforms, state=states)
def test_constraints_annihilate_the_basis_for_any_platform(params, state):
    robot = paper_robot(params)
    cons = RollingConstraints(robot)
    q = robot.configuration(_coords(robot, state))
    assert np.abs(cons.matrix(q) @ cons.S).max() < 1e-12
    qp = np.array([state[0], state[1], state[2], state[3], state[4]])
    assert (
        np.abs(
            paper_model.constraint_matrix(params.platform, qp) @ paper_model.null_space_basis(params.platform, qp)
        ).max()
        < 1e-12
    )


@SETTINGS
@given(params=platforms, state=states, nu=rates)
def test_reduced_inertia_is_symmetric_positive_definite_for_any_platform(params, state, nu):
    robot = paper_robot(params)
    for mode in ("full", "paper"):
        dyn = ReducedDynamics(robot, mode)
        z = _coords(robot, state)
        z_mode = z[robot.velocity_index_map(dyn.robot)]
        terms = dyn.terms(dyn.robot.configuration(z_mode), np.asarray(nu[: dyn.robot.n_nu]))
        np.testing.assert_allclose(terms.H, terms.H.T, atol=1e-12 * np.abs(terms.H).max())
        assert np.linalg.eigvalsh(terms.H).min() > 0


@SETTINGS
@given(params=platforms, state=states)
def test_paper_coordinates_round_trip_for_any_platform(params, state):
    robot = paper_robot(params)
    z = _coords(robot, state)
    back = pc.from_paper(robot, pc.to_paper(robot, z), z[robot.arm_v_indices])
    np.testing.assert_allclose(back, z, atol=1e-9)


@SETTINGS
@given(params=platforms, nu=rates)
def test_zero_torque_motion_conserves_energy_for_any_platform(params, nu):
    robot = paper_robot(params)
    dyn = ReducedDynamics(robot, "full")
    z = robot.neutral_coordinates(arm=(0.3, -1.0))
    n = np.asarray(nu)
    e0 = dyn.kinetic_energy(robot.configuration(z), n)
    for _ in range(200):  # 0.2 s at 1 ms
        z, n = integrate(dyn, z, n, np.zeros(4), 1e-3)
    e1 = dyn.kinetic_energy(robot.configuration(z), n)
    # RK4's relative energy error over 0.2 s stays far below 1e-6 for time scales > 10 ms
    assert abs(e1 - e0) <= 1e-6 * max(e0, 1e-9)


@SETTINGS
@given(
    params=platforms,
    xr=st.one_of(st.floats(-1.5, 1.5), st.just(None)),
    yr=st.floats(-1.0, 1.0),
    heading=angles,
)
def test_decoupling_matrix_is_singular_exactly_when_pr_is_on_the_axle_line(params, xr, yr, heading):
    robot = paper_robot(params)
    dyn = ReducedDynamics(robot, "paper")
    p = params.platform
    if xr is None:  # exactly on the axle line
        xr = -p.d
    om = OutputMap(dyn.robot, [reference_point(p.d + xr, yr)], dyn.S)
    q = dyn.robot.configuration(dyn.robot.neutral_coordinates(heading=heading))
    det = np.linalg.det(om.evaluate(q, np.zeros(5)).phi)
    # Phi's entries, c times lever arms up to S = c (b + |yr| + |d + xr|) times cos and sin, round to ~ 2 eps S each,
    # so det = a d - b c is off by up to ~ 8 eps S^2 to first order: what decides on the axle line (det = 0). 4,000
    # draws over these ranges, half on the axle, and the corner r = 0.5, b = 0.1, |yr| = 1 stay below 0.3 of it.
    scale = p.c * (p.b + abs(yr) + abs(p.d + xr))
    assert math.isclose(det, -(p.r**2) * (p.d + xr) / (2 * p.b), rel_tol=1e-9, abs_tol=8 * EPS * scale**2)
    refused = False
    try:
        check_reference_point_regular(dyn.robot, reference_point(p.d + xr, yr))
    except SingularityError:
        refused = True
    assert refused == (abs(p.d + xr) < 1e-6)  # the guard's documented tolerance [m]
