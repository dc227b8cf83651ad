"""Robot limits: read from the URDF through Pinocchio, overridden by name, validated, exported as metadata."""

import json
import math
import warnings

import numpy as np
import pinocchio as pin
import pytest

from mobman.core.model import MobileManipulator
from mobman.description.limits import JointLimits, PlatformLimits, RobotLimits, urdf_limits
from mobman.errors import InputError, MissingLimitWarning

PI = math.pi
TIAGO_ARM = tuple(f"arm_{i}_joint" for i in range(1, 8))


def _limits(**changes):
    """Valid limits of two joints, with ``changes`` applied."""
    kw = {
        "joint_names": ("a", "b"),
        "effort": (1.0, None),
        "velocity": (2.0, 3.0),
        "lower": (-1.0, None),
        "upper": (1.0, None),
    }
    kw.update(changes)
    return JointLimits(**kw)


# ------------------------------------------------------------------ reading the URDF
def test_paper_robot_limits_are_read_from_its_urdf(paper_robot):
    j = urdf_limits(paper_robot).joints
    assert j.joint_names == ("wheel_right_joint", "wheel_left_joint", "arm_joint1", "arm_joint2")
    assert j.effort == (200.0, 200.0, 100.0, 100.0)
    assert j.velocity == (50.0, 50.0, 10.0, 10.0)
    # continuous wheels have no position limit (Pinocchio's +-1.01 bounds of (cos, sin) are not one)
    assert j.lower == (None, None, pytest.approx(-PI), pytest.approx(-PI))
    assert j.upper == (None, None, pytest.approx(PI), pytest.approx(PI))


def test_tiago_limits_are_read_from_its_urdf(tiago):
    j = urdf_limits(tiago).joints
    assert j.joint_names == ("wheel_right_joint", "wheel_left_joint", "torso_lift_joint", *TIAGO_ARM)
    assert j.effort == pytest.approx((6.0, 6.0, 2000.0, 39.0, 39.0, 17.86, 17.86, 3.0, 6.6, 6.6))
    assert j.velocity == pytest.approx((10.152284264, 10.152284264, 0.07, 2.7, 3.66, 4.58, 4.58, 1.95, 1.76, 1.76))
    assert j.lower[:2] == (None, None) and j.upper[:2] == (None, None)
    assert (j.lower[2], j.upper[2]) == (0.0, pytest.approx(0.35))  # the torso, prismatic [m]
    lo = (0.0, -1.57079632679, -3.53429173529, -0.392699081699, -2.09439510239, -1.41371669412, -2.09439510239)
    hi = (2.74889357189, 1.0908307825, 1.57079632679, 2.35619449019, 2.09439510239, 1.41371669412, 2.09439510239)
    assert j.lower[3:] == pytest.approx(lo, abs=1e-9)
    assert j.upper[3:] == pytest.approx(hi, abs=1e-9)


def test_joints_follow_nu_order_not_the_models(tiago):
    """TIAGo's left wheel comes first in Pinocchio's velocity, but nu starts with the right wheel."""
    j = urdf_limits(tiago).joints
    m = tiago.model
    assert m.getJointId("wheel_left_joint") < m.getJointId("wheel_right_joint")
    for i, name in enumerate(j.joint_names):
        assert m.joints[m.getJointId(name)].idx_v == tiago.nu_v_indices[i]
        assert j.effort[i] == m.effortLimit[tiago.nu_v_indices[i]]


def test_pinocchio_no_limit_values_are_read_as_none(paper_robot):
    """0, negative, inf and 1.79e308 (what Pinocchio stores for a missing limit) all mean "no limit"."""
    m = pin.Model(paper_robot.model)
    i_right, i_left, i_arm1, i_arm2 = paper_robot.nu_v_indices
    effort, velocity = m.effortLimit.copy(), m.velocityLimit.copy()
    effort[i_right], effort[i_left] = 0.0, np.finfo(float).max
    velocity[i_arm1], velocity[i_arm2] = np.inf, -1.0
    m.effortLimit, m.velocityLimit = effort, velocity
    lower, upper = m.lowerPositionLimit.copy(), m.upperPositionLimit.copy()
    lower[m.joints[m.getJointId("arm_joint1")].idx_q] = -np.finfo(float).max
    upper[m.joints[m.getJointId("arm_joint2")].idx_q] = np.inf
    m.lowerPositionLimit, m.upperPositionLimit = lower, upper
    robot = MobileManipulator(
        name="copy",
        model=m,
        drive=paper_robot.drive,
        arm_joint_names=paper_robot.arm_joint_names,
        end_effector_frame=paper_robot.end_effector_frame,
        urdf_xml=paper_robot.urdf_xml,
    )
    right = robot.nu_joint_names[0]
    with pytest.warns(MissingLimitWarning, match=rf"gives {right} \(effort\) a limit of 0, read as no limit"):
        j = urdf_limits(robot).joints
    assert j.effort == (None, None, 100.0, 100.0)
    assert j.velocity == (50.0, 50.0, None, None)
    assert j.lower == (None, None, None, pytest.approx(-PI))
    assert j.upper == (None, None, pytest.approx(PI), None)
    with warnings.catch_warnings():  # a value given for the joint: nothing to say
        warnings.simplefilter("error")
        assert urdf_limits(robot, effort={right: 20.0}).joints.effort[0] == 20.0


# ------------------------------------------------------------------ overrides
def test_overrides_replace_or_remove_a_limit_by_name(tiago):
    lim = urdf_limits(
        tiago,
        effort={"wheel_left_joint": 8.0, "arm_5_joint": None},
        velocity={"torso_lift_joint": 0.05},
        lower={"torso_lift_joint": 0.1, "wheel_right_joint": -100.0},
        upper={"arm_1_joint": None},
        platform=PlatformLimits(linear_speed_m_s=1.0),
    )
    j = lim.joints
    assert j.effort[:2] == (6.0, 8.0)  # right unchanged, left replaced
    assert j.effort[j.joint_names.index("arm_5_joint")] is None
    assert j.velocity[2] == 0.05
    assert j.lower[2] == 0.1 and j.upper[2] == pytest.approx(0.35)
    assert j.lower[0] == -100.0 and j.upper[0] is None
    assert j.upper[3] is None and j.lower[3] == 0.0
    assert lim.platform.linear_speed_m_s == 1.0 and lim.platform.angular_speed_rad_s is None
    # the model itself is untouched
    assert urdf_limits(tiago).joints.effort[1] == 6.0


def test_override_of_an_unknown_joint_lists_the_valid_names(tiago):
    with pytest.raises(InputError, match=r"'head_1_joint'.*not joints of nu.*'torso_lift_joint'"):
        urdf_limits(tiago, effort={"head_1_joint": 1.0})
    with pytest.raises(InputError, match="upper"):
        urdf_limits(tiago, upper={"nope": 1.0})


@pytest.mark.parametrize(
    ("field", "value", "message"),
    [
        ("effort", 0.0, r"effort limit of joint 'arm_2_joint' must be > 0"),
        ("effort", -3.0, r"effort limit of joint 'arm_2_joint' must be > 0"),
        ("velocity", 0.0, r"velocity limit of joint 'arm_2_joint' must be > 0"),
        ("velocity", "10", r"velocity limit of joint 'arm_2_joint' must be a number, got '10'"),
        ("velocity", math.nan, r"velocity limit of joint 'arm_2_joint' must be finite"),
        ("effort", math.inf, r"effort limit of joint 'arm_2_joint' must be finite.*None"),
        ("lower", -math.inf, r"lower limit of joint 'arm_2_joint' must be finite"),
        ("upper", math.nan, r"upper limit of joint 'arm_2_joint' must be finite"),
        ("lower", 2.0, r"joint 'arm_2_joint': lower position limit 2.0 is above its upper limit 1.09"),
    ],
)
def test_invalid_overrides_are_refused_naming_joint_and_field(tiago, field, value, message):
    with pytest.raises(InputError, match=message):
        urdf_limits(tiago, **{field: {"arm_2_joint": value}})


# ------------------------------------------------------------------ validation of the dataclasses
@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"effort": (0.0, None)}, r"effort limit of joint 'a' must be > 0"),
        ({"effort": (1.0, -1.0)}, r"effort limit of joint 'b' must be > 0"),
        ({"velocity": (2.0, 0.0)}, r"velocity limit of joint 'b' must be > 0"),
        ({"velocity": (math.nan, 3.0)}, r"velocity limit of joint 'a' must be finite"),
        ({"effort": (math.inf, None)}, r"effort limit of joint 'a' must be finite"),
        ({"lower": (-math.inf, None)}, r"lower limit of joint 'a' must be finite"),
        ({"upper": (1.0, math.nan)}, r"upper limit of joint 'b' must be finite"),
        ({"lower": ("x", None)}, r"lower limit of joint 'a' must be a number"),
        ({"lower": (2.0, None)}, r"joint 'a': lower position limit 2.0 is above its upper limit 1.0"),
        ({"effort": (1.0,)}, r"effort has 1 entries but there are 2 joints \['a', 'b'\]"),
        ({"velocity": (1.0, 2.0, 3.0)}, r"velocity has 3 entries but there are 2 joints"),
        ({"lower": ()}, r"lower has 0 entries"),
        ({"upper": (1.0, None, None)}, r"upper has 3 entries"),
        ({"upper": 1.0}, r"upper must be a sequence"),
        ({"joint_names": ("a", "a")}, r"joint\(s\) \['a'\] more than once"),
        ({"joint_names": "ab"}, r"joint_names must be a sequence"),
    ],
)
def test_joint_limits_validation(changes, message):
    with pytest.raises(InputError, match=message):
        _limits(**changes)


def test_joint_limits_accept_lists_and_equal_bounds_and_are_frozen():
    j = _limits(joint_names=["a", "b"], lower=[0.5, None], upper=[0.5, None], effort=np.array([1, 2]))
    assert j.joint_names == ("a", "b")
    assert j.lower == (0.5, None) and j.effort == (1.0, 2.0)
    assert all(isinstance(x, float) for x in j.effort)
    with pytest.raises(AttributeError):
        j.effort = (1.0, 1.0)  # type: ignore[misc]


@pytest.mark.parametrize(
    "field", ["linear_speed_m_s", "angular_speed_rad_s", "linear_acceleration_m_s2", "angular_acceleration_rad_s2"]
)
@pytest.mark.parametrize("value", [0.0, -1.0, math.inf, math.nan])
def test_platform_limits_validation(field, value):
    with pytest.raises(InputError, match=f"platform limit {field} must be finite and > 0"):
        PlatformLimits(**{field: value})


def test_platform_limits_default_to_none_and_take_numbers():
    assert PlatformLimits() == PlatformLimits(None, None, None, None)
    p = PlatformLimits(linear_speed_m_s=1, angular_speed_rad_s=2.0, angular_acceleration_rad_s2=0.5)
    assert p.linear_speed_m_s == 1.0 and isinstance(p.linear_speed_m_s, float)
    with pytest.raises(InputError, match="must be a number"):
        PlatformLimits(linear_speed_m_s="fast")  # type: ignore[arg-type]


def test_robot_limits_check_their_parts():
    with pytest.raises(InputError, match="joints must be a JointLimits"):
        RobotLimits(joints={"effort": ()})  # type: ignore[arg-type]
    with pytest.raises(InputError, match="platform must be a PlatformLimits"):
        RobotLimits(joints=_limits(), platform=None)  # type: ignore[arg-type]
    assert RobotLimits(joints=_limits()).platform == PlatformLimits()


# ------------------------------------------------------------------ arrays and metadata
def test_arrays_put_infinities_where_there_is_no_limit(tiago):
    effort, velocity, lower, upper = urdf_limits(tiago, effort={"arm_3_joint": None}).joints.arrays()
    for a in (effort, velocity, lower, upper):
        assert a.dtype == float and a.shape == (tiago.n_nu,)
    np.testing.assert_array_equal(lower[:2], [-np.inf, -np.inf])
    np.testing.assert_array_equal(upper[:2], [np.inf, np.inf])
    assert effort[5] == np.inf and effort[0] == 6.0
    assert np.all(np.isfinite(velocity))
    assert lower[2] == 0.0 and upper[2] == pytest.approx(0.35)
    e, v, lo, hi = _limits().arrays()
    np.testing.assert_array_equal(e, [1.0, np.inf])
    np.testing.assert_array_equal(v, [2.0, 3.0])
    np.testing.assert_array_equal(lo, [-1.0, -np.inf])
    np.testing.assert_array_equal(hi, [1.0, np.inf])


def test_as_metadata_is_json_with_nulls(paper_robot):
    lim = urdf_limits(paper_robot, velocity={"arm_joint2": None}, platform=PlatformLimits(angular_speed_rad_s=1.5))
    meta = lim.as_metadata()
    assert set(meta) == {"joint_names", "effort", "velocity", "lower", "upper", "platform"}
    text = json.dumps(meta, allow_nan=False)
    back = json.loads(text)
    assert back == meta
    assert back["joint_names"] == ["wheel_right_joint", "wheel_left_joint", "arm_joint1", "arm_joint2"]
    assert back["effort"] == [200.0, 200.0, 100.0, 100.0]
    assert back["velocity"] == [50.0, 50.0, 10.0, None]
    assert back["lower"][:2] == [None, None] and back["upper"][:2] == [None, None]
    assert back["platform"] == {
        "linear_speed_m_s": None,
        "angular_speed_rad_s": 1.5,
        "linear_acceleration_m_s2": None,
        "angular_acceleration_rad_s2": None,
    }
    assert '"velocity": [50.0, 50.0, 10.0, null]' in text
