import numpy as np
import pytest

from mobman.core.dynamics import ReducedDynamics
from mobman.errors import InputError
from mobman.sim.faults import Faults, controller_robot, plant_robot, torque_limits, with_payload


def test_nominal_faults_change_nothing(paper_robot):
    f = Faults()
    assert plant_robot(paper_robot, f) is paper_robot and controller_robot(paper_robot, f) is paper_robot
    assert f.describe() == "nominal"


def test_payload_adds_its_mass_at_the_end_effector(paper_robot):
    heavy = with_payload(paper_robot, 5.0)
    total = sum(heavy.model.inertias[j].mass for j in range(1, heavy.model.njoints))
    base = sum(paper_robot.model.inertias[j].mass for j in range(1, paper_robot.model.njoints))
    assert total - base == pytest.approx(5.0)
    # the added mass sits at the end effector: the arm's inertia about its first joint grows by m * reach^2
    q = paper_robot.configuration(paper_robot.neutral_coordinates(arm=(0.0, 0.0)))  # arm stretched, reach 1 m
    h_light = ReducedDynamics(paper_robot).terms(q, np.zeros(4)).H
    h_heavy = ReducedDynamics(heavy).terms(q, np.zeros(4)).H
    assert h_heavy[2, 2] - h_light[2, 2] == pytest.approx(5.0 * 1.0**2, rel=1e-9)


def test_wrong_radius_only_changes_the_controllers_kinematics(paper_robot):
    ctrl = controller_robot(paper_robot, Faults(wheel_radius_error=0.05))
    assert ctrl.drive.wheel_radius_m == pytest.approx(0.1575)
    from mobman.core.constraints import RollingConstraints

    g_true = RollingConstraints(paper_robot).base_from_wheels
    g_ctrl = RollingConstraints(ctrl).base_from_wheels
    np.testing.assert_allclose(g_ctrl, 1.05 * g_true)


def test_torque_limits_are_the_urdf_effort_limits(tiago):
    np.testing.assert_allclose(torque_limits(tiago)[:2], [6.0, 6.0])


@pytest.mark.parametrize(
    "kwargs", [{"coordinate_noise": -1.0}, {"payload_kg": float("nan")}, {"wheel_radius_error": 0.9}, {"seed": 1.5}]
)
def test_bad_fault_values_are_refused(kwargs):
    with pytest.raises(InputError):
        Faults(**kwargs)
