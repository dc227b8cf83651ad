"""The public robot interface: states and commands by joint name, and a user's own plant in mobman's run loop."""

from __future__ import annotations

import dataclasses
import importlib.util
from pathlib import Path

import numpy as np
import pytest

from mobman.errors import InputError, SimulationError
from mobman.robot import JointLayout, RateCommand, RobotState, check_robot
from mobman.sim.actuation import ActuationOptions
from mobman.sim.metrics import tracking_loss
from mobman.sim.simulation import simulate
from mobman.sim.spec import PlantSpec
from mobman.studies.scenarios import named_spec

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "own_robot.py"


def _example():
    """examples/own_robot.py (docs/robot_interface.md shows it), loaded as a module."""
    spec = importlib.util.spec_from_file_location("own_robot", EXAMPLE)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def tiago_spec():
    return named_spec("tiago", "circle", duration_s=3.0, control_rate_hz=100.0, speed_m_s=0.3, limits="urdf",
                      actuation=ActuationOptions(mode="velocity"))  # fmt: skip


def test_the_layout_maps_names_to_coordinates_and_back_in_any_order(tiago_spec, rng):
    layout = JointLayout(tiago_spec.robot)
    coords, nu = rng.normal(size=tiago_spec.robot.nv), rng.normal(size=tiago_spec.robot.n_nu)
    state = layout.state(coords, nu, 1.5)
    order = rng.permutation(len(state.joint_names))
    shuffled = RobotState(1.5, tuple(np.array(state.joint_names)[order]), state.positions[order],
                          state.velocities[order], state.base_pose)  # fmt: skip
    back_coords, back_nu = layout.coordinates(shuffled)
    np.testing.assert_array_equal(back_coords, coords)
    np.testing.assert_array_equal(back_nu, nu)
    command = layout.rate_command(nu, 1.5)
    assert command.joint_names == tiago_spec.robot.arm_joint_names
    np.testing.assert_allclose(layout.command_rates(command), nu, rtol=0, atol=1e-12)


def test_the_twist_is_the_wheels_rolling(tiago_spec):
    """(v, omega) = (r (w_r + w_l) / 2, r (w_r - w_l) / (2 b)) for TIAGo's wheels (both forward positive)."""
    robot = tiago_spec.robot
    r, b = robot.drive.wheel_radius_m, robot.drive.half_track_m
    nu = np.zeros(robot.n_nu)
    nu[:2] = 3.0, 1.0
    command = JointLayout(robot).rate_command(nu, 0.0)
    assert command.linear_m_s == pytest.approx(r * 2.0, abs=1e-12)
    assert command.angular_rad_s == pytest.approx(r * 2.0 / (2 * b), abs=1e-12)


def test_bad_states_and_commands_are_refused_naming_the_field(tiago_spec):
    layout = JointLayout(tiago_spec.robot)
    good = layout.state(np.zeros(tiago_spec.robot.nv), np.zeros(tiago_spec.robot.n_nu), 0.0)
    with pytest.raises(InputError, match="positions"):
        RobotState(0.0, good.joint_names, good.positions[:-1], good.velocities, good.base_pose)
    with pytest.raises(InputError, match="velocities"):
        RobotState(0.0, good.joint_names, good.positions, np.full(len(good.joint_names), np.nan), good.base_pose)
    with pytest.raises(InputError, match="twice"):
        RobotState(0.0, ("a", "a"), [0, 0], [0, 0], [0, 0, 0])
    missing = RobotState(0.0, good.joint_names[1:], good.positions[1:], good.velocities[1:], good.base_pose)
    with pytest.raises(InputError, match="has no torso_lift_joint"):
        layout.coordinates(missing)
    with pytest.raises(InputError, match="head_1_joint, not among"):
        layout.command_rates(RateCommand(0.0, 0.0, 0.0, ("head_1_joint",), [0.1]))
    with pytest.raises(InputError, match="needs interface, read, write, advance"):
        check_robot(object())


def test_a_users_own_plant_runs_in_mobmans_loop(tiago_spec):
    """A plant mobman did not write, behind the interface: the law tracks the path, the log and metrics are a run's.

    The plant follows its commands exactly, so the end effector's error is the velocity law's own: its first-order
    error dynamics (gain 10 1/s here) converge within the first second; the rest is the law's lag on a circle at
    0.3 m/s, below 1 mm.
    """
    layout = JointLayout(tiago_spec.robot)
    start = tiago_spec.start_coords()
    robot = _example().KinematicRobot(layout.joint_names, start[3:], tiago_spec.robot.drive.wheel_radius_m,
                                      tiago_spec.robot.drive.half_track_m, layout.wheel_joints)  # fmt: skip
    writes = []
    write = robot.write
    robot.write = lambda command: (writes.append(command), write(command))
    spec = tiago_spec.replace(plant=PlantSpec("robot", robot=robot))
    result = simulate(spec)
    assert len(writes) == spec.options.n_steps  # one command per control period
    late = result["t"] >= 1.0
    error = np.linalg.norm(result["ee"] - result["ee_des"], axis=1)
    assert error[late].max() < 1e-3
    assert tracking_loss(result, 0.05).first_time_s is None  # never lost
    assert np.isnan(result["tau"]).all()  # the plant measures no efforts: none are made up
    assert result.info.integrator == "KinematicRobot behind mobman's velocity interface"
    np.testing.assert_allclose(result["nu"][1:], result["nu_cmd"][:-1], rtol=0, atol=1e-12)  # it followed them


def test_the_docs_show_the_example_as_it_is_and_it_runs(capsys):
    page = (EXAMPLE.parents[1] / "docs" / "robot_interface.md").read_text()
    assert EXAMPLE.read_text().strip() in page
    _example().main()
    assert "301 commands" in capsys.readouterr().out


def test_a_simulated_robot_through_the_interface_is_the_in_process_run(tiago_spec):
    """mobman's exact plant with its drives, behind the interface, at a 100 Hz law over 1 kHz drives.

    The same parts run in one process (command_period 10) and through the interface: the same commands reach the same
    drives, so the end effector agrees at every command to 1e-9 m (rounding: the state passes through joint names and
    the twist, T and its inverse).
    """
    from mobman.sim.simulated_robot import SimulatedRobot

    base = tiago_spec.replace(
        options=dataclasses.replace(tiago_spec.options, control_rate_hz=1000.0, duration_s=2.0),
        actuation=ActuationOptions(mode="velocity", command_period=10),
    )
    in_process = simulate(base)
    robot = SimulatedRobot(base)
    through = simulate(base.replace(
        plant=PlantSpec("robot", robot=robot), actuation=ActuationOptions(mode="velocity"),
        options=dataclasses.replace(base.options, control_rate_hz=100.0),
    ))  # fmt: skip

    at_commands = in_process["t"][::10]  # the in-process run logs every 1 ms period, the interface's every 10 ms
    np.testing.assert_array_equal(through["t"], at_commands)
    np.testing.assert_allclose(through["ee"], in_process["ee"][::10], rtol=0, atol=1e-9)
    np.testing.assert_allclose(through["nu_cmd"], in_process["nu_cmd"][::10], rtol=0, atol=1e-7)
    truth = robot.truth()
    assert truth["t"][-1] == pytest.approx(2.0) and len(truth["t"]) == 201


def test_a_simulated_robot_stops_when_its_commands_stop(tiago_spec):
    """No command for longer than the timeout: the arm's drives stop and the base decelerates to rest."""
    from mobman.sim.simulated_robot import SimulatedRobot

    base = tiago_spec.replace(options=dataclasses.replace(tiago_spec.options, control_rate_hz=1000.0, duration_s=2.0),
                              actuation=ActuationOptions(mode="velocity", command_period=10))  # fmt: skip
    robot = SimulatedRobot(base, command_timeout_s=0.2)
    layout = robot.layout
    nu = np.zeros(base.robot.n_nu)
    nu[:2] = 2.0  # forward at 2 rad/s on both wheels
    nu[3] = 0.3
    for _ in range(30):  # 0.3 s of commands
        robot.write(layout.rate_command(nu, robot.t_s))
        robot.advance(0.01)
    assert not robot.stopped
    moving = layout.coordinates(robot.read())[1]
    assert moving[0] > 1.0 and abs(moving[3] - 0.3) < 0.05
    robot.advance(0.19)
    assert not robot.stopped  # 0.19 s since the last command: within the timeout
    robot.advance(0.05)
    assert robot.stopped
    robot.advance(1.0)
    rest = layout.coordinates(robot.read())[1]
    assert np.abs(rest).max() < 0.05
    robot.write(layout.rate_command(nu, robot.t_s))  # a command again: it moves again
    robot.advance(0.01)
    assert not robot.stopped


def test_a_simulated_robot_refuses_a_step_it_cannot_take(tiago_spec):
    from mobman.sim.simulated_robot import SimulatedRobot

    robot = SimulatedRobot(tiago_spec.replace(options=dataclasses.replace(tiago_spec.options, control_rate_hz=1000.0)))
    with pytest.raises(InputError, match="whole periods"):
        robot.advance(0.0015)
    with pytest.raises(InputError, match="takes rates"):
        robot.write(JointLayout(tiago_spec.robot).effort_command(np.zeros(tiago_spec.robot.n_nu), 0.0))
    assert SimulationError is not None
