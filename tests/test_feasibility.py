"""Before a run: the path's height against the arm's reach, its speed against the wheels' (mobman.sim.feasibility)."""

import warnings

import numpy as np
import pinocchio as pin
import pytest

import mobman
from mobman.description.limits import urdf_limits
from mobman.paths import CirclePath, OnlinePath
from mobman.sim.feasibility import arm_reach_m, height_range, path_infeasibilities, platform_lag_m, top_speed_m_s


def _heights(robot, arm_q):
    model, data = robot.model, robot.model.createData()
    out = []
    for row in arm_q:
        coords = np.zeros(robot.nv)
        coords[robot.arm_v_indices] = row
        pin.framesForwardKinematics(model, data, robot.configuration(coords))
        out.append(data.oMf[robot.end_effector_frame_id].translation[2])
    return np.array(out)


def test_no_configuration_within_the_limits_reaches_beyond_the_estimated_heights(tiago):
    """The range is refined from inside: 3,000 other configurations within TIAGo's position limits (another seed)
    all lie within it, and it spans what the torso (0.35 m of travel) and the arm give: 0.04 to 1.70 m."""
    low, high = height_range(tiago)
    joints = urdf_limits(tiago).joints
    lower, upper = np.array(joints.lower[2:], float), np.array(joints.upper[2:], float)
    rng = np.random.default_rng(7)
    z = _heights(tiago, lower + (upper - lower) * rng.random((3000, len(lower))))
    assert low <= z.min() and z.max() <= high, (low, z.min(), z.max(), high)
    assert high - z.max() < 0.1 and 1.69 < high < 1.71 and 0.0 < low < 0.1


def test_a_circle_above_the_reach_and_one_too_fast_are_named_before_the_run(tiago):
    start = (0.6, 0.0, 0.59)
    assert path_infeasibilities(tiago, CirclePath(start, 1.0, 0.3), 10.0) == []
    high = path_infeasibilities(tiago, CirclePath((0.6, 0.0, 2.59), 1.0, 0.3), 10.0)
    assert [f.what for f in high] == ["height"] and high[0].path_value == pytest.approx(2.59)
    assert "above the highest end-effector height the arm reaches within its position limits, 1.70" in high[0].text
    top = top_speed_m_s(tiago)  # r * the wheels' velocity limit
    assert top == pytest.approx(tiago.drive.wheel_radius_m * urdf_limits(tiago).joints.velocity[0])
    fast = path_infeasibilities(tiago, CirclePath(start, 1.0, 2.0), 10.0)
    assert [f.what for f in fast] == ["speed"] and fast[0].path_value == pytest.approx(2.0)
    assert fast[0].text.startswith("the path outruns the platform: it moves at up to 2 m/s, and the platform, at most")
    assert path_infeasibilities(tiago, CirclePath(start, 1.0, 1.0), 10.0) == []  # at its top speed it keeps up
    assert path_infeasibilities(tiago, OnlinePath(start, speed_m_s=5.0), 10.0) == []  # not known in advance


def test_building_the_run_warns_with_the_figure_that_fails(tiago):
    from mobman.sim.simulation import build
    from mobman.studies.scenarios import named_spec, whole_body_setup

    setup = whole_body_setup(tiago)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        build(named_spec(setup, "circle", "full", duration_s=3.0, speed_m_s=2.0))  # 1 s: the arm takes up the lag
    texts = [str(w.message) for w in caught if issubclass(w.category, mobman.InfeasibleTaskWarning)]
    assert len(texts) == 1 and texts[0].startswith("TIAGo: the path outruns the platform: it moves at up to 2"), texts


def test_the_platform_lag_is_the_closed_form_of_a_start_from_rest():
    """A point at V = 2 m/s from t = 0, a platform from rest at a = 2 m/s^2 up to 1 m/s: it reaches 1 m/s at 0.5 s
    (lag 2 * 0.5 - 0.25 = 0.75 m), then loses 1 m/s: lag(t) = 0.75 + (t - 0.5). Sampled at 1 kHz (1 ms steps)."""
    t = np.linspace(0.0, 3.0, 3001)
    lag = platform_lag_m(t, np.full(len(t), 2.0), 1.0, 2.0)
    late = t >= 0.5
    np.testing.assert_allclose(lag[late], 0.75 + (t[late] - 0.5), atol=3e-3)  # the 1 ms steps' first-order error
    caught = platform_lag_m(t, np.where(t < 1.0, 1.5, 0.2), 1.0, 2.0)  # it catches up once the point slows
    assert caught[-1] == 0.0 and caught.max() > 0.4


def test_the_arm_reach_bounds_every_configuration_within_the_limits(tiago):
    reach = arm_reach_m(tiago)
    joints = urdf_limits(tiago).joints
    lower, upper = np.array(joints.lower[2:], float), np.array(joints.upper[2:], float)
    rng = np.random.default_rng(3)
    model, data = tiago.model, tiago.model.createData()
    first = list(model.names).index(tiago.arm_joint_names[0])
    for row in lower + (upper - lower) * rng.random((500, len(lower))):
        coords = np.zeros(tiago.nv)
        coords[tiago.arm_v_indices] = row
        pin.framesForwardKinematics(model, data, tiago.configuration(coords))
        ee = data.oMf[tiago.end_effector_frame_id].translation
        assert np.linalg.norm(ee - data.oMi[first].translation) <= reach


def test_a_hand_that_starts_far_from_its_target_orientation_is_warned_before_the_run():
    """TIAGo's hand +x axis points 160.6 deg from up at the start: held level as the tool axis, the run is warned
    (the axis error vanishes also pointing the wrong way); the default axis (-x, 19.4 deg) and the whole start
    orientation made level are not."""
    import warnings

    from mobman.errors import InfeasibleTaskWarning
    from mobman.sim.feasibility import orientation_infeasibility
    from mobman.studies.scenarios import named_spec

    spec = named_spec("tiago", "circle", "full", duration_s=0.1, orientation="level", tool_axis=(1.0, 0.0, 0.0))
    found = orientation_infeasibility(spec.robot, spec.start_coords(), spec.path, spec.law.orientation)
    assert found is not None and found.what == "orientation"
    assert found.path_value == pytest.approx(160.6, abs=0.1) and found.robot_value == 90.0
    assert "the tool axis starts 160.6 deg from its target orientation" in found.text
    for orientation in ("level", "fixed"):
        spec = named_spec("tiago", "circle", "full", duration_s=0.1, orientation=orientation)
        assert orientation_infeasibility(spec.robot, spec.start_coords(), spec.path, spec.law.orientation) is None
    with pytest.warns(InfeasibleTaskWarning, match="starts 160.6 deg from its target"):
        mobman.run_named("tiago", "circle", "full", duration_s=0.05, orientation="level", tool_axis=(1.0, 0.0, 0.0))
    with warnings.catch_warnings():
        warnings.simplefilter("error", InfeasibleTaskWarning)
        mobman.run_named("tiago", "circle", "full", duration_s=0.05, orientation="level")
