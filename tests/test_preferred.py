import numpy as np
import pytest

from mobman.core.preferred import manipulability, preferred_configuration
from mobman.errors import InputError


def test_two_link_arm_is_solved_analytically(paper_robot):
    pref = preferred_configuration(paper_robot)
    assert pref.method == "analytic"
    np.testing.assert_allclose(pref.arm_q, [0.0, -np.pi / 2])
    assert pref.manipulability == pytest.approx(0.25)
    np.testing.assert_allclose(pref.reference_point_m, [1.1, -0.5], atol=1e-12)


def test_pinocchio_manipulability_equals_the_two_link_closed_form(paper_robot, rng):
    data = paper_robot.create_data()
    for _ in range(10):
        theta = rng.uniform(-3, 3, 2)
        q = paper_robot.configuration(paper_robot.neutral_coordinates(heading=rng.uniform(-3, 3), arm=theta))
        assert manipulability(paper_robot, data, q, dims=2) == pytest.approx(0.25 * abs(np.sin(theta[1])), abs=1e-12)


def test_numeric_preferred_configuration_is_a_constrained_local_maximum(panda_on_platform, rng):
    robot = panda_on_platform
    pref = preferred_configuration(robot)
    assert pref.method == "numeric"
    data = robot.create_data()
    q = robot.configuration(robot.neutral_coordinates(arm=pref.arm_q))
    assert manipulability(robot, data, q) == pytest.approx(pref.manipulability, rel=1e-12)
    start = robot.configuration(robot.neutral_coordinates(arm=np.zeros(robot.n_arm)))
    assert pref.manipulability > manipulability(robot, data, start)
    # small random moves that keep the height (to first order) do not increase w by more than second order
    jac_h = np.zeros(robot.n_arm)
    eps = 1e-6
    import pinocchio as pin

    def height(x):
        pin.framesForwardKinematics(robot.model, data, robot.configuration(robot.neutral_coordinates(arm=x)))
        return data.oMf[robot.end_effector_frame_id].translation[2]

    for i in range(robot.n_arm):
        e = np.zeros(robot.n_arm)
        e[i] = eps
        jac_h[i] = (height(pref.arm_q + e) - height(pref.arm_q - e)) / (2 * eps)
    for _ in range(20):
        step = rng.normal(size=robot.n_arm)
        step -= jac_h * (step @ jac_h) / (jac_h @ jac_h)
        step *= 1e-3 / np.linalg.norm(step)
        x = pref.arm_q + step
        w = manipulability(robot, data, robot.configuration(robot.neutral_coordinates(arm=x)))
        assert w <= pref.manipulability + 1e-6


def _range_fractions(robot, arm_q):
    """For each bounded arm joint, its distance to the nearer position limit as a fraction of its range."""
    m = robot.model
    out = {}
    for name, x in zip(robot.arm_joint_names, arm_q):
        j = m.joints[m.getJointId(name)]
        if j.nq != 1:
            continue
        lo, hi = m.lowerPositionLimit[j.idx_q], m.upperPositionLimit[j.idx_q]
        out[name] = min(x - lo, hi - x) / (hi - lo)
    return out


def test_tiago_preferred_posture_keeps_five_percent_of_each_range_free(tiago):
    pref = preferred_configuration(tiago)
    assert pref.method == "numeric"
    fractions = _range_fractions(tiago, pref.arm_q)
    assert set(fractions) == set(tiago.arm_joint_names)  # the torso and all seven arm joints are bounded
    for name, f in fractions.items():
        assert f >= 0.05 - 1e-12, (name, f)
    # the torso would sit on its upper limit (0.35 m) without the margin; with it, 5 % below
    raw = preferred_configuration(tiago, limit_margin=0.0)
    assert raw.arm_q[0] == pytest.approx(0.35, abs=1e-9)
    assert pref.arm_q[0] == pytest.approx(0.35 - 0.05 * 0.35, abs=1e-9)
    # the same end-effector height, a little less manipulability
    assert pref.end_effector_m[2] == pytest.approx(raw.end_effector_m[2], abs=1e-6)
    assert 0.99 * raw.manipulability < pref.manipulability < raw.manipulability


def test_a_larger_margin_keeps_more_of_the_range_free(tiago):
    pref = preferred_configuration(tiago, limit_margin=0.2)
    for name, f in _range_fractions(tiago, pref.arm_q).items():
        assert f >= 0.2 - 1e-12, (name, f)


def test_a_start_outside_the_shrunk_bounds_is_moved_inside(tiago):
    start = np.array([0.35, 0.0, -1.57079632679, 0.0, 0.0, 0.0, 0.0, 0.0])  # torso and arm_1 on their limits
    pref = preferred_configuration(tiago, start_arm_q=start, end_effector_height_m=0.8)
    for name, f in _range_fractions(tiago, pref.arm_q).items():
        assert f >= 0.05 - 1e-12, (name, f)


@pytest.mark.parametrize("margin", [-0.01, 0.5, 0.7, float("nan"), float("inf")])
def test_limit_margin_is_validated(paper_robot, tiago, margin):
    for robot in (paper_robot, tiago):
        with pytest.raises(InputError, match="limit_margin"):
            preferred_configuration(robot, limit_margin=margin)
