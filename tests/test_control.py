import math

import numpy as np
import pytest

from mobman.control import DecouplingSolver, Gains, LinearizingController
from mobman.control.gains import commanded_acceleration, commanded_acceleration_floats
from mobman.core.dynamics import ReducedDynamics
from mobman.core.outputs import OutputMap, end_effector, reference_point
from mobman.errors import InputError, SingularityError
from mobman.paths import LinePath
from mobman.sim.simulation import SimulationOptions, simulate_paper_mode
from tests.conftest import matrix_with_singular_values


@pytest.mark.parametrize("bad", [0.0, -1.0, float("nan"), float("inf"), (1.0, -2.0)])
def test_non_positive_or_non_finite_gains_are_refused(bad):
    with pytest.raises(InputError, match="gain"):
        Gains(kp=bad)
    with pytest.raises(InputError, match="gain"):
        Gains(kd=bad)


def test_matrix_gains_must_be_symmetric_positive_definite():
    with pytest.raises(InputError, match="positive definite"):
        Gains(kp=((1.0, 2.0), (2.0, 1.0))).matrices(2)
    with pytest.raises(InputError, match="symmetric"):
        Gains(kp=((1.0, 0.5), (0.0, 1.0))).matrices(2)
    kp, kd = Gains(kp=(1.0, 2.0), kd=3.0).matrices(2)
    np.testing.assert_array_equal(kp, np.diag([1.0, 2.0]))
    np.testing.assert_array_equal(kd, 3.0 * np.eye(2))


def _closed_loop_error(t, kp, kd, e0, e0_dot):
    """Solution of e'' + kd e' + kp e = 0 for distinct or repeated real roots."""
    disc = kd * kd - 4 * kp
    if abs(disc) < 1e-12:
        s = -kd / 2
        return np.outer(np.exp(s * t), e0) + np.outer(t * np.exp(s * t), e0_dot - s * e0)
    s1, s2 = (-kd + math.sqrt(disc)) / 2, (-kd - math.sqrt(disc)) / 2
    a = (e0_dot - s2 * e0) / (s1 - s2)
    return np.outer(np.exp(s1 * t), a) + np.outer(np.exp(s2 * t), e0 - a)


@pytest.mark.parametrize("kp, kd", [(4.0, 4.0), (9.0, 10.0)])
def test_tracking_error_obeys_the_linear_error_dynamics(paper_robot, kp, kd):
    """With the exact model, e = y_des - y solves e'' + Kd e' + Kp e = 0 (seed eq. 23).

    The torque is held between samples, so the sampled loop deviates from the
    continuous solution by O(dt): the deviation must shrink about 4x when the
    rate goes from 1 kHz to 4 kHz, and be below 0.1 mm at 4 kHz.
    """
    path = LinePath((1.0, -0.3), math.radians(90), 0.5)  # starts 0.22 m away from Pr
    deviations = []
    for rate in (1000.0, 4000.0):
        res = simulate_paper_mode(
            paper_robot,
            path,
            (1.1, -0.5),
            gains=Gains(kp, kd),
            options=SimulationOptions(duration_s=3.0, control_rate_hz=rate),
        )
        e = res["y_des"] - res["y"]
        e0 = e[0]
        expected = _closed_loop_error(res.t, kp, kd, e0, np.array([0.0, 0.5]))
        assert np.linalg.norm(e0) > 0.05
        deviations.append(np.abs(e - expected).max())
    assert deviations[1] < 1e-4
    assert 3.0 < deviations[0] / deviations[1] < 5.0


def test_square_decoupling_is_solved_exactly_and_redundant_by_least_norm(paper_robot, rng):
    dyn = ReducedDynamics(paper_robot, "full")
    om = OutputMap(dyn.robot, [end_effector(dyn.robot)], dyn.S)
    ctrl = LinearizingController(dyn, om, Gains())
    phi = rng.normal(size=(2, 4))
    w = rng.normal(size=2)
    u, sigma, damped = ctrl.solve_decoupling(phi, w)
    np.testing.assert_allclose(phi @ u, w, atol=1e-12)
    np.testing.assert_allclose(u, np.linalg.pinv(phi) @ w, atol=1e-12)  # W = I: minimum norm
    assert not damped and sigma > 0


def test_weighted_least_norm_minimizes_the_weighted_norm(paper_robot, rng):
    dyn = ReducedDynamics(paper_robot, "full")
    om = OutputMap(dyn.robot, [end_effector(dyn.robot)], dyn.S)
    weight = np.diag([1.0, 1.0, 10.0, 10.0])
    ctrl = LinearizingController(dyn, om, Gains(), weight=weight)
    phi, w = rng.normal(size=(2, 4)), rng.normal(size=2)
    u, _, _ = ctrl.solve_decoupling(phi, w)
    np.testing.assert_allclose(phi @ u, w, atol=1e-12)
    null = np.linalg.svd(phi)[2][2:].T  # any other solution is u + N z
    for _ in range(20):
        other = u + null @ rng.normal(size=2)
        assert other @ weight @ other >= u @ weight @ u - 1e-12


def test_near_singular_decoupling_is_damped_continuously_with_a_bounded_gain(paper_robot):
    dyn = ReducedDynamics(paper_robot, "paper")
    om = OutputMap(dyn.robot, [reference_point(1.0, 0.0)], dyn.S)
    eps = 1e-2
    ctrl = LinearizingController(dyn, om, Gains(), damping_threshold=eps)
    w = np.array([0.0, 1.0])
    gains = []
    for sigma in (1e-12, 1e-5, 0.5 * eps, eps * (1 - 1e-9), eps * (1 + 1e-9), 0.1):
        u, s, damped = ctrl.solve_decoupling(np.diag([1.0, sigma]), w)
        assert s == pytest.approx(sigma) and damped == (sigma < eps)
        gains.append(abs(u[1]))
    assert max(gains) <= 1 / eps + 1e-6  # the damped inverse never amplifies more than 1 / eps
    assert gains[0] < 1e-6 and gains[2] == pytest.approx(0.5 / eps)  # gain sigma / eps^2 below eps
    assert gains[3] == pytest.approx(gains[4], rel=1e-6)  # continuous where damping starts
    u, _, damped = ctrl.solve_decoupling(np.zeros((2, 2)), np.ones(2))
    assert damped and np.all(u == 0)


def test_singular_or_non_finite_decoupling_is_an_error(paper_robot):
    dyn = ReducedDynamics(paper_robot, "paper")
    om = OutputMap(dyn.robot, [reference_point(1.0, 0.0)], dyn.S)
    undamped = LinearizingController(dyn, om, Gains(), damping_threshold=0.0)
    with pytest.raises(SingularityError, match="singular"):
        undamped.solve_decoupling(np.zeros((2, 2)), np.ones(2))
    with pytest.raises(SingularityError, match="not finite"):
        undamped.solve_decoupling(np.array([[np.nan, 0.0], [0.0, 1.0]]), np.ones(2))


def _reference_solution(phi, w, weight_inv, eps):
    """u = W^-1 Phi^T (Phi W^-1 Phi^T + lambda^2 I)^-1 w by NumPy's SVD and solve (the formula of the
    control module's docstring), and sigma_min of Phi."""
    sigma = np.linalg.svd(phi, compute_uv=False)[-1]
    lam2 = eps * eps * (1.0 - (sigma / eps) ** 2) if sigma < eps else 0.0
    pw = phi @ weight_inv
    return pw.T @ np.linalg.solve(pw @ phi.T + lam2 * np.eye(len(phi)), w), sigma


@pytest.mark.parametrize("shape", [(4, 4), (5, 10), (3, 8)])
@pytest.mark.parametrize("weighted", [False, True])
@pytest.mark.parametrize("sigma_target", [None, 1e-3])
def test_decoupling_solver_matches_the_formula(rng, shape, weighted, sigma_target):
    """The LAPACK solver (LU for square Phi, one eigendecomposition otherwise) against NumPy's SVD and solve,
    regular and damped (sigma_min set to 1e-3 < eps), with one or two right-hand sides."""
    m, n = shape
    eps = 1e-2
    weight = np.diag(rng.uniform(0.5, 5.0, n)) if weighted else None
    solver = DecouplingSolver(n, weight=weight, damping_threshold=eps)
    weight_inv = np.eye(n) if weight is None else np.linalg.inv(weight)
    for _ in range(20):
        phi, s = matrix_with_singular_values(rng, m, n, sigma_target)
        w = rng.normal(size=m)
        ref, sigma = _reference_solution(phi, w, weight_inv, eps)
        u, got_sigma, damped = solver(phi, w)
        assert damped == (sigma < eps)
        # sigma^2 is an eigenvalue of Phi Phi^T: absolute error ~ 1e-16 sigma_max^2 (100x margin)
        assert got_sigma == pytest.approx(sigma, rel=1e-14 * (s[0] / sigma) ** 2 + 1e-12)
        # Backward-stable solves of the same system by different factorizations (and, for two right-hand
        # sides, other BLAS kernels) differ by at most ~ (m + n) * eps_mach * kappa * |u| to first order,
        # kappa the condition number of the system solved: (sigma_max / max(sigma, eps))^2 for
        # Phi W^-1 Phi^T + lambda^2 I, times the spread of W^-1. 3,600 draws stay below 0.27 of it.
        bound = (m + n) * np.finfo(float).eps * (s[0] / max(sigma, eps)) ** 2 * _spread(weight_inv)
        np.testing.assert_allclose(u, ref, rtol=0, atol=bound * np.abs(ref).max())
        both, _, _ = solver(phi, np.column_stack([w, 2.0 * w]))
        np.testing.assert_allclose(both[:, 0], u, rtol=0, atol=bound * np.abs(u).max())
        np.testing.assert_allclose(both[:, 1], 2.0 * u, rtol=0, atol=2.0 * bound * np.abs(u).max())


def _spread(weight_inv):
    """The condition number of a diagonal W^-1."""
    d = np.diag(weight_inv)
    return d.max() / d.min()


def test_decoupling_solver_refuses_non_finite_and_exactly_singular_matrices():
    solver = DecouplingSolver(5, damping_threshold=0.0)
    phi = np.zeros((3, 5))
    with pytest.raises(SingularityError, match="singular"):
        solver(phi, np.ones(3))
    phi[0, 0] = np.nan
    with pytest.raises(SingularityError, match="not finite"):
        solver(phi, np.ones(3))
    with pytest.raises(SingularityError, match="not finite"):
        DecouplingSolver(4)(np.full((4, 4), np.inf), np.ones(4))


def test_more_outputs_than_inputs_is_refused(paper_robot):
    dyn = ReducedDynamics(paper_robot, "paper")
    om = OutputMap(dyn.robot, [reference_point(1.0, 0.0), end_effector(dyn.robot)], dyn.S)
    with pytest.raises(InputError, match="cannot be decoupled"):
        LinearizingController(dyn, om, Gains())


@pytest.mark.parametrize("m", [2, 3, 5])
def test_commanded_acceleration_is_eq_23_and_its_float_form_agrees(rng, m):
    kp, kd = rng.uniform(0.5, 100.0, m), rng.uniform(0.5, 20.0, m)
    y_des, yd_des, ydd_des, y, yd = (rng.normal(size=m) for _ in range(5))
    expected = ydd_des + kd * (yd_des - yd) + kp * (y_des - y)
    np.testing.assert_allclose(commanded_acceleration(kp, kd, y_des, yd_des, ydd_des, y, yd), expected, rtol=1e-15)
    np.testing.assert_allclose(
        commanded_acceleration(np.diag(kp), np.diag(kd), y_des, yd_des, ydd_des, y, yd), expected, rtol=1e-14
    )
    floats = commanded_acceleration_floats(*(a.tolist() for a in (kp, kd, y_des, yd_des, ydd_des, y, yd)))
    np.testing.assert_array_equal(floats, commanded_acceleration(kp, kd, y_des, yd_des, ydd_des, y, yd))
