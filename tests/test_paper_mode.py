"""The closed-form paper mode against Pinocchio's general path (mobman.core.dynamics, control, integrators)."""

import math

import numpy as np
import pytest

from mobman.backends.paper_mode import PaperModeModel, PlatformState
from mobman.control import Gains, LinearizingController
from mobman.core.dynamics import ReducedDynamics
from mobman.core.outputs import OutputMap, reference_point
from mobman.description.loader import load_urdf
from mobman.description.parameters import PaperRobotParameters
from mobman.description.urdf_generator import paper_robot_urdf
from mobman.errors import ModelError
from mobman.paths import LinePath
from mobman.sim.integrators import integrate
from mobman.sim.simulation import SimulationOptions, simulate_paper_mode

# Rounding bounds: the closed form and Pinocchio's recursions add the same terms in another order,
# so they agree to a few ulps of the largest term (torques of order 10-100 N m, states of order 1).
TORQUE_RTOL = 1e-12
STATE_ATOL = 1e-13


def _platform_states(rng, n):
    for _ in range(n):
        coords = np.concatenate([rng.uniform(-5.0, 5.0, 2), rng.uniform(-math.pi, math.pi, 3)])
        yield coords, rng.uniform(-4.0, 4.0, 2)


@pytest.fixture(scope="module")
def dynamics(paper_robot):
    return ReducedDynamics(paper_robot, "paper")


@pytest.mark.parametrize("pr, damped", [((0.8, -0.5), False), ((1e-4, 0.3), True)])
@pytest.mark.parametrize("gains", [Gains(4.0, 4.0), Gains((9.0, 2.0), (10.0, 3.0))])
def test_law_equals_the_general_linearizing_controller(dynamics, rng, pr, damped, gains):
    """Same torques, u, v_cmd, Phi, Phidot nu and sigma_min as LinearizingController on Pinocchio, also in
    the damped branch (Pr 0.1 mm ahead of the axle: sigma_min ~ 1e-5 < eps = 0.01)."""
    platform = dynamics.robot
    general = LinearizingController(dynamics, OutputMap(platform, [reference_point(*pr)], dynamics.S), gains)
    closed = PaperModeModel(dynamics, pr, gains)
    for coords, nu in _platform_states(rng, 50):
        q = platform.configuration_unchecked(coords)
        y_des, yd_des, ydd_des = rng.normal(size=(3, 2))
        a = general.compute(q, nu, y_des, yd_des, ydd_des)
        b = closed.compute(q, nu, y_des, yd_des, ydd_des)
        assert a.damped == b.damped == damped
        # damped least squares amplifies rounding by up to 1 / eps = 100 (the inverse's largest gain)
        rtol = TORQUE_RTOL * (100.0 if damped else 1.0)
        assert np.abs(a.tau - b.tau).max() < rtol * (1.0 + np.abs(a.tau).max())
        assert np.abs(a.u - b.u).max() < rtol * (1.0 + np.abs(a.u).max())
        for name in ("y", "y_dot", "jacobian", "phi", "phi_dot_nu"):
            assert np.abs(getattr(a.outputs, name) - getattr(b.outputs, name)).max() < 1e-13, name
        assert np.abs(a.v_cmd - b.v_cmd).max() < 1e-12
        assert b.sigma_min == pytest.approx(a.sigma_min, rel=1e-12)


def test_dynamics_terms_equal_pinocchio(dynamics, rng):
    closed = PaperModeModel(dynamics, (0.8, -0.5), Gains())
    platform = dynamics.robot
    for coords, nu in _platform_states(rng, 50):
        q = platform.configuration_unchecked(coords)
        tau = rng.normal(scale=20.0, size=2)
        u = rng.normal(size=2)
        ref = dynamics.acceleration(q, nu, tau)
        assert np.abs(np.array(closed.nu_rate(*nu, *tau)) - ref).max() < TORQUE_RTOL * (1.0 + np.abs(ref).max())
        ref = dynamics.linearizing_torque(q, nu, u)
        assert np.abs(np.array(closed.torque(*nu, *u)) - ref).max() < TORQUE_RTOL * (1.0 + np.abs(ref).max())


def test_rk4_step_equals_the_general_integrator(dynamics, rng):
    closed = PaperModeModel(dynamics, (0.8, -0.5), Gains())
    right, left = dynamics.robot.wheel_v_indices
    for coords, nu in _platform_states(rng, 50):
        tau = rng.normal(scale=20.0, size=2)
        c_ref, nu_ref = integrate(dynamics, coords, nu, tau, 1e-3)
        s = closed.rk4_step(
            PlatformState(coords[0], coords[1], coords[2], coords[right], coords[left], nu[0], nu[1]), *tau, 1e-3
        )
        assert isinstance(s, PlatformState)
        got = np.array([s.x_m, s.y_m, s.heading_rad])
        assert np.abs(got - c_ref[:3]).max() < STATE_ATOL
        assert abs(s.wheel_r_rad - c_ref[right]) < STATE_ATOL and abs(s.wheel_l_rad - c_ref[left]) < STATE_ATOL
        assert np.abs(np.array([s.rate_r, s.rate_l]) - nu_ref).max() < STATE_ATOL


def test_a_paper_mode_run_replays_on_the_general_plant_and_law(paper_robot):
    """End to end: the logged torques are LinearizingController's at the logged states, and integrating them
    with the general Pinocchio plant reproduces the logged trajectory."""
    pr = (1.1, -0.5)
    res = simulate_paper_mode(
        paper_robot, LinePath(pr, math.radians(150.0), 0.5), pr, options=SimulationOptions(duration_s=1.0)
    )
    dyn = ReducedDynamics(paper_robot, "paper")
    platform = dyn.robot
    law = LinearizingController(dyn, OutputMap(platform, [reference_point(*pr)], dyn.S), Gains(4.0, 4.0))
    to_platform = paper_robot.velocity_index_map(platform)
    coords, nu = res["coords"][0][to_platform], res["nu"][0]
    worst_state = worst_tau = 0.0
    for k in range(len(res) - 1):
        worst_state = max(worst_state, float(np.abs(coords - res["coords"][k][to_platform]).max()))
        worst_state = max(worst_state, float(np.abs(nu - res["nu"][k]).max()))
        ref = law.compute(platform.configuration(coords), nu, res["y_des"][k], *_target_rates(k))
        worst_tau = max(worst_tau, float(np.abs(ref.tau - res["tau"][k]).max()))
        coords, nu = integrate(dyn, coords, nu, res["tau"][k], 1e-3)
    assert worst_state < 1e-11  # 1000 steps of rounding-level differences
    assert worst_tau < 1e-9


def _target_rates(k):
    v = 0.5 * np.array([math.cos(math.radians(150.0)), math.sin(math.radians(150.0))])
    return v, np.zeros(2)


def test_a_wheel_with_an_asymmetric_inertia_is_refused(tmp_path):
    """A wheel whose inertia is not symmetric about its axle makes H depend on the wheel angle: the closed
    form would be wrong, so paper mode refuses it."""
    urdf = paper_robot_urdf(PaperRobotParameters())
    wheel = '<inertia ixx="0.0025" ixy="0" ixz="0" iyy="0.005" iyz="0" izz="0.0025"/>'
    assert urdf.count(wheel) == 2
    urdf = urdf.replace(wheel, '<inertia ixx="0.0025" ixy="0" ixz="0" iyy="0.005" iyz="0" izz="0.004"/>', 1)
    path = tmp_path / "asymmetric_wheel.urdf"
    path.write_text(urdf)
    robot = load_urdf(path)
    with pytest.raises(ModelError, match="constant reduced inertia"):
        PaperModeModel(ReducedDynamics(robot, "paper"), (0.8, -0.5), Gains())
