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
from mobman.core.dynamics import ReducedDynamics
from mobman.description.limits import urdf_limits
from mobman.description.obstacles import CylinderObstacle, World
from mobman.sim.full_loop import clearance_model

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
