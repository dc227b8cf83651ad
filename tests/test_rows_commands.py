"""The velocity-level rows (mobman.control.rows.command_rates, command_positions, command_clearances) against the
limits they come from (Pinocchio's model) and the barrier property they exist for."""

import math

import numpy as np
import pytest

from mobman.control.clearance import ClearanceOptions, barrier_rows
from mobman.control.rows.base import RowState
from mobman.control.rows.command_clearances import CommandClearanceRows
from mobman.control.rows.command_positions import CommandPositionRows
from mobman.control.rows.command_rates import CommandRateRows
from mobman.control.velocity import twist_from_wheels
from mobman.core.dynamics import ReducedDynamics
from mobman.description.limits import urdf_limits
from mobman.description.obstacles import CylinderObstacle, World
from mobman.errors import InputError
from mobman.sim.law_block import clearance_model

K = 20.0
MARGIN = 1e-3


def _state(robot, coords, u_star):
    return RowState(robot.configuration(coords), np.zeros(robot.n_nu), coords, u_star, np.zeros(robot.n_nu), None)


def test_command_rates_are_the_models_velocity_limits_less_the_margin(tiago):
    rows = CommandRateRows(urdf_limits(tiago), margin=0.05)
    m = tiago.model
    expected = []
    for j, name in enumerate(tiago.nu_joint_names):
        limit = float(m.velocityLimit[m.joints[m.getJointId(name)].idx_v])
        if math.isfinite(limit) and limit > 0:
            expected.append((j, 0.95 * limit))
    assert rows.joints.tolist() == [j for j, _ in expected]
    u = np.arange(tiago.n_nu, dtype=float)
    b = rows.bounds(_state(tiago, tiago.neutral_coordinates(), u))
    assert b.values.tolist() == u[rows.joints].tolist()
    np.testing.assert_allclose(b.upper, [v for _, v in expected], rtol=1e-15)
    np.testing.assert_array_equal(b.lower, -b.upper)


def test_a_joint_held_on_its_position_row_never_reaches_its_limit(tiago, rng):
    """With nu = k (q_max - m - q) the headroom h obeys h' = -k h: h(t) = h0 exp(-k t) > 0. The row is checked
    against that closed form on the model's limits (Pinocchio's q, not mobman's tables), then stepped by explicit
    Euler at dt = 1e-3 (k dt = 0.02 < 1: h_n = h0 (1 - k dt)^n > 0)."""
    rows = CommandPositionRows(tiago, urdf_limits(tiago), rate=K, margin=MARGIN)
    m = tiago.model
    coords = tiago.neutral_coordinates()
    upper = np.array([m.upperPositionLimit[m.joints[m.getJointId(tiago.nu_joint_names[j])].idx_q] for j in rows.joints])
    for _ in range(200):
        b = rows.bounds(_state(tiago, coords, np.zeros(tiago.n_nu)))
        q = coords[rows.coords]
        np.testing.assert_allclose(b.upper, K * (upper - MARGIN - q), rtol=1e-12, atol=1e-12)
        coords = coords.copy()
        coords[rows.coords] = q + 1e-3 * b.upper  # the joints at their rows' bounds
    h = upper - MARGIN - coords[rows.coords]
    h0 = upper - MARGIN - tiago.neutral_coordinates()[rows.coords]
    assert (h > 0).all()
    np.testing.assert_allclose(h, h0 * (1 - K * 1e-3) ** 200, rtol=1e-9)


def test_command_clearance_rows_are_the_first_order_barrier_of_the_torque_rows_pairs(tiago):
    """The same pairs as the torque law's rows (C1), with lower bound -k (d - d_m): k from the options by the pair's
    kind, d - d_m the torque rows' headroom."""
    world = World((CylinderObstacle((0.7, 0.0), 0.1, 0.5),))
    options = ClearanceOptions()
    distances = clearance_model(tiago, world, options)
    s = ReducedDynamics(tiago, "full").S
    rows = CommandClearanceRows(distances, s, options)
    coords = tiago.neutral_coordinates()
    state = _state(tiago, coords, np.zeros(tiago.n_nu))
    b = rows.bounds(state)
    found = distances.evaluate(state.q, np.zeros(tiago.nv))
    torque = barrier_rows(found, s, state.nu, options)
    k = np.array([options.barrier_rate if kind == "footprint" else options.arm_barrier_rate for kind in found.kinds])
    assert len(b.lower) == len(torque.lower) > 0
    np.testing.assert_allclose(b.lower, -k * torque.headroom_m, rtol=1e-12)
    np.testing.assert_array_equal(rows.matrix(state), torque.matrix)
    assert np.isinf(b.upper).all()


def test_the_clearance_matrix_is_asked_after_the_bounds(tiago):
    world = World((CylinderObstacle((0.7, 0.0), 0.1, 0.5),))
    rows = CommandClearanceRows(clearance_model(tiago, world, ClearanceOptions()), np.eye(tiago.nv, tiago.n_nu),
                                ClearanceOptions())  # fmt: skip
    with pytest.raises(Exception, match="before their bounds"):
        rows.matrix(None)


def test_a_joint_braking_on_its_curve_stops_at_its_limit_within_its_acceleration(tiago):
    """With an acceleration limit a the upper bound is min(k h, sqrt(c h)), c = a / 2. A joint at 2 rad/s commanded at
    its bound each period (dt = 1 ms, the commands also within a dt of the last) never passes its limit and never
    changes its command by more than a dt; along sqrt(c h) the command falls at c / 2 = a / 4 (closed form: from
    v0 on the curve, h(t) = (sqrt(h0) - sqrt(c) t / 2)^2)."""
    from mobman.control.rows.command_accelerations import CommandAccelerationRows

    limits = urdf_limits(tiago)
    a = np.full(tiago.n_nu, 8.0)
    rows = CommandPositionRows(tiago, limits, rate=K, margin=MARGIN, accelerations=a)
    steps = CommandAccelerationRows(a, dt_s=1e-3)
    j = tiago.nu_joint_names.index("arm_1_joint")
    i = int(np.flatnonzero(rows.joints == j)[0])
    coords = tiago.neutral_coordinates()
    upper = rows.upper_m[i]
    c = 4.0
    h0 = 0.25  # on the curve: sqrt(c h0) = 1 rad/s, below k h0
    coords[rows.coords[i]] = upper - h0
    steps.accept(np.where(np.arange(tiago.n_nu) == j, 1.0, 0.0))
    for n in range(1, 1001):
        b = rows.bounds(_state(tiago, coords, np.zeros(tiago.n_nu)))
        s = steps.bounds(_state(tiago, coords, np.zeros(tiago.n_nu)))
        k_s = int(np.flatnonzero(steps.joints == j)[0])
        cmd = min(b.upper[i], s.upper[k_s])
        assert cmd >= s.lower[k_s] - 1e-12  # the position row never asks more braking than a dt allows
        nu = np.zeros(tiago.n_nu)
        nu[j] = cmd
        steps.accept(nu)
        coords = coords.copy()
        coords[rows.coords[i]] += 1e-3 * cmd
        if n == 200:  # on the curve: h(t) = (sqrt(h0) - sqrt(c) t / 2)^2, to the Euler step's O(dt)
            expected = (math.sqrt(h0) - math.sqrt(c) * 0.2 / 2) ** 2
            assert abs((upper - coords[rows.coords[i]]) - expected) < 2e-3
    assert coords[rows.coords[i]] < upper


def test_a_joint_beyond_a_limit_gets_a_row_that_can_be_met(tiago):
    """Beyond the upper limit the push back k h may ask more than the lower braking curve allows; the bounds are
    then swapped, never crossed (a crossed row makes the QP infeasible even when soft)."""
    limits = urdf_limits(tiago)
    rows = CommandPositionRows(tiago, limits, rate=K, margin=MARGIN, accelerations=np.full(tiago.n_nu, 0.7))
    coords = tiago.neutral_coordinates()
    coords[rows.coords] = rows.upper_m + 0.05  # every joint 5 cm or 50 mrad past its upper limit
    b = rows.bounds(_state(tiago, coords, np.zeros(tiago.n_nu)))
    assert (b.lower <= b.upper).all()
    assert (b.upper < 0).all()  # every joint is sent back


def test_command_acceleration_rows_step_from_the_last_command():
    from mobman.control.rows.command_accelerations import CommandAccelerationRows

    rows = CommandAccelerationRows([2.0, math.inf, 5.0], dt_s=0.01)
    assert rows.joints.tolist() == [0, 2]
    state = RowState(None, None, None, np.array([1.0, 2.0, 3.0]), None, None)
    b = rows.bounds(state)
    np.testing.assert_allclose(b.lower, [-0.02, -0.05], rtol=1e-15)
    np.testing.assert_allclose(b.upper, [0.02, 0.05], rtol=1e-15)
    rows.accept(np.array([0.5, 9.0, -1.0]))
    b = rows.bounds(state)
    np.testing.assert_allclose(b.lower, [0.48, -1.05], rtol=1e-15)
    rows.reset()
    assert rows.previous.tolist() == [0.0, 0.0, 0.0]
    with pytest.raises(InputError, match="command accelerations must be > 0"):
        CommandAccelerationRows([0.0, 1.0], dt_s=0.01)


def test_drive_accelerations_keep_every_joints_share_of_its_free_effort():
    """Two joints, M = [[2, 1], [1, 1]] (H0 plus armature): joint 0 alone at a_0 asks 2 a_0 of itself and a_0 of
    joint 1. Free efforts 10 - 1 - 3 = 6 and 4 - 0 - 0 = 4: a_0 = s min(6 / 2, 4 / 1) = 3 s, a_1 = s min(6, 4) = 4 s
    (s the share); the lag bound v_max / T_lag caps joint 0 at 0.2 / 0.4 = 0.5 when its rate limit is 0.2."""
    from mobman.control.rows.command_accelerations import ACCELERATION_SHARE, drive_accelerations

    s = ACCELERATION_SHARE
    a = drive_accelerations(np.array([[1.5, 1.0], [1.0, 0.5]]), np.array([0.5, 0.5]), np.array([10.0, 4.0]),
                            np.array([1.0, 0.0]), np.array([-3.0, 0.0]), np.array([10.0, 10.0]), 0.4)  # fmt: skip
    np.testing.assert_allclose(a, [3.0 * s, 4.0 * s], rtol=1e-15)
    a = drive_accelerations(np.array([[1.5, 1.0], [1.0, 0.5]]), np.array([0.5, 0.5]), np.array([10.0, math.inf]),
                            np.array([1.0, 0.0]), np.array([-3.0, 0.0]), np.array([0.2, math.inf]), 0.4)  # fmt: skip
    np.testing.assert_allclose(a, [0.5, 6.0 * s], rtol=1e-15)  # joint 1 without limits: joint 0's effort bounds it


def test_clearance_rows_brake_within_the_joints_accelerations(tiago):
    """With accelerations a_j the lower bound is -min(k h, sqrt(c h)), c = sum_j |(J_d S)_j| a_j / 2, per pair."""
    world = World((CylinderObstacle((0.7, 0.0), 0.1, 0.5),))
    options = ClearanceOptions()
    distances = clearance_model(tiago, world, options)
    s = ReducedDynamics(tiago, "full").S
    a = np.full(tiago.n_nu, 3.0)
    plain, braking = CommandClearanceRows(distances, s, options), CommandClearanceRows(distances, s, options, 0.0, a)
    state = _state(tiago, tiago.neutral_coordinates(), np.zeros(tiago.n_nu))
    b0, b1 = plain.bounds(state), braking.bounds(state)
    found = distances.evaluate(state.q, np.zeros(tiago.nv))
    torque = barrier_rows(found, s, state.nu, options)
    c = 0.5 * np.abs(plain.matrix(state)).dot(a)
    h = torque.headroom_m
    np.testing.assert_allclose(b1.lower, np.where(h > 0, np.maximum(b0.lower, -np.sqrt(c * np.maximum(h, 0))),
                                                  b0.lower), rtol=1e-12)  # fmt: skip
    assert (b1.lower >= b0.lower).all()


def test_under_a_base_profile_the_wheels_brake_as_the_twist_may(tiago):
    """With the profile's deceleration limits (a_v, a_omega) the wheels' share of c is |J_d S_w W| (a_v, a_omega) / 2
    (W: wheel rates per unit twist), the arm's its own; for a post straight ahead the wheels' share is |d'/dv| a_v / 2,
    which the wheels' own limits (each at the profile's largest rim acceleration) overstate."""
    world = World((CylinderObstacle((0.6, 0.0), 0.1, 0.5),))  # the footprint 0.24 m from it
    options = ClearanceOptions()
    distances = clearance_model(tiago, world, options)
    dyn = ReducedDynamics(tiago, "full")
    wheels_from_twist = np.linalg.inv(twist_from_wheels(dyn))
    a = np.full(tiago.n_nu, 3.0)
    a[:2] = (1.0 + tiago.drive.half_track_m * 2.09) / tiago.drive.wheel_radius_m  # make_drive's wheels under TIAGo's
    own = CommandClearanceRows(distances, dyn.S, options, 0.0, a)
    twist = CommandClearanceRows(distances, dyn.S, options, 0.0, a, ((1.0, 2.09), wheels_from_twist))
    state = _state(tiago, tiago.neutral_coordinates(), np.zeros(tiago.n_nu))
    b_own, b_twist = own.bounds(state), twist.bounds(state)
    jac = twist.matrix(state)
    c = 0.5 * (np.abs(jac[:, :2] @ wheels_from_twist) @ np.array((1.0, 2.09)) + np.abs(jac[:, 2:]) @ a[2:])
    h = barrier_rows(distances.evaluate(state.q, np.zeros(tiago.nv)), dyn.S, state.nu, options).headroom_m
    plain = CommandClearanceRows(distances, dyn.S, options).bounds(state).lower
    expected = np.where(h > 0, np.maximum(plain, -np.sqrt(c * np.maximum(h, 0))), plain)
    np.testing.assert_allclose(b_twist.lower, expected, rtol=1e-12)
    kinds = distances.evaluate(state.q, np.zeros(tiago.nv)).kinds
    footprint = [k for k, kind in enumerate(kinds) if kind == "footprint"]
    assert footprint and (b_twist.lower[footprint] > b_own.lower[footprint]).all()  # slower allowed closing
