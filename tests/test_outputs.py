import numpy as np
import pinocchio as pin
import pytest

from mobman.core.constraints import RollingConstraints
from mobman.core.dynamics import ReducedDynamics
from mobman.core.model import ROOT_JOINT_NAME
from mobman.core.outputs import OutputMap, PointOutput, check_reference_point_regular, end_effector, reference_point
from mobman.description.parameters import PlatformParameters
from mobman.errors import InputError, MobmanError, SingularityError
from tests.conftest import random_coords

H = 1e-6  # central differences on the manifold: truncation ~1e-12, round-off ~1e-10


def _fd_along(model, f, q, v):
    return (f(pin.integrate(model, q, H * v)) - f(pin.integrate(model, q, -H * v))) / (2 * H)


@pytest.mark.parametrize("robot_name, dims", [("paper_robot", 2), ("panda_on_platform", 3), ("tiago", 3)])
def test_decoupling_matrix_matches_a_finite_difference_of_h_along_s(robot_name, dims, request, rng):
    robot = request.getfixturevalue(robot_name)
    cons = RollingConstraints(robot)
    om = OutputMap(robot, [end_effector(robot, dims=dims), reference_point(0.8, -0.3)], cons.S)
    for _ in range(10):
        q = robot.configuration(random_coords(robot, rng))
        nu = rng.normal(size=robot.n_nu)
        state = om.evaluate(q, cons.S @ nu)
        fd = _fd_along(robot.model, om.positions, q, cons.S @ nu)
        np.testing.assert_allclose(state.phi @ nu, fd, atol=1e-8)
        np.testing.assert_allclose(state.y_dot, fd, atol=1e-8)


@pytest.mark.parametrize("robot_name, dims", [("paper_robot", 2), ("panda_on_platform", 3)])
def test_phidot_nu_matches_a_finite_difference_of_phi_along_the_motion(robot_name, dims, request, rng):
    robot = request.getfixturevalue(robot_name)
    cons = RollingConstraints(robot)
    om = OutputMap(robot, [end_effector(robot, dims=dims), reference_point(0.8, -0.3)], cons.S)
    for _ in range(10):
        q = robot.configuration(random_coords(robot, rng))
        nu = rng.normal(size=robot.n_nu)
        v = cons.S @ nu
        fd = _fd_along(robot.model, lambda qq, v=v, nu=nu: om.evaluate(qq, v).phi @ nu, q, v)
        np.testing.assert_allclose(om.evaluate(q, v).phi_dot_nu, fd, atol=1e-7)


def test_reference_point_decoupling_matrix_is_seed_eq_21(paper_robot, rng):
    p = PlatformParameters()
    dyn = ReducedDynamics(paper_robot, "paper")
    xr, yr = 0.8, -0.5  # Pc frame
    om = OutputMap(dyn.robot, [reference_point(p.d + xr, yr)], dyn.S)
    for _ in range(10):
        z = random_coords(dyn.robot, rng)
        phi = z[2]
        c, s, k = np.cos(phi), np.sin(phi), p.c
        expected = k * np.array(
            [
                [(p.b - yr) * c - (p.d + xr) * s, (p.b + yr) * c + (p.d + xr) * s],
                [(p.b - yr) * s + (p.d + xr) * c, (p.b + yr) * s - (p.d + xr) * c],
            ]
        )
        got = om.evaluate(dyn.robot.configuration(z), np.zeros(5)).phi
        np.testing.assert_allclose(got, expected, atol=1e-14)
        assert np.linalg.det(got) == pytest.approx(-(p.r**2) * (p.d + xr) / (2 * p.b), abs=1e-14)


def test_reference_point_on_the_axle_line_is_refused(paper_robot):
    with pytest.raises(SingularityError, match="axle line") as info:
        check_reference_point_regular(paper_robot, reference_point(0.0, -0.5))
    assert info.value.value == 0.0
    check_reference_point_regular(paper_robot, reference_point(0.01, -0.5))  # 1 cm ahead is fine


def test_bad_outputs_are_refused(paper_robot):
    cons = RollingConstraints(paper_robot)
    with pytest.raises(InputError):
        PointOutput("p", "root_joint", dims=4)
    with pytest.raises(InputError, match="finite"):
        reference_point(float("nan"), 0.0)
    with pytest.raises(InputError, match="unique"):
        OutputMap(paper_robot, [reference_point(1, 0), reference_point(2, 0)], cons.S)
    with pytest.raises(MobmanError, match="frame 'nowhere'"):
        OutputMap(paper_robot, [PointOutput("p", "nowhere")], cons.S)


@pytest.mark.parametrize("robot_name", ["paper_robot", "tiago"])
def test_platform_points_in_closed_form_equal_pinocchio(robot_name, request, rng):
    """Points on the platform (Pr, planar and with a height) are evaluated in closed form; they match
    Pinocchio's frame Jacobians and classical accelerations, also stacked with the end effector."""
    robot = request.getfixturevalue(robot_name)
    s = RollingConstraints(robot).S
    outputs = [
        end_effector(robot, dims=3),
        reference_point(0.7, -0.2),
        PointOutput("high", ROOT_JOINT_NAME, (0.1, 0.3, 0.4), dims=3),
    ]
    closed = OutputMap(robot, outputs, s)
    general = OutputMap(robot, outputs, s, analytic_platform_points=False)
    for _ in range(20):
        q = robot.configuration_unchecked(random_coords(robot, rng))
        v = s @ rng.normal(size=robot.n_nu)
        a, b = closed.evaluate(q, v), general.evaluate(q, v)
        for name in ("y", "y_dot", "jacobian", "phi", "phi_dot_nu"):
            np.testing.assert_allclose(getattr(a, name), getattr(b, name), rtol=0, atol=1e-12, err_msg=name)
