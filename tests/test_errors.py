import pickle

import pytest

from mobman.errors import InputError, MobmanError, ModelError, SimulationError


def test_options_are_spelled_as_keyword_arguments_or_as_flags():
    error = ModelError(
        "found none; pass {wheel_joints}, {end_effector_frame} or {wheel_radius}; {wheel_radius} must be > 0 {other}",
        options={"wheel_joints": ("right", "left"), "end_effector_frame": "link", "wheel_radius": None},
    )
    assert str(error) == (
        "found none; pass wheel_joints=(right, left), end_effector_frame=link or wheel_radius; "
        "wheel_radius must be > 0 {other}"
    )
    flags = {"wheel_joints": "--wheel-joints", "wheel_radius": "--wheel-radius"}
    assert error.spelled(flags) == (
        "found none; pass --wheel-joints right left, end_effector_frame=link or --wheel-radius; "
        "--wheel-radius must be > 0 {other}"
    )
    assert error.spelled() == str(error)


def test_a_message_without_options_is_left_as_it_is():
    text = "set {'a': 1} is not {b}"
    assert str(InputError(text)) == text == InputError(text).spelled({"b": "--b"})
    assert str(MobmanError()) == ""


def test_a_hint_joins_the_message_and_keeps_the_error_what_it_was():
    error = SimulationError("the simulation diverged.", time_s=1.5, partial_result="log")
    error.add_hint("try {control_rate_hz} or higher", {"control_rate_hz": "20"})
    assert str(error) == "the simulation diverged; try control_rate_hz=20 or higher"
    assert error.spelled({"control_rate_hz": "--rate"}) == "the simulation diverged; try --rate 20 or higher"
    assert (error.time_s, error.partial_result) == (1.5, "log")
    with pytest.raises(SimulationError, match="control_rate_hz=20"):
        raise error


def test_an_error_with_options_survives_pickling_as_its_message():
    error = ModelError("pass {arm_joints}", options={"arm_joints": ("joint", "...")})
    copy = pickle.loads(pickle.dumps(error))
    assert type(copy) is ModelError and str(copy) == "pass arm_joints=(joint, ...)"
