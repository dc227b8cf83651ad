"""Base-controller profiles (mobman.description.base_profile): diff_drive_controller's parameters and its limiter."""

from __future__ import annotations

import math
import warnings

import pytest

from mobman.description.base_profile import (
    AxisProfile,
    BaseProfile,
    base_profile_from_data,
    load_base_profile,
    tiago_base_profile,
)
from mobman.description.robots import tiago
from mobman.errors import BaseProfileWarning, InputError

DT = 0.01


def test_tiago_profile_has_the_controller_configuration():
    p = tiago_base_profile()
    assert p.linear.velocity_bounds() == (-0.2, 1.0)
    assert p.angular.velocity_bounds() == (-2.09, 2.09)
    assert (p.linear.max_acceleration, p.angular.max_acceleration) == (1.0, 2.09)
    assert (p.cmd_vel_timeout_s, p.wheel_radius_m, p.wheel_separation_m) == (0.25, 0.0985, 0.4044)
    drive = tiago().drive  # the shipped profile matches the model's wheels
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        p.check_robot(drive.wheel_radius_m, 2 * drive.half_track_m)


def test_the_limiter_clamps_the_change_by_the_direction_of_motion():
    """Forward: +a, -d; backward: -a_rev, +d_rev; at rest -a_rev .. +a (the controller's rule)."""
    axis = AxisProfile(min_velocity=-0.5, max_velocity=2.0, max_acceleration=1.0, max_deceleration=-3.0,
                       max_acceleration_reverse=-0.5, max_deceleration_reverse=4.0)  # fmt: skip
    assert axis.limited(1.5, 0.0, 0.0, DT) == pytest.approx(0.01)  # from rest: +a dt
    assert axis.limited(-1.5, 0.0, 0.0, DT) == pytest.approx(-0.005)  # from rest backward: a_rev dt
    assert axis.limited(0.0, 1.0, 1.0, DT) == pytest.approx(0.97)  # braking forward: d dt
    assert axis.limited(0.0, -0.4, -0.4, DT) == pytest.approx(-0.36)  # braking backward: d_rev dt
    assert axis.limited(-1.0, -0.499, -0.498, DT) == -0.5  # the reverse speed limit
    assert axis.limited(0.3, 0.3, 0.3, DT) == 0.3  # inside every limit: unchanged


def test_missing_limits_are_filled_in_as_the_controller_does():
    axis = AxisProfile(max_velocity=1.0, max_acceleration=2.0)
    assert axis.velocity_bounds() == (-1.0, 1.0)
    assert (axis.max_deceleration, axis.max_acceleration_reverse, axis.max_deceleration_reverse) == (-2.0, -2.0, 2.0)
    free = AxisProfile()
    assert free.velocity_bounds() == (-math.inf, math.inf)
    assert free.limited(123.0, 0.0, 0.0, DT) == 123.0


def test_jerk_is_limited_only_while_the_change_grows():
    axis = AxisProfile(max_jerk=10.0)
    # the change was 0, now asks for 0.05 per period: jerk allows 10 dt^2 = 0.001 more change
    assert axis.limited(0.05, 0.0, 0.0, DT) == pytest.approx(0.001)
    # the change shrinks (0.01 -> 0.005): no jerk limit
    assert axis.limited(0.025, 0.02, 0.01, DT) == pytest.approx(0.025)


def test_nested_dotted_and_older_parameter_names_are_read():
    nested = {"base": {"ros__parameters": {"linear": {"x": {"max_velocity": 1.0, "min_acceleration": -0.3,
                                                              "max_acceleration": 0.5}}}}}  # fmt: skip
    p = base_profile_from_data(nested)
    assert p.linear.max_deceleration == -0.3 and p.linear.max_acceleration_reverse == -0.3
    dotted = base_profile_from_data({"angular.z.max_velocity": 2.0, "angular.z.has_velocity_limits": False})
    assert dotted.angular.velocity_bounds() == (-math.inf, math.inf)


@pytest.mark.parametrize(
    ("data", "message"),
    [
        ({"linear.x.max_velocty": 1.0}, "unknown parameter linear.x.max_velocty"),
        ({"linear.x.max_acceleration": -1.0}, "max_acceleration must be >= 0"),
        ({"linear.x.max_deceleration": 1.0, "linear.x.max_acceleration": 1.0}, "max_deceleration must be <= 0"),
        ({"linear.x.max_velocity": 1.0, "linear.x.min_velocity": 2.0}, "min_velocity 2.0 is above max_velocity"),
        ({"linear.x.max_velocity": "fast"}, "max_velocity must be a finite number"),
        ({"wheel_radius": -0.1}, "wheel_radius_m must be a finite number > 0"),
        ({"linear.x.has_velocity_limits": "yes"}, "has_velocity_limits must be true or false"),
        ([1, 2], "is not a YAML mapping"),
    ],
)
def test_a_bad_profile_is_refused_naming_the_parameter(data, message):
    with pytest.raises(InputError, match=message):
        base_profile_from_data(data, "my.yaml")


def test_files_are_read_and_their_errors_named(tmp_path):
    path = tmp_path / "base.yaml"
    path.write_text("ctrl:\n  ros__parameters:\n    linear:\n      x:\n        max_velocity: 0.7\n", encoding="utf-8")
    assert load_base_profile(path).linear.velocity_bounds() == (-0.7, 0.7)
    path.write_text("a: [1\n", encoding="utf-8")
    with pytest.raises(InputError, match="is not YAML"):
        load_base_profile(path)
    with pytest.raises(InputError, match="the base profile .* does not exist"):
        load_base_profile(tmp_path / "missing.yaml")


def test_a_profile_whose_wheels_differ_from_the_model_is_warned_about():
    p = BaseProfile(wheel_radius_m=0.12, source="mine.yaml")
    with pytest.warns(BaseProfileWarning, match="wheel_radius 0.12 m"):
        p.check_robot(0.0985, 0.4044, "TIAGo")
