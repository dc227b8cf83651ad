"""The limited whole-body law: the QP around the decoupling-matrix law (mobman.control.constrained)."""

from dataclasses import replace

import numpy as np
import pytest

from mobman.control.constrained import LimitedInput, LimitedWholeBodyController, LimitOptions
from mobman.control.rows.base import Bounds, Level, RowState, stacked
from mobman.control.whole_body import WholeBodyController
from mobman.core.dynamics import ReducedDynamics
from mobman.core.preferred import preferred_configuration
from mobman.description.limits import PlatformLimits, RobotLimits, urdf_limits
from mobman.description.robots import paper_robot, tiago
from mobman.errors import InputError
from mobman.paths import PathSample

DT = 1e-3


@pytest.fixture(scope="module")
def tiago_law():
    robot = tiago()
    pref = preferred_configuration(robot)
    dyn = ReducedDynamics(robot, "full")
    base = WholeBodyController(dyn, pref.reference_point_m, ee_dims=3, preferred_arm_q=pref.arm_q)
    return robot, pref, dyn, base


def _state(robot, pref, rng, rate_scale=0.3):
    coords = robot.neutral_coordinates(arm=pref.arm_q)
    coords[:3] = rng.uniform(-1.0, 1.0, 3)
    nu = rate_scale * rng.uniform(-1.0, 1.0, robot.n_nu)
    return robot.configuration(coords), nu, coords


def _target(base, q, nu, rng, scale=1.0):
    """A path sample near the end effector's current state (scale: of the offsets)."""
    out = base.outputs.evaluate(q, base.dynamics.S @ nu)
    p = out.y[:3] + scale * 0.01 * rng.normal(size=3)
    return PathSample(p, out.y_dot[:3] + scale * 0.05 * rng.normal(size=3), scale * 0.2 * rng.normal(size=3))


def _limited(robot, dyn, limits, **kw):
    return LimitedInput.for_limits(robot, limits, dyn.constraints.base_from_wheels, dt_s=DT, ee_dims=3, **kw)


def _apply(law, q, nu, coords, out, inertia):
    """LimitedInput.apply for the unconstrained law's output ``out`` at (q, nu, coords)."""
    return law.apply(RowState(q, nu, coords, out.u, out.tau, inertia), out.outputs.phi)


def test_the_qp_returns_the_unconstrained_input_when_no_limit_binds(tiago_law, rng):
    """The QP itself (not only the shortcut that skips it) gives u* back to 1e-9 when u* meets every row:
    the law then keeps the linear error dynamics of eq. (23)."""
    robot, pref, dyn, base = tiago_law
    loose = urdf_limits(
        robot, effort={n: 1e6 for n in robot.arm_joint_names + (robot.drive.right_joint, robot.drive.left_joint)}
    )
    law = _limited(robot, dyn, loose)
    for _ in range(5):
        q, nu, coords = _state(robot, pref, rng, rate_scale=0.01)
        out = base.compute(q, nu, _target(base, q, nu, rng), coords)
        big_h, bias = dyn.inertia_and_bias(q, nu)
        inertia = (lambda h: lambda: h)(big_h)
        tau_star = big_h.dot(out.u) + bias
        state = RowState(q, nu, coords, out.u, tau_star, inertia)
        bounds = [rows.bounds(state) for rows in law.rows]
        for b in bounds:  # u* is feasible here
            assert np.all(b.values >= b.lower) and np.all(b.values <= b.upper)
        delta, violation, _, kind = law._solve_qp(state, out.outputs.phi, bounds, stacked(bounds))
        assert np.abs(delta).max() <= 1e-9 * max(1.0, np.abs(out.u).max())
        assert violation == 0.0 and kind == 0
        u, tau, relaxation = _apply(law, q, nu, coords, out, inertia)
        assert u is out.u and tau is out.tau and not relaxation.limited


def test_efforts_hold_and_the_end_effector_keeps_priority_over_pr(tiago_law, rng):
    """Wheel efforts of 1 N m under the seed's coordination (Pr asked to move with the end effector): the
    torques stay within them; the end effector's commanded acceleration is kept (the arm absorbs it) while
    Pr's is relaxed."""
    robot, pref, dyn, _ = tiago_law
    base = WholeBodyController(dyn, pref.reference_point_m, ee_dims=3, preferred_arm_q=pref.arm_q, coordination="seed")
    wheels = (robot.drive.right_joint, robot.drive.left_joint)
    weak = urdf_limits(robot, effort=dict.fromkeys(wheels, 1.0), velocity=dict.fromkeys(robot.arm_joint_names + wheels))
    law = _limited(robot, dyn, weak)
    effort = weak.joints.arrays()[0]
    bound = 0
    for _ in range(10):
        q, nu, coords = _state(robot, pref, rng, rate_scale=0.01)
        ee = base.outputs.evaluate(q, dyn.S @ nu)
        target = PathSample(ee.y[:3], ee.y_dot[:3], np.array([1.0, 0.5, 0.0]))
        out = base.compute(q, nu, target, coords)
        big_h = dyn.inertia_and_bias(q, nu)[0]
        u, tau, rel = _apply(law, q, nu, coords, out, (lambda h: lambda: h)(big_h))
        assert np.all(np.abs(tau) <= effort * (1 + 1e-9))
        if rel.limited:
            bound += 1
            assert rel.reference_point_m_s2 > 10 * rel.end_effector_m_s2
        np.testing.assert_allclose(tau, big_h @ u + (out.tau - big_h @ out.u), atol=1e-9)  # tau = H u + S^T h
    assert bound > 0


def test_rates_over_the_next_period_stay_within_their_limits(tiago_law, rng):
    robot, pref, dyn, base = tiago_law
    limits = urdf_limits(robot)
    velocity = limits.joints.arrays()[1]
    law = _limited(robot, dyn, limits)
    q, nu, coords = _state(robot, pref, rng, rate_scale=0.0)
    nu = 0.999 * velocity  # every joint at its rate limit, the target pulling on
    out = base.compute(q, nu, _target(base, q, nu, rng), coords)
    big_h = dyn.inertia_and_bias(q, nu)[0]
    u, tau, rel = _apply(law, q, nu, coords, out, lambda: big_h)
    if rel.soft_violation == 0.0:
        assert np.all(np.abs(nu + u * DT) <= velocity * (1 + 1e-9))
    assert np.all(np.abs(tau) <= limits.joints.arrays()[0] * (1 + 1e-9))


def test_a_joint_moving_at_its_limit_is_braked_by_the_barrier(tiago_law, rng):
    """The torso 0.2 mm below its upper limit, rising at 0.065 m/s: the barrier row u <= k^2 h - 2 k qd
    asks it to decelerate."""
    robot, pref, dyn, base = tiago_law
    limits = urdf_limits(robot)
    law = _limited(robot, dyn, limits)
    upper = limits.joints.arrays()[3]
    k = law.options.position_rate
    q, nu, coords = _state(robot, pref, rng, rate_scale=0.0)
    torso = 2  # first arm joint of nu
    coords[robot.nu_v_indices[torso]] = upper[torso] - 2e-4
    nu[torso] = 0.065
    q = robot.configuration(coords)
    out = base.compute(q, nu, _target(base, q, nu, rng), coords)
    big_h = dyn.inertia_and_bias(q, nu)[0]
    u, _, rel = _apply(law, q, nu, coords, out, lambda: big_h)
    assert rel.limited
    assert u[torso] <= k * k * 2e-4 - 2 * k * 0.065 + 1e-9
    assert u[torso] < 0


def test_rows_that_cannot_all_hold_become_soft_and_are_reported(tiago_law, rng):
    """Rates far beyond their limits with tiny efforts: no input can bring them back in one period; the law
    still returns torques within effort and reports the violation."""
    robot, pref, dyn, base = tiago_law
    names = (robot.drive.right_joint, robot.drive.left_joint, *robot.arm_joint_names)
    limits = urdf_limits(robot, effort=dict.fromkeys(names, 0.5))
    law = _limited(robot, dyn, limits)
    q, nu, coords = _state(robot, pref, rng, rate_scale=0.0)
    nu = 3.0 * limits.joints.arrays()[1]
    nu[2] = 0.0  # the torso's tiny rate limit aside
    out = base.compute(q, nu, _target(base, q, nu, rng), coords)
    big_h = dyn.inertia_and_bias(q, nu)[0]
    u, tau, rel = _apply(law, q, nu, coords, out, lambda: big_h)
    assert rel.limited and rel.soft_violation > 0.0
    assert np.all(np.abs(tau) <= 0.5 * (1 + 1e-9))
    assert np.all(np.isfinite(u))


def test_platform_limits_bound_p0s_speed_and_acceleration(tiago_law, rng):
    robot, pref, dyn, base = tiago_law
    limits = replace(urdf_limits(robot), platform=PlatformLimits(linear_acceleration_m_s2=0.05))
    law = _limited(robot, dyn, limits)
    q, nu, coords = _state(robot, pref, rng, rate_scale=0.0)
    ee = base.outputs.evaluate(q, dyn.S @ nu)
    target = PathSample(ee.y[:3], ee.y_dot[:3], np.array([2.0, 0.0, 0.0]))
    out = base.compute(q, nu, target, coords)
    big_h = dyn.inertia_and_bias(q, nu)[0]
    u, _, rel = _apply(law, q, nu, coords, out, lambda: big_h)
    g = dyn.constraints.base_from_wheels
    p0y = robot.drive.axle_midpoint_m[1]
    accel = (g[0] - p0y * g[2]) @ u[:2]
    assert abs(accel) <= 0.05 + 1e-9


def test_limits_of_another_robot_and_bad_options_are_refused(tiago_law):
    robot, _, dyn, base = tiago_law
    other = urdf_limits(paper_robot())
    with pytest.raises(InputError, match="limits are for joints"):
        _limited(robot, dyn, other)
    with pytest.raises(InputError, match="position_rate"):
        LimitOptions(position_rate=0.0)
    with pytest.raises(InputError, match="end_effector_weight"):
        LimitOptions(end_effector_weight=float("nan"))
    platform_dyn = ReducedDynamics(robot, "full")
    wb = WholeBodyController(platform_dyn, (0.5, 0.0), ee_dims=3, compensation="arm")
    with pytest.raises(InputError, match="compensation 'full'"):
        LimitedWholeBodyController(wb, urdf_limits(robot), dt_s=DT)
    assert isinstance(urdf_limits(robot), RobotLimits)


class _Caps:
    """u_j = c_j on some inputs, as SOFT rows: the inputs the limits take away from the tasks."""

    name = "caps"
    level = Level.SOFT
    counts_binding = False

    def __init__(self, joints, values, n):
        self.values = np.asarray(values, dtype=float)
        self._matrix = np.eye(n)[list(joints)]

    def bounds(self, state):
        return Bounds(self._matrix @ state.u_star, self.values, self.values)

    def matrix(self, state):
        return self._matrix


def test_when_the_limits_leave_no_room_the_orientation_gives_way_before_the_position(rng):
    """Six inputs and the rows of a 3-D position, Pr and a tool axis; three inputs pinned, so three are left for
    seven rows. The position comes strictly first (mobman.control.qp_solve.prioritized_delta): it gives way by at
    most 1e-4 of what the orientation gives up (measured 1e-7 to 1e-5: the inputs' regularization, W_u / W_e = 1e-6,
    times the conditioning), and the orientation gives up what a strict hierarchy leaves (the position exact, then the
    orientation's least squares) to 1e-3. Weights alone (W_o / W_e = 0.03) let the position take a share of the
    orientation's shortfall: median 8 %, up to 9x, in 300 random cases."""
    n = 6
    options = LimitOptions()
    checked = 0
    while checked < 20:
        phi = rng.normal(size=(7, n))  # rows: position (3), Pr (2), tool axis (2)
        pinned, free = [0, 2, 4], [1, 3, 5]
        if np.linalg.cond(phi[:3][:, free]) > 10.0:  # the free inputs move the position well
            continue
        checked += 1
        u_star = rng.normal(size=n)
        caps = _Caps(pinned, u_star[pinned] + rng.uniform(0.5, 1.0, 3), n)
        qp = LimitedInput([caps], n_nu=n, ee_dims=3, options=options, orientation_rows=2)
        state = RowState(np.zeros(1), np.zeros(n), np.zeros(1), u_star, np.zeros(n), lambda: np.eye(n))
        u, relaxation = qp.solve(state, phi)
        delta = u - u_star
        np.testing.assert_allclose(delta[pinned], caps.values - u_star[pinned], atol=1e-9)
        assert relaxation.orientation_rad_s2 > 0.1
        assert relaxation.end_effector_m_s2 < 1e-4 * relaxation.orientation_rad_s2
        fixed = np.zeros(n)
        fixed[pinned] = delta[pinned]
        d_free = np.linalg.solve(phi[:3][:, free], -phi[:3] @ fixed)  # 3 free inputs, 3 position rows
        strict = np.linalg.norm(phi[5:] @ fixed + phi[5:][:, free] @ d_free)
        assert relaxation.orientation_rad_s2 == pytest.approx(strict, rel=1e-3)
