import numpy as np
import pytest

import mobman.description.robots as robots
from mobman.core.constraints import RollingConstraints
from mobman.core.outputs import OutputMap, reference_point
from mobman.core.preferred import (
    MIN_PR_REGULARITY,
    manipulability,
    preferred_configuration,
    reference_point_regularity,
    reference_point_sigma_min,
)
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


@pytest.fixture(scope="module")
def tiago_dual_right():
    """The dual-arm TIAGo of example-robot-data with its torso and right arm, loaded as :func:`robots.tiago` loads
    the single-arm one: its unconstrained preferred posture puts Pr 6 cm ahead of the wheel axle."""
    from mobman.description.loader import load_urdf
    from mobman.description.robots import example_robot_data_dir

    root = example_robot_data_dir()
    return load_urdf(
        root / "tiago_description/robots/tiago_dual.urdf",
        wheel_joints=("wheel_right_joint", "wheel_left_joint"),
        arm_joints=("torso_lift_joint",) + tuple(f"arm_right_{i}_joint" for i in range(1, 8)),
        end_effector_frame="arm_right_tool_link",
        package_dirs=(str(root.parent.parent),),
        name="TIAGo dual, right arm",
    )


def _pr_block_sigma_min(robot, pr, heading):
    """sigma_min of Pr's rows of Phi over the wheel rates, from Pinocchio's frame Jacobian (not the closed form)."""
    S = RollingConstraints(robot).S
    om = OutputMap(robot, [reference_point(*pr)], S, analytic_platform_points=False)
    q = robot.configuration(robot.neutral_coordinates(x=0.3, y=-0.2, heading=heading))
    phi = om.evaluate(q, np.zeros(robot.nv)).phi
    np.testing.assert_array_equal(phi[:, 2:], 0.0)  # Pr's rows are zero on the arm columns
    return np.linalg.svd(phi[:, :2], compute_uv=False).min()


def test_regularity_is_the_smallest_singular_value_of_pr_block_over_r_over_root_two(paper_robot, tiago, rng):
    for robot in (paper_robot, tiago):
        b = robot.drive.half_track_m
        for _ in range(10):
            pr = rng.uniform(-2.0, 2.0, 2)
            sigma = _pr_block_sigma_min(robot, pr, rng.uniform(-3, 3))
            assert reference_point_sigma_min(robot, pr) == pytest.approx(sigma, rel=1e-10)
            kappa = reference_point_regularity(robot, pr)
            assert kappa == pytest.approx(sigma * np.sqrt(2.0) / robot.drive.wheel_radius_m, rel=1e-10)
            assert 0.0 <= kappa <= 1.0
        assert reference_point_regularity(robot, (0.0, 0.7)) == 0.0  # on the axle line
        assert reference_point_regularity(robot, (b, 0.0)) == pytest.approx(1.0, abs=1e-15)
        d, e = 1e-4, -0.5  # near the axle: kappa ~ |d| / sqrt(b^2 + d^2 + e^2)
        assert reference_point_regularity(robot, (d, e)) == pytest.approx(d / np.hypot(b, e), rel=1e-6)


def test_the_search_keeps_pr_regular_where_the_unconstrained_optimum_is_not(tiago_dual_right):
    robot = tiago_dual_right
    free = preferred_configuration(robot, min_pr_regularity=0.0)
    assert free.reference_point_m[0] == pytest.approx(0.0587, abs=1e-3)  # 6 cm ahead of the axle
    assert free.regularity < 0.1
    assert reference_point_sigma_min(robot, free.reference_point_m) < 0.01  # every sample of a run near-singular
    for bound in (0.15, MIN_PR_REGULARITY):
        pref = preferred_configuration(robot, min_pr_regularity=bound)
        assert pref.regularity == reference_point_regularity(robot, pref.reference_point_m)
        assert pref.regularity >= bound - 1e-6
        assert reference_point_sigma_min(robot, pref.reference_point_m) > 0.01
        assert pref.end_effector_m[2] == pytest.approx(free.end_effector_m[2], abs=1e-6)  # the same height
        assert pref.manipulability >= 0.99 * free.manipulability
        for name, f in _range_fractions(robot, pref.arm_q).items():
            assert f >= 0.05 - 1e-12, (name, f)
    assert preferred_configuration(robot).regularity >= MIN_PR_REGULARITY - 1e-6  # the default bound applies


@pytest.mark.parametrize("name", ["paper", "tiago", "panda-on-platform", "ur5-on-platform"])
def test_the_default_bound_leaves_the_shipped_robots_preferred_postures_alone(name, request):
    fixtures = {"paper": "paper_robot", "tiago": "tiago", "panda-on-platform": "panda_on_platform"}
    if name in fixtures:
        robot = request.getfixturevalue(fixtures[name])
    else:
        from mobman.description.robots import robot_by_name

        robot = robot_by_name(name)
    pref = preferred_configuration(robot)
    free = preferred_configuration(robot, min_pr_regularity=0.0)
    for field in ("arm_q", "end_effector_m", "reference_point_m"):
        np.testing.assert_array_equal(getattr(pref, field), getattr(free, field), err_msg=field)
    assert pref.manipulability == free.manipulability
    assert pref.regularity >= 0.8 > MIN_PR_REGULARITY


def test_a_planar_arm_whose_analytic_optimum_misses_the_bound_is_refused(paper_robot):
    kappa = preferred_configuration(paper_robot).regularity
    assert kappa == pytest.approx(0.8707, abs=1e-4)
    with pytest.raises(InputError, match=r"kappa = 0.8707 < min_pr_regularity = 0.9"):
        preferred_configuration(paper_robot, min_pr_regularity=0.9)


@pytest.mark.parametrize("bound", [-0.01, 1.0, 1.5, float("nan")])
def test_min_pr_regularity_is_validated(paper_robot, tiago, bound):
    for robot in (paper_robot, tiago):
        with pytest.raises(InputError, match="min_pr_regularity"):
            preferred_configuration(robot, min_pr_regularity=bound)


def test_a_degenerate_arm_is_refused_naming_its_joints():
    """An arm whose two joints turn about axes through the end effector (zero-length links): w = 0 everywhere,
    which used to print "manipulability ... nan %" and exit 0."""
    import re

    from mobman.description.loader import load_urdf
    from mobman.description.urdf_generator import paper_robot_urdf
    from mobman.errors import ModelError

    xml = paper_robot_urdf()
    for name in ("arm_joint2", "end_effector_joint"):
        start = xml.index(f'<joint name="{name}"')
        end = xml.index("</joint>", start)
        block = xml[start:end].replace('xyz="0.5 0 0"', 'xyz="0 0 0"')
        block = re.sub(r'<axis xyz="[^"]*"', '<axis xyz="1 0 0"', block)
        xml = xml[:start] + block + xml[end:]
    with pytest.raises(ModelError, match=r"manipulability 0 at its best configuration: its joints \['arm_joint1', "
                                         r"'arm_joint2'\] do not move the end effector"):  # fmt: skip
        preferred_configuration(load_urdf(xml))


def test_the_wrist_regularity_vanishes_where_two_wrist_axes_line_up_and_the_position_does_not():
    """UR5 with wrist_2 at 0: wrist_1 and wrist_3 are parallel, so the arm cannot turn the hand about every axis
    (the whole rotation's and a tool axis's rows lose rank) while the position's manipulability stays large."""
    from mobman.core.orientation import OrientationTask
    from mobman.core.preferred import manipulability, wrist_regularity

    robot = robots.ur5_on_platform()
    data = robot.create_data()
    arm = preferred_configuration(robot).arm_q.copy()
    q_regular = robot.configuration(robot.neutral_coordinates(arm=arm))
    arm[robot.arm_joint_names.index("wrist_2_joint")] = 0.0
    q_aligned = robot.configuration(robot.neutral_coordinates(arm=arm))
    for task in (OrientationTask("full"), OrientationTask("axis", (0.0, 0.0, 1.0))):
        assert wrist_regularity(robot, data, q_regular, task) > 0.1
        assert wrist_regularity(robot, data, q_aligned, task) < 1e-12
    assert manipulability(robot, data, q_aligned) > 0.1


def test_an_orientation_task_keeps_the_preferred_posture_away_from_wrist_singularities():
    """The shipped Panda's optimum meets the default bound and is kept as it is; a bound above it (0.2) moves the
    posture to one that meets it, at some manipulability."""
    from mobman.core.orientation import OrientationTask
    from mobman.core.preferred import MIN_WRIST_REGULARITY, wrist_regularity

    robot = robots.panda_on_platform()
    plain = preferred_configuration(robot)
    task = OrientationTask("full")
    kept = preferred_configuration(robot, orientation=task)
    np.testing.assert_array_equal(kept.arm_q, plain.arm_q)
    assert kept.wrist >= MIN_WRIST_REGULARITY
    moved = preferred_configuration(robot, orientation=task, min_wrist_regularity=0.2)
    data = robot.create_data()
    q = robot.configuration(robot.neutral_coordinates(arm=moved.arm_q))
    assert moved.wrist == pytest.approx(wrist_regularity(robot, data, q, task), abs=1e-12)
    assert moved.wrist >= 0.2 - 1e-6 > kept.wrist
    assert moved.manipulability < plain.manipulability
    assert moved.end_effector_m[2] == pytest.approx(plain.end_effector_m[2], abs=1e-6)  # the same height
    with pytest.raises(InputError, match="no arm posture .* wrist regularity >= 5"):
        preferred_configuration(robot, orientation=task, min_wrist_regularity=5.0)
