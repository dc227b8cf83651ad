"""The velocity-level coordination law against the closed forms of its error dynamics on a kinematic plant
(the joints follow nu_cmd exactly), and its twist, null-space term and velocity limits."""

import math

import numpy as np
import pytest

from mobman.control.velocity import VelocityCoordinationLaw, VelocityGains, twist_from_wheels
from mobman.control.whole_body import WholeBodyController
from mobman.core.dynamics import ReducedDynamics
from mobman.core.preferred import preferred_configuration
from mobman.description.limits import urdf_limits
from mobman.errors import InputError
from mobman.paths import PathSample
from mobman.se2 import rotate

K_E, K_R = 10.0, 2.0  # the default gains, written out: the closed forms below use these numbers


@pytest.fixture(scope="module", params=["paper", "tiago"])
def setup(request):
    """(robot, dynamics, preferred configuration, end-effector dims) of the paper robot (square Phi) and
    TIAGo (redundant), with Pr and the posture chosen as mobman.studies.scenarios chooses them."""
    from mobman.description.robots import robot_by_name

    robot = robot_by_name(request.param)
    return robot, ReducedDynamics(robot, "full"), preferred_configuration(robot), 2 if robot.arm_is_planar() else 3


def make_law(setup, coordination="arm_leads", **kwargs):
    robot, dyn, pref, dims = setup
    return VelocityCoordinationLaw(
        dyn, pref.reference_point_m, ee_dims=dims, preferred_arm_q=pref.arm_q, coordination=coordination, **kwargs
    )


def line(start, velocity):
    """A straight path at constant velocity, as a function of time."""
    start, velocity = np.asarray(start, dtype=float), np.asarray(velocity, dtype=float)
    return lambda t: PathSample(start + velocity * t, velocity.copy(), np.zeros_like(velocity))


def run_continuous(law, coords0, path, t_end, dt=1e-3):
    """The law as a continuous-time vector field on the kinematic plant (nu = nu_cmd, evaluated at every
    RK4 stage), state (coords, z) with z' = e_r; returns the times, the outputs y, and whether any sample
    was damped."""
    robot, S, n = law.robot, law.dynamics.S, law.robot.nv

    def rate(t, x):
        c, z = x[:n], x[n:]
        cmd = law.command(robot.configuration(c), np.zeros(robot.n_nu), path(t), c, z)
        y = cmd.outputs.y
        return np.concatenate((robot.coordinate_rates(c, S @ cmd.nu_cmd), y[:2] - y[law.dims :])), cmd

    steps = int(round(t_end / dt))
    x, ys, damped = np.concatenate((coords0, np.zeros(2))), [], False
    for k in range(steps + 1):
        k1, cmd = rate(k * dt, x)
        ys.append(cmd.outputs.y)
        damped |= cmd.damped
        k2, _ = rate((k + 0.5) * dt, x + 0.5 * dt * k1)
        k3, _ = rate((k + 0.5) * dt, x + 0.5 * dt * k2)
        k4, _ = rate((k + 1) * dt, x + dt * k3)
        x = x + dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    return dt * np.arange(steps + 1), np.array(ys), damped


def start(setup, law):
    """The arm 0.1 rad (or m) off its preferred posture, so that Pr is not on the end effector, and y there."""
    robot, _, pref, _ = setup
    coords0 = robot.neutral_coordinates(arm=pref.arm_q + 0.1)
    return coords0, law.outputs.positions(robot.configuration(coords0))


@pytest.mark.parametrize("coordination", ["seed", "arm_leads"])
def test_end_effector_error_decays_as_exp_of_minus_k_e_t(setup, coordination):
    law = make_law(setup, coordination)
    d = law.dims
    coords0, y0 = start(setup, law)
    delta = np.array([0.03, -0.02, 0.01])[:d]
    path = line(y0[:d] + delta, np.array([0.0, 0.5, 0.0])[:d])
    t, y, damped = run_continuous(law, coords0, path, 0.5)
    assert not damped
    error = np.array([path(ti).position for ti in t]) - y[:, :d]
    # RK4 on e' = -K_e e: global error about t K_e (K_e dt)^4 / 120 |e(0)| = 1.6e-11 m here; 1e-10 m allows
    # for the rest of the state, while a gain off by 1e-8 would already fail
    np.testing.assert_allclose(error, delta * np.exp(-K_E * t)[:, None], rtol=0.0, atol=1e-10)


@pytest.mark.parametrize("coordination", ["seed", "arm_leads"])
def test_reference_point_error_on_a_line_at_constant_velocity(setup, coordination):
    law = make_law(setup, coordination)
    d = law.dims
    coords0, y0 = start(setup, law)
    speed = np.array([0.0, 0.5, 0.0])[:d]
    path = line(y0[:d], speed)  # the end effector starts on its path: e_e = 0, y_e' = V throughout
    t, y, damped = run_continuous(law, coords0, path, 3.0)
    assert not damped
    e_r = y[:, :2] - y[:, d:]
    e0, v = e_r[0], speed[:2]
    assert np.linalg.norm(e0) > 0.02
    if coordination == "seed":  # e_r' = -K_r e_r
        expected = e0 * np.exp(-K_R * t)[:, None]
    else:  # e_r'' + 2 K_r e_r' + K_r^2 e_r = 0, e_r(0) = e0, e_r'(0) = V - 2 K_r e0
        expected = (e0 + (v - K_R * e0) * t[:, None]) * np.exp(-K_R * t)[:, None]
    np.testing.assert_allclose(e_r, expected, rtol=0.0, atol=1e-10)


def test_arm_leads_sampled_at_1_khz_follows_the_torque_laws_pr_dynamics(setup):
    """The way a robot runs it: one compute() per period, its own integral, nu_cmd held over the period."""
    robot, dyn, _, _ = setup
    dt = 1e-3
    law = make_law(setup, "arm_leads", dt_s=dt)
    d = law.dims
    coords, y0 = start(setup, law)
    speed = np.array([0.0, 0.5, 0.0])[:d]
    path = line(y0[:d], speed)
    nu, e_r = np.zeros(robot.n_nu), []
    for k in range(2001):
        cmd = law.compute(robot.configuration(coords), nu, path(k * dt), coords)
        e_r.append(cmd.outputs.y[:2] - cmd.outputs.y[d:])
        nu = cmd.nu_cmd
        v = dyn.S @ nu  # held over the period: a midpoint step in the heading is exact to O(dt^3)
        coords = coords + dt * robot.coordinate_rates(coords + 0.5 * dt * robot.coordinate_rates(coords, v), v)
    t, e_r = dt * np.arange(2001)[:, None], np.array(e_r)
    e0 = e_r[0]
    c = speed[:2] - K_R * e0
    expected = (e0 + c * t) * np.exp(-K_R * t)
    slope = (c - K_R * (e0 + c * t)) * np.exp(-K_R * t)  # e_r' of the closed form
    # holding the command over a period and the forward-Euler integral delay the response by at most one
    # period: |error| <= dt max |e_r'| = 4e-4 m (measured 7e-5 m on the paper robot, 1e-4 m on TIAGo)
    np.testing.assert_allclose(e_r, expected, rtol=0.0, atol=dt * np.abs(slope).max())


def random_state(robot, rng, pref):
    x, y, heading = rng.uniform(-2.0, 2.0), rng.uniform(-2.0, 2.0), rng.uniform(-math.pi, math.pi)
    coords = robot.neutral_coordinates(
        x=x, y=y, heading=heading, arm=pref.arm_q + rng.normal(scale=0.15, size=robot.n_arm)
    )
    return coords, robot.configuration(coords)


def test_the_twist_is_the_diff_drive_mapping_and_moves_pr_as_phi_says(setup, rng):
    robot, _, pref, d = setup
    law = make_law(setup)
    r, b = robot.drive.wheel_radius_m, robot.drive.half_track_m
    s_r, s_l = robot.drive.forward_sign
    closed_form = np.array([[r * s_r / 2, r * s_l / 2], [r * s_r / (2 * b), -r * s_l / (2 * b)]])
    np.testing.assert_allclose(twist_from_wheels(law.dynamics), closed_form, rtol=1e-12, atol=1e-15)
    a = np.array(robot.drive.axle_midpoint_m)
    pr = np.array(pref.reference_point_m)
    for _ in range(5):
        coords, q = random_state(robot, rng, pref)
        target = PathSample(rng.normal(size=d), rng.normal(size=d), np.zeros(d))
        cmd = law.command(q, rng.normal(size=robot.n_nu), target, coords, rng.normal(size=2))
        v, omega = cmd.twist
        np.testing.assert_allclose(cmd.twist, closed_form @ cmd.nu_cmd[:2], rtol=1e-12, atol=1e-14)
        # Pr's world velocity from the twist of P0: R(phi) (v - omega (pr - a)_y, omega (pr - a)_x)
        pr_rate = rotate(coords[2], np.array([v - omega * (pr - a)[1], omega * (pr - a)[0]]))
        phi_r = cmd.outputs.phi[d:]
        np.testing.assert_array_equal(phi_r[:, 2:], 0.0)  # Pr moves with the wheels alone
        np.testing.assert_allclose(phi_r[:, :2] @ cmd.nu_cmd[:2], pr_rate, rtol=1e-12, atol=1e-14)
        if not cmd.damped:
            np.testing.assert_allclose(pr_rate, cmd.output_velocity[d:], rtol=1e-10, atol=1e-12)


def test_the_null_space_posture_term_leaves_the_outputs_untouched(tiago, rng):
    pref = preferred_configuration(tiago)
    dyn = ReducedDynamics(tiago, "full")
    law = VelocityCoordinationLaw(dyn, pref.reference_point_m, ee_dims=3, preferred_arm_q=pref.arm_q)
    still = VelocityCoordinationLaw(
        dyn, pref.reference_point_m, ee_dims=3, preferred_arm_q=pref.arm_q, gains=VelocityGains(posture_per_s=0.0)
    )
    for _ in range(5):
        coords, q = random_state(tiago, rng, pref)
        target = PathSample(pref.end_effector_m + rng.normal(scale=0.05, size=3), rng.normal(size=3), np.zeros(3))
        z = rng.normal(scale=0.1, size=2)
        cmd = law.command(q, np.zeros(tiago.n_nu), target, coords, z)
        assert not cmd.damped and law.redundant
        np.testing.assert_allclose(cmd.outputs.phi @ cmd.nu_cmd, cmd.output_velocity, rtol=0.0, atol=1e-10)
        least_norm, _, _ = law.solver(cmd.outputs.phi, cmd.output_velocity)
        np.testing.assert_allclose(still.command(q, np.zeros(tiago.n_nu), target, coords, z).nu_cmd, least_norm)
        # the posture term acts, in the null space, towards the preferred posture
        extra = cmd.nu_cmd - least_norm
        assert np.linalg.norm(extra) > 1e-3
        assert extra[2:] @ (pref.arm_q - coords[tiago.arm_v_indices]) > 0.0


def test_velocity_limits_scale_the_whole_command_and_keep_its_direction(paper_robot, rng):
    pref = preferred_configuration(paper_robot)
    dyn = ReducedDynamics(paper_robot, "full")
    limits = urdf_limits(paper_robot, velocity={"arm_joint1": 0.05, "wheel_left_joint": 0.5})
    common = dict(ee_dims=2, preferred_arm_q=pref.arm_q)
    free = VelocityCoordinationLaw(dyn, pref.reference_point_m, **common)
    limited = VelocityCoordinationLaw(dyn, pref.reference_point_m, limits=limits, **common)
    vmax = limits.joints.arrays()[1]
    coords = paper_robot.neutral_coordinates(arm=pref.arm_q + rng.normal(scale=0.1, size=2))
    q = paper_robot.configuration(coords)
    target = PathSample(pref.end_effector_m[:2] + 0.02, np.array([0.0, 0.5]), np.zeros(2))
    want = free.command(q, np.zeros(4), target, coords, np.zeros(2))
    got = limited.compute(q, np.zeros(4), target, coords)
    ratio = np.abs(want.nu_cmd) / vmax
    assert ratio.max() > 1.0 and got.scale == pytest.approx(1.0 / ratio.max(), rel=1e-15)
    np.testing.assert_allclose(got.nu_cmd, got.scale * want.nu_cmd, rtol=1e-15)
    assert np.abs(got.nu_cmd / vmax).max() == pytest.approx(1.0, rel=1e-14)
    np.testing.assert_allclose(got.twist, twist_from_wheels(dyn) @ got.nu_cmd[:2], rtol=1e-14)
    np.testing.assert_array_equal(limited.pr_integral, 0.0)  # a scaled sample does not wind the integral up
    loose = urdf_limits(paper_robot)  # the URDF's own limits do not bind here: the command is unchanged
    within = VelocityCoordinationLaw(dyn, pref.reference_point_m, limits=loose, **common)
    same = within.command(q, np.zeros(4), target, coords, np.zeros(2))
    assert same.scale == 1.0
    np.testing.assert_array_equal(same.nu_cmd, want.nu_cmd)


def test_from_controller_shares_the_torque_laws_parts(tiago, rng):
    pref = preferred_configuration(tiago)
    dyn = ReducedDynamics(tiago, "full")
    ctrl = WholeBodyController(dyn, pref.reference_point_m, ee_dims=3, preferred_arm_q=pref.arm_q, coordination="seed")
    law = VelocityCoordinationLaw.from_controller(ctrl)
    direct = VelocityCoordinationLaw(
        dyn, pref.reference_point_m, ee_dims=3, preferred_arm_q=pref.arm_q, coordination="seed"
    )
    assert law.outputs is ctrl.outputs and law.solver is ctrl.solver and law.coordination == "seed"
    coords, q = random_state(tiago, rng, pref)
    target = PathSample(pref.end_effector_m, np.array([0.0, 0.3, 0.0]), np.zeros(3))
    a = law.compute(q, np.zeros(tiago.n_nu), target, coords)
    b = direct.compute(q, np.zeros(tiago.n_nu), target, coords)
    np.testing.assert_array_equal(a.nu_cmd, b.nu_cmd)


def test_the_integral_advances_in_arm_leads_only_and_resets(paper_robot):
    pref = preferred_configuration(paper_robot)
    dyn = ReducedDynamics(paper_robot, "full")
    coords = paper_robot.neutral_coordinates(arm=pref.arm_q + 0.1)
    q = paper_robot.configuration(coords)
    target = PathSample(pref.end_effector_m[:2], np.zeros(2), np.zeros(2))
    for coordination, advances in (("arm_leads", True), ("seed", False)):
        law = VelocityCoordinationLaw(dyn, pref.reference_point_m, ee_dims=2, coordination=coordination, dt_s=0.01)
        cmd = law.compute(q, np.zeros(4), target, coords)
        law.compute(q, np.zeros(4), target, coords)
        e_r = cmd.outputs.y[:2] - cmd.outputs.y[2:]
        np.testing.assert_allclose(law.pr_integral, 2 * 0.01 * e_r if advances else 0.0, rtol=1e-15)
        law.reset()
        np.testing.assert_array_equal(law.pr_integral, 0.0)


BAD_GAINS = [
    ("end_effector_per_s", 0.0),
    ("reference_point_per_s", -1.0),
    ("posture_per_s", math.nan),
    ("end_effector_per_s", math.inf),
    ("posture_per_s", -0.5),
]


@pytest.mark.parametrize("field, value", BAD_GAINS)
def test_gains_must_be_positive_and_finite(field, value):
    with pytest.raises(InputError, match=field):
        VelocityGains(**{field: value})


def test_bad_arguments_are_input_errors(paper_robot, tiago):
    dyn = ReducedDynamics(paper_robot, "full")
    with pytest.raises(InputError, match="full model"):
        VelocityCoordinationLaw(ReducedDynamics(paper_robot, "paper"), (1.1, -0.5), ee_dims=2)
    with pytest.raises(InputError, match="coordination"):
        VelocityCoordinationLaw(dyn, (1.1, -0.5), ee_dims=2, coordination="platform_leads")  # type: ignore[arg-type]
    with pytest.raises(InputError, match="dt_s"):
        VelocityCoordinationLaw(dyn, (1.1, -0.5), ee_dims=2, dt_s=0.0)
    with pytest.raises(InputError, match="limits are for joints"):
        VelocityCoordinationLaw(dyn, (1.1, -0.5), ee_dims=2, limits=urdf_limits(tiago))
    law = VelocityCoordinationLaw(dyn, (1.1, -0.5), ee_dims=2)
    coords = paper_robot.neutral_coordinates()
    with pytest.raises(InputError, match="2 coordinates"):
        law.compute(paper_robot.configuration(coords), np.zeros(4), PathSample(*np.zeros((3, 3))), coords)
