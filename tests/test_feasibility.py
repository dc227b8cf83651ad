"""Before a run: the path's height against the arm's reach, its speed against the wheels' (mobman.sim.feasibility)."""

import warnings

import numpy as np
import pinocchio as pin
import pytest

import mobman
from mobman.description.limits import urdf_limits
from mobman.paths import CirclePath, OnlinePath
from mobman.sim.feasibility import height_range, path_infeasibilities, top_speed_m_s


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
    assert f"faster than the platform drives with its wheels at their velocity limit, {top:.3g} m/s" in fast[0].text
    assert path_infeasibilities(tiago, OnlinePath(start, speed_m_s=5.0), 10.0) == []  # not known in advance


def test_building_the_run_warns_with_the_figure_that_fails(tiago):
    from mobman.sim.simulation import build
    from mobman.studies.scenarios import named_spec, whole_body_setup

    setup = whole_body_setup(tiago)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        build(named_spec(setup, "circle", "full", duration_s=1.0, speed_m_s=2.0))
    texts = [str(w.message) for w in caught if issubclass(w.category, mobman.InfeasibleTaskWarning)]
    assert len(texts) == 1 and texts[0].startswith("TIAGo: the path moves at 2 m/s"), texts
