"""Start states a run is refused for (mobman.sim.start_state): a joint outside its position limits, an obstacle
within the clearance margin or through the arm, named in one line before the run."""

from __future__ import annotations

import pytest

from mobman.control.clearance import ClearanceOptions
from mobman.description.limits import urdf_limits
from mobman.description.obstacles import CylinderObstacle, World
from mobman.errors import InputError
from mobman.studies.scenarios import build_named, whole_body_setup

SHORT = {"duration_s": 0.05}


@pytest.fixture(scope="module")
def tiago_start():
    setup = whole_body_setup("tiago")
    return setup, dict(zip(setup.robot.arm_joint_names, setup.preferred.arm_q.tolist()))


def test_a_footprint_within_the_margin_at_the_start_is_refused(tiago_start):
    """TIAGo's round footprint (radius 0.27 m about the axle) and a cylinder 0.024 m from it: the margin is 0.05 m."""
    world = World((CylinderObstacle((0.0, 0.33), 0.05, 0.4),))
    with pytest.raises(InputError, match=r"at the start the footprint is 0\.02\d m from obstacle 0 \(a cylinder at "
                                         r"\(0\.0, 0\.33\) m\), and the law keeps 0\.05 m clear"):  # fmt: skip
        build_named("tiago", "circle", "full", world=world, limits="urdf", **SHORT)
    smaller = ClearanceOptions(margin_m=0.01)
    build_named("tiago", "circle", "full", world=world, limits="urdf", clearance=smaller, **SHORT)


def test_an_obstacle_through_the_arm_at_the_start_is_refused_unless_avoidance_is_off(tiago_start):
    world = World((CylinderObstacle((0.7, 0.0), 0.3, 2.0),))
    with pytest.raises(InputError, match=r"at the start the \S+ is inside obstacle 0"):
        build_named("tiago", "circle", "full", world=world, limits="urdf", **SHORT)
    build_named("tiago", "circle", "full", world=world, limits="urdf", avoidance=False, **SHORT)  # measured only


def test_a_joint_outside_its_position_limits_at_the_start_is_refused(tiago_start):
    setup, arm = tiago_start
    start = arm["arm_4_joint"]
    limits = urdf_limits(setup.robot, upper={"arm_4_joint": start - 0.1})
    with pytest.raises(InputError, match=rf"at the start arm_4_joint is at {start:.6g}, outside its position limits"):
        build_named("tiago", "circle", "full", limits=limits, **SHORT)
    build_named("tiago", "circle", "full", limits=urdf_limits(setup.robot, upper={"arm_4_joint": start}), **SHORT)
