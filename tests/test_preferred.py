import numpy as np
import pytest

from mobman.core.preferred import manipulability, preferred_configuration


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
