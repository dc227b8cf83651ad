"""Sensing and estimation: encoders, wheel odometry, localization fixes, noise."""

import math

import numpy as np
import pytest

from mobman.core.constraints import RollingConstraints
from mobman.errors import InputError
from mobman.sim.faults import Faults, controller_robot
from mobman.sim.sensing import SensingOptions, Sensor, odometry_step, pose_error, quantize

DT = 1e-3


def _arc(robot, wheel_rates, n):
    """True (coords, nu) of a platform rolling without slipping at constant wheel rates, in closed form:
    a circle of curvature omega / v (or a straight line), with the wheel angles growing linearly."""
    g = RollingConstraints(robot).base_from_wheels
    v, _, omega = g @ wheel_rates
    states = []
    for k in range(n + 1):
        t = k * DT
        coords = robot.neutral_coordinates()
        if abs(omega) > 0:
            radius = v / omega
            coords[:3] = radius * math.sin(omega * t), radius * (1 - math.cos(omega * t)), omega * t
        else:
            coords[:3] = v * t, 0.0, 0.0
        coords[robot.wheel_v_indices] = np.asarray(wheel_rates) * t
        nu = np.zeros(robot.n_nu)
        nu[:2] = wheel_rates
        states.append((coords, nu))
    return states


def test_exact_sensing_passes_the_truth_through(paper_robot):
    sensor = Sensor(paper_robot, Faults(), SensingOptions(), DT)
    coords, nu = np.ones(paper_robot.nv), np.ones(paper_robot.n_nu)
    seen = sensor.measure(coords, nu)
    assert seen[0] is coords and seen[1] is nu
    assert SensingOptions().exact and SensingOptions().describe() == "exact"


def test_sensor_noise_is_reproducible_from_its_seed(paper_robot):
    f = Faults(coordinate_noise=1e-3, rate_noise=1e-2, seed=3)
    a, b = Sensor(paper_robot, f, SensingOptions(), DT), Sensor(paper_robot, f, SensingOptions(), DT)
    z, nu = np.zeros(paper_robot.nv), np.zeros(paper_robot.n_nu)
    for _ in range(3):
        za, na = a.measure(z, nu)
        zb, nb = b.measure(z, nu)
        assert np.array_equal(za, zb) and np.array_equal(na, nb)
    assert 0 < np.abs(za).max() < 1e-2
    a.reset()
    np.testing.assert_array_equal(a.measure(z, nu)[0], Sensor(paper_robot, f, SensingOptions(), DT).measure(z, nu)[0])


def test_encoders_read_whole_counts(paper_robot):
    res_w, res_a = 2 * math.pi / 4096, 1e-3
    sensor = Sensor(
        paper_robot, Faults(), SensingOptions(wheel_encoder_resolution_rad=res_w, arm_encoder_resolution=res_a), DT
    )
    rng = np.random.default_rng(0)
    coords = rng.uniform(-3, 3, paper_robot.nv)
    seen, _ = sensor.measure(coords, np.zeros(paper_robot.n_nu))
    np.testing.assert_array_equal(seen[:3], coords[:3])  # the pose is not an encoder reading
    wheels, arm = paper_robot.wheel_v_indices, paper_robot.arm_v_indices
    for idx, res in ((wheels, res_w), (arm, res_a)):
        counts = seen[idx] / res
        np.testing.assert_allclose(counts, np.round(counts), atol=1e-9)  # whole counts
        assert np.all(np.abs(seen[idx] - coords[idx]) <= res / 2 + 1e-12)  # the nearest count
    np.testing.assert_array_equal(quantize(coords, np.zeros(paper_robot.nv)), coords)


@pytest.mark.parametrize("wheel_rates", [(2.0, 2.0), (3.0, 1.0), (-1.0, 2.5)])
def test_odometry_follows_rolling_without_slip(paper_robot, wheel_rates):
    """Midpoint dead reckoning of a constant-curvature arc: each step moves ds along the chord's heading
    instead of the chord 2 R sin(dtheta / 2), an error of ds dtheta^2 / 24 per step, so after n steps
    the position is off by at most n ds dtheta^2 / 24 (and the heading is exact)."""
    states = _arc(paper_robot, np.array(wheel_rates), 2000)
    sensor = Sensor(paper_robot, Faults(), SensingOptions(odometry=True), DT)
    est = np.array([sensor.measure(c, nu)[0][:3] for c, nu in states])
    truth = np.array([c[:3] for c, _ in states])
    v, _, omega = RollingConstraints(paper_robot).base_from_wheels @ np.array(wheel_rates)
    bound = len(states) * abs(v) * DT * (omega * DT) ** 2 / 24 + 1e-12
    err = pose_error(est, truth)
    assert np.abs(err[:, 0]).max() <= bound
    assert np.abs(err[:, 1]).max() < 1e-12


def test_odometry_with_a_wrong_wheel_radius_drifts_in_proportion(paper_robot):
    """The controller's odometry with r (1 + e) on a straight run reads a distance (1 + e) times the true one."""
    states = _arc(paper_robot, np.array([2.0, 2.0]), 1000)
    believed = controller_robot(paper_robot, Faults(wheel_radius_error=0.02))
    sensor = Sensor(believed, Faults(), SensingOptions(odometry=True), DT)
    for c, nu in states:
        est, _ = sensor.measure(c, nu)
    assert est[0] == pytest.approx(1.02 * states[-1][0][0], rel=1e-12)


def test_localization_fixes_reset_the_estimate(paper_robot):
    """With fixes at 10 Hz and a 2 % wheel-radius error, the estimate is the truth plus the fix's noise at
    each fix and drifts only in between; without fixes it drifts the whole way."""
    states = _arc(paper_robot, np.array([2.0, 2.0]), 1000)
    believed = controller_robot(paper_robot, Faults(wheel_radius_error=0.02))
    fixed = Sensor(
        believed,
        Faults(),
        SensingOptions(odometry=True, localization_rate_hz=10.0, localization_noise_m=1e-3, seed=2),
        DT,
    )
    errors = [abs(fixed.measure(c, nu)[0][0] - c[0]) for c, nu in states]
    v = 0.02 * 2.0 * paper_robot.drive.wheel_radius_m  # drift rate of the wrong radius [m/s]
    assert max(errors) <= 0.1 * v + 5e-3  # at most one fix interval of drift plus a 5-sigma fix error
    assert errors[-1] < 0.02 * states[-1][0][0] / 2  # far less than without fixes


def test_odometry_step_turns_on_the_spot(paper_robot):
    g = RollingConstraints(paper_robot).base_from_wheels
    pose = odometry_step(np.array([1.0, 2.0, 0.3]), np.array([0.5, -0.5]), g)
    assert pose[:2] == pytest.approx([1.0, 2.0]) and pose[2] == pytest.approx(0.3 + g[2] @ [0.5, -0.5])


@pytest.mark.parametrize(
    "kwargs",
    [
        {"wheel_encoder_resolution_rad": -1.0},
        {"arm_encoder_resolution": float("nan")},
        {"localization_rate_hz": float("inf"), "odometry": True},
        {"localization_noise_m": -0.1},
        {"localization_rate_hz": 5.0},  # fixes without odometry
        {"odometry": 1},
        {"seed": 0.5},
    ],
)
def test_bad_sensing_options_are_refused(kwargs):
    with pytest.raises(InputError):
        SensingOptions(**kwargs)
