"""The actuation interface: torque or velocity commands, the wheel slew limit, the actuation delay."""

import numpy as np
import pytest

from mobman.errors import InputError
from mobman.sim.actuation import ActuationOptions
from mobman.sim.sensing import SensingOptions
from mobman.studies.scenarios import run_named, whole_body_setup


def _run(robot_name="paper", duration_s=2.0, **kwargs):
    return run_named(robot_name, "circle", "full", duration_s=duration_s, backend="python", **kwargs)


def test_default_interface_is_the_torque_law_unchanged():
    """Torque mode with exact sensing is the whole-body law as before: the same log bit for bit."""
    a = _run()
    b = _run(actuation=ActuationOptions(), sensing=SensingOptions())
    for key in a.log:
        np.testing.assert_array_equal(a[key], b[key], err_msg=key)
    assert "nu_cmd" not in a.log and "pose_est" not in a.log
    assert a.info.actuation == ActuationOptions(mode="torque", delay_periods=0)


def test_a_delay_applies_each_command_one_period_later():
    """With delay_periods = 1 the torque logged at sample k acts during period k + 1: the applied sequence is
    the computed one shifted by a sample (the first command held over the first two periods)."""
    res = _run(duration_s=0.05, actuation=ActuationOptions(delay_periods=1))
    undelayed = _run(duration_s=0.05)
    assert res.info.actuation.delay_periods == 1
    assert not np.allclose(res["nu"][5:], undelayed["nu"][5:])  # the delay changes the run
    # the state after period 0 comes from the first command in both runs: the same
    np.testing.assert_allclose(res["nu"][1], undelayed["nu"][1], rtol=0, atol=1e-15)


def test_velocity_mode_logs_the_rate_commands_and_tracks():
    """Through the velocity interface on the exact plant the end effector still tracks the circle to well
    under a millimetre after the transient, and the drives' rates follow the commands."""
    res = _run("tiago", duration_s=4.0, actuation=ActuationOptions(mode="velocity"))
    late = res.t >= 2.0
    ee = np.linalg.norm(res["ee"] - res["ee_des"], axis=1)[late]
    assert np.sqrt(np.mean(ee**2)) < 1e-4
    lag = np.abs(res["nu_cmd"] - res["nu"])[late].max()
    assert lag < 0.02 * np.abs(res["nu_cmd"][late]).max()


def test_the_wheel_commands_change_no_faster_than_the_slew_limit():
    opts = ActuationOptions(mode="velocity", wheel_acceleration_m_s2=0.5)
    res = _run(duration_s=0.5, actuation=opts)
    setup = whole_body_setup("paper")
    step = 0.5 * 1e-3 / setup.robot.drive.wheel_radius_m  # rad/s per period
    change = np.abs(np.diff(res["nu_cmd"][:, :2], axis=0, prepend=0.0))
    assert change.max() <= step * (1 + 1e-12)
    assert change.max() >= 0.999 * step  # the limit binds at the start (the law asks for a jump)


@pytest.mark.parametrize(
    "kwargs",
    [{"mode": "thrust"}, {"delay_periods": -1}, {"delay_periods": 0.5}, {"delay_periods": True},
     {"wheel_acceleration_m_s2": 0.0}, {"wheel_acceleration_m_s2": float("nan")}],
)  # fmt: skip
def test_bad_actuation_options_are_refused(kwargs):
    with pytest.raises(InputError):
        ActuationOptions(**kwargs)


def test_an_unknown_plant_is_refused():
    with pytest.raises(InputError, match="plant must be one of"):
        _run(duration_s=0.01, plant="gazebo")  # type: ignore[arg-type]


def test_the_base_controller_holds_a_command_until_its_timeout_then_stops_within_its_limits():
    """TIAGo's profile (timeout 0.25 s, |v'| <= 1 m/s^2), period 10 ms: after the last command (v = 0.5 m/s) the
    controller holds it for 25 periods, then commands the stop, 0.01 m/s less per period, and counts those."""
    from mobman.description.base_profile import tiago_base_profile
    from mobman.sim.actuation import BaseLimiter

    limiter = BaseLimiter(tiago_base_profile(), np.eye(2), 0.01)
    v = 0.0
    while v < 0.5 - 1e-12:  # ramp up inside the profile (0.01 per period)
        v = float(limiter.wheels(np.array([v + 0.01, 0.0]))[0])
    held = [limiter.idle() for _ in range(25)]
    assert all(h is None for h in held) and limiter.stopped == 0
    after = [float(limiter.idle()[0]) for _ in range(60)]
    np.testing.assert_allclose(after[:3], [0.49, 0.48, 0.47], atol=1e-12)
    assert after[-1] == 0.0 and limiter.stopped == 60 and limiter.changed == 0
    limiter.wheels(np.array([0.0, 0.0]))  # a command arrives: the age starts again
    assert limiter.idle() is None


def test_a_lost_command_path_stops_the_base_after_its_timeout_and_the_law_takes_up_again():
    """TIAGo's figure-eight at 1 m/s through its base profile, 100 Hz, commands lost from 3 s for 2 s: the base
    controller holds the last command 0.25 s (to 3.25 s), then stops the base within its 1 m/s^2; when commands are
    back the law steps from what the drives had, and the limiter changes none of its commands."""
    from mobman.description.base_profile import tiago_base_profile
    from mobman.sim.faults import Faults
    from mobman.sim.simulation import simulate
    from mobman.studies.scenarios import named_spec

    actuation = ActuationOptions(mode="velocity", base_profile=tiago_base_profile(), command_period=10)
    spec = named_spec("tiago", "figure8", speed_m_s=1.0, duration_s=6.0, actuation=actuation)
    result = simulate(spec.replace(faults=Faults(command_loss_start_s=3.0, command_loss_s=2.0)))
    stopped = result["base_stopped"].astype(bool)
    assert result.t[stopped].min() == pytest.approx(3.25, abs=1e-9) and result.t[stopped].max() < 5.0
    during = (result.t > 3.8) & (result.t < 5.0)
    assert np.abs(result["v_p0"][during]).max() < 1e-3  # stopped (0.40 m/s at 3.25 s, 1 m/s^2)
    assert result["base_limited"].sum() == 0
    assert "no command reaches the drives for 2 s from t = 3 s" in result.info.faults.describe()
    with pytest.raises(InputError, match="a lost command path .* velocity interface"):
        spec.replace(faults=Faults(command_loss_start_s=3.0, command_loss_s=2.0), actuation=ActuationOptions())
    with pytest.raises(InputError, match="command_loss_s needs command_loss_start_s"):
        Faults(command_loss_s=1.0)


def test_the_drives_start_holding_the_robots_weight():
    """Through the velocity interface a robot asked to stay still stays still: its drives start with their integrals
    holding S^T g(q0) (the torso's 188 N of weight included), so no joint sags at the start (exact plant)."""
    from mobman.paths import CallbackPath
    from mobman.sim.simulation import simulate
    from mobman.studies.scenarios import named_spec

    spec = named_spec("tiago", "circle", duration_s=0.2, actuation=ActuationOptions(mode="velocity"))
    start, rest = spec.path.sample(0.0).position, np.zeros(3)
    result = simulate(spec.replace(path=CallbackPath(lambda t: (start, rest, rest), dims=3)))
    assert np.abs(result["nu"]).max() < 1e-6
