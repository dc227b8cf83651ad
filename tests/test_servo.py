"""The drives' PI velocity servo on a single joint H nu' = tau (the torque held over each period), against the
closed forms of its continuous closed loop and the stability bound of its discrete one."""

import math

import numpy as np
import pytest

from mobman.control.servo import ServoOptions, VelocityServo, servo_gains
from mobman.core.dynamics import ReducedDynamics
from mobman.errors import InputError

H = 0.5  # the joint's inertia [kg m^2]


def simulate(servo, nu_cmd, duration_s, *, load=0.0, feedforward=None, clip=None, blocked=False):
    """nu_k, tau_k and the servo's integral I_k of a joint H nu' = tau - load, the torque held over each period
    (so nu_{k+1} = nu_k + dt (tau_k - load) / H exactly); ``clip`` clips the torque outside the servo."""
    dt, nu, rows = servo.dt_s, 0.0, []
    for _ in range(int(round(duration_s / dt)) + 1):
        tau = servo.torque([nu_cmd], [nu], None if feedforward is None else [feedforward])[0]
        if clip is not None:
            tau = float(np.clip(tau, -clip, clip))
        rows.append((nu, tau, servo.integral[0]))
        if not blocked:
            nu += dt * (tau - load) / H
    return np.array(rows).T


def step_response(t, w, zeta):
    """n(t) of N / N_cmd = (2 zeta w s + w^2) / (s^2 + 2 zeta w s + w^2) for a unit step, and n'(t)."""
    if zeta == 1.0:
        return 1.0 - (1.0 - w * t) * np.exp(-w * t), w * np.exp(-w * t) * (2.0 - w * t)
    wd = w * math.sqrt(1.0 - zeta**2)
    k = zeta / math.sqrt(1.0 - zeta**2)
    decay = np.exp(-zeta * w * t)
    n = 1.0 - decay * (np.cos(wd * t) - k * np.sin(wd * t))
    dn = decay * (
        2.0 * zeta * w * np.cos(wd * t) + w * (1.0 - 2.0 * zeta**2) / math.sqrt(1.0 - zeta**2) * np.sin(wd * t)
    )
    return n, dn


def servo(options, dt_s, effort=None):
    kv, ki = servo_gains([H], options)
    return VelocityServo(kv, ki, None if effort is None else [effort], dt_s)


@pytest.mark.parametrize("zeta", [1.0, 0.5])
@pytest.mark.parametrize("dt_s", [1e-3, 1e-4])
def test_step_response_matches_the_second_order_closed_form(zeta, dt_s):
    options = ServoOptions(40.0, zeta)
    nu, _, _ = simulate(servo(options, dt_s), 1.0, 0.3)
    t = dt_s * np.arange(nu.size)
    n, dn = step_response(t, 40.0, zeta)
    np.testing.assert_allclose(n[1:] - n[:-1], dt_s * dn[:-1], atol=dt_s**2 * 40.0**2 * 3.0)  # n' is n's rate
    # the held torque and the integral's update delay the sampled loop by about half a period: the error is
    # at most dt max |n'| (measured 0.55 w_s dt for zeta = 1, 0.49 w_s dt for zeta = 0.5)
    np.testing.assert_allclose(nu, n, rtol=0.0, atol=dt_s * np.abs(dn).max())


def test_critically_damped_step_overshoots_by_exp_minus_2_at_2_over_w():
    w, dt = 40.0, 1e-5
    nu, _, _ = simulate(servo(ServoOptions(w, 1.0), dt), 1.0, 0.2)
    assert nu.max() == pytest.approx(1.0 + math.exp(-2.0), abs=w * dt)
    assert dt * nu.argmax() == pytest.approx(2.0 / w, abs=0.01 * 2.0 / w)


def test_gains_from_the_reduced_inertia(paper_robot):
    dyn = ReducedDynamics(paper_robot, "full")
    q0 = paper_robot.configuration(paper_robot.neutral_coordinates(arm=[0.3, -1.2]))
    options = ServoOptions(50.0, 0.8)
    s = VelocityServo.from_dynamics(dyn, q0, options, [200.0, 200.0, 100.0, 100.0], 1e-3)
    h = dyn.reduced_inertia(q0)
    np.testing.assert_allclose(s.kv, 2.0 * 0.8 * 50.0 * h, rtol=1e-15)
    np.testing.assert_allclose(s.ki, 50.0**2 * h, rtol=1e-15)
    assert s.dt_s == 1e-3 and s.effort_limits.tolist() == [200.0, 200.0, 100.0, 100.0]


def _coupled_rate_error(servo_, inertia, steps, dt):
    """The rate error of H nu' = tau under ``servo_`` (torque held over dt, exact for a constant H)
    after a unit step of every joint's command, over ``steps`` periods: its largest entry at the end."""
    nu, cmd = np.zeros(len(inertia)), np.ones(len(inertia))
    h_inv = np.linalg.inv(inertia)
    for _ in range(steps):
        nu = nu + dt * h_inv @ servo_.torque(cmd, nu)
        if np.abs(nu).max() > 1e6:  # diverged: stop before overflow
            return math.inf
    return float(np.abs(cmd - nu).max())


def test_scaling_by_the_joint_space_inertia_keeps_tiagos_coupled_loop_stable(tiago):
    """At 1 kHz, per-joint gains on H_jj make one of TIAGo's coupled modes 142 times faster than designed
    (unstable); gains scaled by the whole H0 put every mode at w_s: after 0.5 s (20 time constants) the
    rate error is below 1e-6 of the step."""
    dyn = ReducedDynamics(tiago, "full")
    h0 = dyn.reduced_inertia(tiago.configuration(tiago.neutral_coordinates(arm=np.zeros(tiago.n_arm))))
    kv, ki = servo_gains(np.diag(h0), ServoOptions())
    assert _coupled_rate_error(VelocityServo(np.diag(kv), np.diag(ki)), h0, 500, 1e-3) > 1e3  # diverged
    kv, ki = servo_gains(h0, ServoOptions())
    assert _coupled_rate_error(VelocityServo(kv, ki), h0, 500, 1e-3) < 1e-6


@pytest.mark.parametrize("w_dt, stable", [(0.80, True), (0.86, False)])
def test_the_discrete_loop_is_stable_below_w_dt_of_0_83(w_dt, stable, paper_robot):
    """Jury on z^2 - (2 - a - b) z + 1 - a: for zeta = 1 stable iff (w dt)^2 + 4 w dt < 4, w dt < 0.828."""
    options = ServoOptions(w_dt / 1e-3, 1.0)
    assert options.stable_at(1e-3) is stable
    nu, _, _ = simulate(servo(options, 1e-3), 1.0, 1.0)
    tail = np.abs(nu[-100:] - 1.0).max()
    assert (tail < 1e-9) if stable else (tail > 1e3)
    dyn = ReducedDynamics(paper_robot, "full")
    q0 = paper_robot.configuration(paper_robot.neutral_coordinates())
    if not stable:
        with pytest.raises(InputError, match="unstable"):
            VelocityServo.from_dynamics(dyn, q0, options, None, 1e-3)


def test_a_stalled_joint_does_not_wind_up():
    options = ServoOptions()
    s = servo(options, 1e-3, effort=2.0)
    _, tau, integral = simulate(s, 1.0, 10.0, blocked=True)
    np.testing.assert_array_equal(tau, 2.0)  # K_v e = 2 zeta w H = 40 N m > 2 N m from the first sample
    # saturated in the error's direction from the start: the integral never moves (it would reach 10 rad)
    np.testing.assert_array_equal(integral, 0.0)


def test_anti_windup_bounds_the_overshoot_of_a_saturated_step():
    options, limit = ServoOptions(), 2.0
    nu, tau, integral = simulate(servo(options, 1e-3, effort=limit), 2.0, 2.0)
    assert np.abs(tau).max() <= limit
    _, ki = servo_gains([H], options)
    assert np.abs(integral).max() <= limit / ki[0] + 1e-3 * 2.0  # one period's error beyond tau_max / K_i
    assert nu.max() - 2.0 < 0.01 and abs(nu[-1] - 2.0) < 1e-6  # measured 0.3 % overshoot
    # the same loop with the clip outside the servo (no anti-windup) overshoots by 90 %
    wound, _, wound_integral = simulate(servo(options, 1e-3), 2.0, 2.0, clip=limit)
    assert wound.max() - 2.0 > 1.5 and np.abs(wound_integral).max() > 0.4


def test_the_integral_carries_a_constant_load_unless_it_is_fed_forward():
    options, load = ServoOptions(), 3.0
    nu, _, integral = simulate(servo(options, 1e-3), 1.0, 1.0, load=load)
    _, ki = servo_gains([H], options)
    assert nu[-1] == pytest.approx(1.0, abs=1e-9)
    assert integral[-1] == pytest.approx(load / ki[0], rel=1e-9)  # K_i I = load at rest on the command
    nu, _, integral = simulate(servo(options, 1e-3), 1.0, 1.0, load=load, feedforward=load)
    assert nu[-1] == pytest.approx(1.0, abs=1e-9) and abs(integral[-1]) < 1e-12


def test_reset_zeroes_the_integral():
    s = servo(ServoOptions(), 1e-3)
    s.torque([1.0], [0.0])
    assert s.integral[0] == pytest.approx(1e-3)
    s.reset()
    np.testing.assert_array_equal(s.integral, 0.0)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"bandwidth_rad_s": 0.0}, "bandwidth_rad_s"),
        ({"bandwidth_rad_s": math.nan}, "bandwidth_rad_s"),
        ({"damping_ratio": -1.0}, "damping_ratio"),
        ({"damping_ratio": math.inf}, "damping_ratio"),
    ],
)
def test_options_must_be_positive_and_finite(kwargs, match):
    with pytest.raises(InputError, match=match):
        ServoOptions(**kwargs)


@pytest.mark.parametrize(
    "args, match",
    [
        (([-1.0], [1.0]), "kv"),
        (([1.0], [math.nan]), "ki"),
        (([1.0], [0.0]), "ki"),
        (([math.inf], [1.0]), "kv"),
        (([1.0, 2.0], [1.0]), "ki"),
        (([1.0], [1.0], [0.0]), "effort_limits"),
        (([1.0], [1.0], [math.nan]), "effort_limits"),
        (([1.0], [1.0], None, 0.0), "dt_s"),
    ],
)
def test_bad_gains_limits_or_period_are_input_errors(args, match):
    with pytest.raises(InputError, match=match):
        VelocityServo(*args)


def test_bad_rates_and_inertias_are_input_errors():
    s = VelocityServo([1.0, 1.0], [1.0, 1.0], [math.inf, 2.0])
    with pytest.raises(InputError, match="nu_cmd"):
        s.torque([1.0], [0.0, 0.0])
    with pytest.raises(InputError, match="nu"):
        s.torque([1.0, 0.0], [math.nan, 0.0])
    with pytest.raises(InputError, match="inertia"):
        servo_gains([0.5, 0.0], ServoOptions())


def test_one_pi_per_joint_is_stable_on_tiago_with_its_drives_armature(tiago):
    """With the drives' armature a the plant's inertia is H0 + diag(a); one PI per joint tuned on its diagonal
    (VelocityServo.decentralized) then settles every joint, where the same PI without armature diverges, and the servo
    refuses that one. The modes of (H0 + A)^-1 diag(H0 + A) lie in [0.44, 6.4] here: the slowest runs at 0.44 w_s, so
    after 1 s (17 of its time constants) the rate error is below 1e-6 of the step."""
    from mobman.description.drive_profile import tiago_drive_profile

    dyn = ReducedDynamics(tiago, "full")
    q0 = tiago.configuration(tiago.neutral_coordinates(arm=np.zeros(tiago.n_arm)))
    h0 = dyn.reduced_inertia(q0)
    armature = tiago_drive_profile().arrays(tiago).armature
    servo_ = VelocityServo.decentralized(dyn, q0, armature, ServoOptions(), None, 1e-3)
    diagonal = np.diag(h0) + armature
    kv, ki = servo_gains(diagonal, ServoOptions())
    np.testing.assert_array_equal(servo_.kv, kv)  # per joint: 2 zeta w_s m_j, no coupling terms
    np.testing.assert_array_equal(servo_.ki, ki)
    assert np.count_nonzero(kv - np.diag(np.diag(kv))) == 0
    assert _coupled_rate_error(servo_, h0 + np.diag(armature), 1000, 1e-3) < 1e-6
    with pytest.raises(InputError, match=r"one PI per joint .* unstable .* 165\.7 times"):
        VelocityServo.decentralized(dyn, q0, np.zeros(tiago.n_nu), ServoOptions(), None, 1e-3)
    with pytest.raises(InputError, match="armature"):
        VelocityServo.decentralized(dyn, q0, -armature, ServoOptions(), None, 1e-3)
