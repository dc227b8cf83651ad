"""The velocity-level law under limits (mobman.control.velocity_qp) and the twist rows of a base profile."""

from __future__ import annotations

import numpy as np
import pytest

from mobman.control.rows.base import RowState
from mobman.control.rows.twist import COMMAND_MARGIN, TwistRows
from mobman.control.servo import ServoOptions
from mobman.control.velocity import VelocityCoordinationLaw, twist_from_wheels
from mobman.control.velocity_qp import LimitedVelocityLaw
from mobman.core.dynamics import ReducedDynamics
from mobman.description.base_profile import AxisProfile, BaseProfile, tiago_base_profile
from mobman.description.drive_profile import tiago_drive_profile
from mobman.description.limits import no_limits, urdf_limits
from mobman.errors import InputError
from mobman.sim.actuation import ActuationOptions, BaseLimiter
from mobman.sim.record import RunInfo
from mobman.sim.simulation import simulate
from mobman.studies.scenarios import named_path, named_spec, whole_body_setup

TIAGO = tiago_base_profile()


def _after(result, t0=2.0):
    m = result.t > t0
    return float(np.sqrt(np.mean(np.sum((result["ee"][m] - result["ee_des"][m]) ** 2, axis=1))))


@pytest.fixture(scope="module")
def tiago_setup():
    return whole_body_setup("tiago")


def test_with_no_row_binding_the_command_is_the_velocity_laws_bit_for_bit(tiago_setup):
    """Without limits to bind (no_limits) the QP is never formed and the law's command is the free law's."""
    robot = tiago_setup.robot
    dyn = ReducedDynamics(robot, "full")
    pr, pref = tiago_setup.preferred.reference_point_m, tiago_setup.preferred.arm_q
    free = VelocityCoordinationLaw(dyn, pr, ee_dims=3, preferred_arm_q=pref)
    limited = LimitedVelocityLaw(VelocityCoordinationLaw(dyn, pr, ee_dims=3, preferred_arm_q=pref), no_limits(robot))
    path = named_path("circle", tiago_setup.start_point())
    coords = robot.neutral_coordinates(arm=pref)
    q, nu = robot.configuration(coords), np.zeros(robot.n_nu)
    for t in (0.0, 0.5, 1.0):
        a, b = free.compute(q, nu, path.sample(t), coords), limited.compute(q, nu, path.sample(t), coords)
        assert np.array_equal(a.nu_cmd, b.nu_cmd) and not b.relaxation.limited
        assert np.array_equal(free.pr_integral, limited.law.pr_integral)


def test_the_limited_velocity_law_refuses_a_law_that_scales_itself(tiago_setup):
    dyn = ReducedDynamics(tiago_setup.robot, "full")
    limits = urdf_limits(tiago_setup.robot)
    scaled = VelocityCoordinationLaw(dyn, (0.3, 0.0), ee_dims=3, preferred_arm_q=tiago_setup.preferred.arm_q,
                                     limits=limits)  # fmt: skip
    with pytest.raises(InputError, match="built without limits"):
        LimitedVelocityLaw(scaled, limits)


def test_velocity_twist_rows_bound_the_command_after_the_last_one():
    profile = BaseProfile(AxisProfile(min_velocity=-0.2, max_velocity=1.0, max_acceleration=1.0))
    rows = TwistRows(profile, np.eye(2), 4, dt_s=0.01)
    state = RowState(np.zeros(1), np.zeros(4), np.zeros(1), np.array([2.0, 0.0, 0.0, 0.0]), np.zeros(4), None)
    b = rows.bounds(state)
    assert b.values.tolist() == [2.0, 0.0]
    assert b.upper[0] == pytest.approx(0.01 - COMMAND_MARGIN) and b.lower[0] == pytest.approx(-0.01 + COMMAND_MARGIN)
    rows.accept(np.array([0.995, 0.0]))
    b = rows.bounds(state)
    assert b.upper[0] == pytest.approx(1.0 - COMMAND_MARGIN)  # the speed limit, before the acceleration's
    assert b.lower[0] == pytest.approx(0.985 + COMMAND_MARGIN)


def test_torque_twist_rows_bound_speed_and_acceleration_by_the_measured_twist():
    profile = BaseProfile(AxisProfile(min_velocity=-0.2, max_velocity=1.0, max_acceleration=1.0,
                                      max_deceleration=-2.0))  # fmt: skip
    rows = TwistRows(profile, np.eye(2), 3, dt_s=0.01, interface="torque")
    nu = np.array([0.5, 0.0, 0.0])  # moving forward at 0.5 m/s
    b = rows.bounds(RowState(None, nu, None, np.zeros(3), np.zeros(3), None))
    assert b.lower[0] == pytest.approx(-70.0) and b.upper[0] == pytest.approx(50.0)  # (v_min - v)/dt, (v_max - v)/dt
    assert b.lower[2] == pytest.approx(-2.0) and b.upper[2] == pytest.approx(1.0)  # forward: -d .. +a


def test_the_base_limiter_counts_what_it_changes():
    limiter = BaseLimiter(TIAGO, np.eye(2), 0.01)
    assert limiter.wheels(np.array([0.005, 0.0])).tolist() == pytest.approx([0.005, 0.0]) and limiter.changed == 0
    limiter.wheels(np.array([1.0, 0.0]))  # a step the controller's acceleration limit cuts
    assert limiter.changed == 1 and limiter.last_changed


@pytest.mark.parametrize("plant", ["exact", "mujoco"])
def test_tiago_figure_eight_at_1_m_s_through_the_base_profile(plant):
    """The law keeps its twist inside TIAGo's profile: the emulated controller changes nothing, P0 never backs up
    faster than 0.2 m/s in command, no joint passes its rate limit, and the hand stays on its path (0.23 mm
    exact, 0.38 mm MuJoCo measured over these 6 s; 2 mm asserted)."""
    spec = named_spec("tiago", "figure8", duration_s=6.0, speed_m_s=1.0, plant=plant,
                      actuation=ActuationOptions(mode="velocity", base_profile=TIAGO))  # fmt: skip
    result = simulate(spec)
    assert result["base_limited"].sum() == 0
    cmd = result["nu_cmd"]
    v_cmd = cmd[:, :2].dot(twist_from_wheels(ReducedDynamics(spec.robot, "full"))[0])
    assert v_cmd.min() >= -0.2 and v_cmd.max() <= 1.0  # the commanded twist: inside the profile
    # the true speed: the drives' velocity loops lag their commands (measured -0.207 m/s exact, -0.203 MuJoCo)
    assert result["v_p0"].min() >= -0.2 * 1.05 and result["v_p0"].max() <= 1.0
    rate = urdf_limits(spec.robot).joints.arrays()[1]
    margin = 1 - 1 / (1 + ServoOptions().step_overshoot())  # the drives' overshoot kept free (0.119)
    assert (np.abs(cmd) <= (1 - margin) * rate + 1e-9).all()  # the commands keep the rows
    # the true rates: within 2 % of their URDF limits (measured 0.966 exact, 1.004 MuJoCo)
    assert (np.abs(result["nu"]) <= 1.02 * rate).all()
    assert _after(result) < 2e-3
    assert result["limited"].any()  # the QP did bind: the unconstrained command breaks the limits here


def test_the_torque_law_keeps_tiagos_base_profile(tmp_path):
    """Under URDF limits alone P0 backs up at 0.415 m/s and accelerates at 1.64 m/s^2 on this path (measured);
    with the profile's rows it stays inside [-0.2, 1.0] m/s and 1.0 m/s^2 and keeps the hand on its path."""
    spec = named_spec("tiago", "figure8", duration_s=6.0, speed_m_s=1.0, limits="urdf",
                      actuation=ActuationOptions(base_profile=TIAGO))  # fmt: skip
    result = simulate(spec)
    v = result["v_p0"]
    assert v.min() >= -0.2 - 1e-6 and v.max() <= 1.0 + 1e-6
    # the rows hold at each sample; the held torques' acceleration drifts with the state over the period
    # (measured 1.00034 m/s^2 at most): 1e-3 relative
    assert np.abs(np.diff(v) / np.diff(result.t)).max() <= 1.0 + 1e-3
    assert _after(result) < 1e-4
    saved = result.save(tmp_path, "run")
    assert RunInfo.from_json(saved.json.read_text()).actuation.base_profile == TIAGO  # the record keeps it


def test_a_base_profile_in_the_torque_interface_needs_the_limited_law():
    with pytest.raises(InputError, match="base profile enters the limited law"):
        named_spec("tiago", "circle", actuation=ActuationOptions(base_profile=TIAGO))


def test_the_servos_overshoot_is_the_closed_forms():
    """Critically damped, the PI loop's step response 1 - (1 - w t) exp(-w t) peaks at t = 2 / w: exp(-2); an
    underdamped loop overshoots more, an overdamped one less."""
    assert ServoOptions().step_overshoot() == pytest.approx(np.exp(-2.0), rel=1e-6)
    under, over = ServoOptions(damping_ratio=0.7).step_overshoot(), ServoOptions(damping_ratio=2.0).step_overshoot()
    assert under > np.exp(-2.0) > over > 0.0


class _CountingLaw:
    """A velocity law that commands its call number on every joint (to follow a command through the drive)."""

    def __init__(self, law):
        self.robot, self.outputs, self._law, self.calls = law.robot, law.outputs, law, 0

    def reset(self):
        self.calls = 0

    def compute(self, q, nu, target, coords):
        self.calls += 1
        self.coords_seen = coords
        cmd = self._law.compute(q, nu, target, coords)
        return cmd._replace(nu_cmd=np.full(len(cmd.nu_cmd), float(self.calls)))


class _RecordingServo:
    dt_s = 1e-3

    def __init__(self):
        self.applied = []

    def reset(self, holding=None):
        self.applied = []

    def torque(self, nu_cmd, nu):
        self.applied.append(float(nu_cmd[2]))
        return np.zeros(len(nu_cmd))


def test_the_drive_holds_each_command_and_applies_it_late(tiago_setup):
    """command_period 3, delay 2: the law runs at periods 0, 3, 6 (commands 1, 2, 3); the drives apply, period by
    period, 1 1 1 1 1 2 2 2 3 (the first command held until the first delayed one arrives); the law saw the joints
    moved on by the two commands in flight (2 dt of command 1 at period 3)."""
    from mobman.sim.actuation import VelocityDrive

    robot = tiago_setup.robot
    dyn = ReducedDynamics(robot, "full")
    law = _CountingLaw(VelocityCoordinationLaw(dyn, tiago_setup.preferred.reference_point_m, ee_dims=3,
                                               preferred_arm_q=tiago_setup.preferred.arm_q))  # fmt: skip
    servo = _RecordingServo()
    drive = VelocityDrive(law, servo, wheel_step_rad_s=np.inf, command_period=3, delay_periods=2)
    drive.reset()
    path = named_path("circle", tiago_setup.start_point())
    coords = robot.neutral_coordinates(arm=tiago_setup.preferred.arm_q)
    q, nu = robot.configuration(coords), np.zeros(robot.n_nu)
    fresh = []
    for k in range(9):
        out = drive.compute(q, nu, path.sample(k * 1e-3), coords)
        fresh.append(out.fresh)
        if k == 3:
            moved = law.coords_seen[robot.nu_v_indices] - coords[robot.nu_v_indices]
            np.testing.assert_allclose(moved, 2 * 1e-3 * 1.0, rtol=1e-12)
    assert law.calls == 3 and fresh == [True, False, False] * 3
    assert servo.applied == [1, 1, 1, 1, 1, 2, 2, 2, 3]


@pytest.mark.parametrize("delay_ms", [0, 30])
def test_tiago_at_100_hz_through_a_real_command_path_keeps_path_and_limits(delay_ms):
    """TIAGo's figure-eight at 1 m/s on MuJoCo with TIAGo's drives (armature, friction, one PI per joint), the law
    at 100 Hz over 1 kHz drives, TIAGo's base profile, with 0 or 30 ms between the law and the drives: measured 0.64
    and 2.38 mm RMS after 2 s over 6 s, true rates at most 1.014 of their limits, positions at most 75 um past a
    limit; the emulated base controller changes no command. (Without the drive profile, on the model-based servo,
    0.56 and 2.19 mm, but at 30 ms a wrist joint's true rate reaches 1.032 of its limit.)"""
    spec = named_spec("tiago", "figure8", duration_s=6.0, speed_m_s=1.0, plant="mujoco",
                      actuation=ActuationOptions(mode="velocity", base_profile=TIAGO, command_period=10,
                                                 delay_periods=delay_ms, drives=tiago_drive_profile()))  # fmt: skip
    result = simulate(spec)
    limits = urdf_limits(spec.robot).joints.arrays()
    assert result["base_limited"].sum() == 0
    assert (np.abs(result["nu"]) <= 1.02 * limits[1]).all()
    joints = result["coords"][:, spec.robot.nu_v_indices]
    assert (joints <= limits[3] + 1e-4).all() and (joints >= limits[2] - 1e-4).all()
    assert _after(result) < 5e-3
    assert result.info.actuation.command_period == 10


def test_a_command_period_applies_to_the_velocity_interface_only():
    with pytest.raises(InputError, match="command_period applies to the velocity interface"):
        ActuationOptions(command_period=10)
    with pytest.raises(InputError, match="command_period must be an integer >= 1"):
        ActuationOptions(mode="velocity", command_period=0)


def test_the_seeds_case_i_through_velocities_on_mujoco_inside_tiagos_base_limits():
    """The paper robot's case i on MuJoCo through the velocity interface with TIAGo's base limits (its wheel geometry
    differs: warned): Pr converges (1.6e-5 m final, measured), the platform still backs up first (0.99 s), its
    commanded twist stays inside the profile (the limiter changes nothing) and its true speed within the drives'
    lag of it (-0.205 m/s at worst)."""
    import warnings

    from mobman.errors import BaseProfileWarning
    from mobman.sim.metrics import summarize
    from mobman.studies.scenarios import CASE_I, run_paper_case_full

    with warnings.catch_warnings(record=True) as seen:
        warnings.simplefilter("always")
        result = run_paper_case_full(
            CASE_I, plant="mujoco", actuation=ActuationOptions(mode="velocity", base_profile=TIAGO)
        )
    assert any(issubclass(w.category, BaseProfileWarning) for w in seen)
    assert result["base_limited"].sum() == 0
    assert result["v_p0"].min() >= -0.2 * 1.05
    summary = summarize(result)
    assert summary.final_error_m < 1e-4 and summary.backward_motion_s > 0.5
