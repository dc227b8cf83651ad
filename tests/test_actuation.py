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
