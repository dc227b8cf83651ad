"""Stacking row providers (mobman.control.constrained.LimitedInput, LimitedWholeBodyController(extra_rows=...)).

* A provider written here, |u_j| <= c on one arm joint of TIAGo as ``Level.SOFT`` rows, passed as ``extra_rows``:
  when u* breaks it, the law's u meets it (to DAQP's primal tolerance 1e-10, relative 1e-9 allowed) and is the
  minimizer of the QP's objective on the face u_j = +-c, solved here from its KKT system with NumPy. The two agree
  to 1e-8 relative (observed 5e-12): the objective's Hessian has a condition number of ~1e6 (the end-effector
  weight over the input weight), which multiplies the rounding and the solver's tolerance. When u* meets every
  row, u* is returned as the very object the rows were given.
* :func:`within`: a row counts as met when violated by at most ``tolerance`` times max(1, |bound|): relative above
  1, absolute below; infinite sides always hold (checked at 0.5 and 2 times the tolerance, far from rounding).
* :class:`LimitedInput` refuses two effort providers and a HARD provider whose binding is counted (InputError).
"""

import numpy as np
import pytest

from mobman.control.constrained import LimitedInput, LimitedWholeBodyController, LimitOptions, limit_rows
from mobman.control.rows.base import Bounds, Level, RowState, stacked, within
from mobman.control.rows.efforts import EffortRows
from mobman.control.whole_body import WholeBodyController
from mobman.core.dynamics import ReducedDynamics
from mobman.core.preferred import preferred_configuration
from mobman.description.limits import urdf_limits
from mobman.errors import InputError
from mobman.paths import PathSample
from tests.conftest import GivenRows

DT = 1e-3
JOINT = 4  # arm_2_joint, in nu


class JointCap:
    """|u_j| <= cap on one joint, one row; it remembers the state it was last asked about."""

    name = "joint cap"
    level = Level.SOFT
    counts_binding = False

    def __init__(self, joint, cap, n_nu):
        self.joint, self.cap = joint, cap
        self._matrix = np.zeros((1, n_nu))
        self._matrix[0, joint] = 1.0
        self.state = None

    def bounds(self, state):
        self.state = state
        return Bounds(state.u_star[[self.joint]], np.array([-self.cap]), np.array([self.cap]))

    def matrix(self, state):
        return self._matrix


@pytest.fixture(scope="module")
def tiago_base(tiago):
    pref = preferred_configuration(tiago)
    dyn = ReducedDynamics(tiago, "full")
    return pref, dyn, WholeBodyController(dyn, pref.reference_point_m, ee_dims=3, preferred_arm_q=pref.arm_q)


def _loose_limits(robot):
    """TIAGo's URDF limits with efforts no torque here reaches."""
    return urdf_limits(robot, effort=dict.fromkeys(robot.nu_joint_names, 1e6))


def _cases(robot, pref, base, rng, n):
    """(q, nu, coords, target) near the preferred posture, slow, the target pulling the end effector away."""
    for _ in range(n):
        coords = robot.neutral_coordinates(arm=pref.arm_q)
        coords[:3] = rng.uniform(-1.0, 1.0, 3)
        nu = 0.01 * rng.uniform(-1.0, 1.0, robot.n_nu)
        q = robot.configuration(coords)
        out = base.outputs.evaluate(q, base.dynamics.S @ nu)
        target = PathSample(
            out.y[:3] + 0.01 * rng.normal(size=3), out.y_dot[:3] + 0.05 * rng.normal(size=3), rng.normal(size=3)
        )
        yield q, nu, coords, target


def _face_minimizer(u_star, phi, dims, options, joint, value):
    """The minimizer of the QP's objective with u_j = value, from the KKT system: H d + lam e_j = 0, e_j . d = r."""
    weights = 2.0 * np.array([options.end_effector_weight] * dims + [options.reference_point_weight] * 2)
    hessian = (phi.T * weights) @ phi + 2.0 * options.input_weight * np.eye(len(u_star))
    n = len(u_star)
    kkt = np.zeros((n + 1, n + 1))
    kkt[:n, :n] = hessian
    kkt[:n, n] = kkt[n, :n] = np.eye(n)[joint]
    rhs = np.zeros(n + 1)
    rhs[n] = value - u_star[joint]
    return u_star + np.linalg.solve(kkt, rhs)[:n]


@pytest.mark.parametrize("limits", ["none", "loose urdf"])
def test_a_custom_provider_is_met_when_u_star_breaks_it(tiago, tiago_base, rng, limits):
    pref, dyn, base = tiago_base
    seen = 0
    for q, nu, coords, target in _cases(tiago, pref, base, rng, 6):
        u_star = base.compute(q, nu, target, coords).u
        cap = JointCap(JOINT, 0.5 * abs(u_star[JOINT]), tiago.n_nu)
        law = LimitedWholeBodyController(
            base, None if limits == "none" else _loose_limits(tiago), dt_s=DT, extra_rows=[cap]
        )
        assert law.rows[-1] is cap
        assert [r.name for r in law.rows] == ["efforts", "rates", "positions", "platform", "joint cap"]
        out = law.compute(q, nu, target, coords)
        np.testing.assert_array_equal(cap.state.u_star, u_star)  # the rows saw the unconstrained u*
        others = stacked([r.bounds(cap.state) for r in law.rows[:-1]])
        if not within(others, law.options.tolerance):
            continue  # u* breaks another row too: the face below is not the whole answer
        seen += 1
        assert out.relaxation.limited and out.relaxation.soft_violation == 0.0
        assert abs(out.u[JOINT]) <= cap.cap * (1 + 1e-9)
        expected = _face_minimizer(
            u_star, out.outputs.phi, base.dims, law.options, JOINT, np.sign(u_star[JOINT]) * cap.cap
        )
        np.testing.assert_allclose(out.u, expected, rtol=0, atol=1e-8 * max(1.0, np.abs(expected).max()))
        big_h, bias = dyn.inertia_and_bias(q, nu)
        np.testing.assert_allclose(out.tau, big_h @ out.u + bias, rtol=0, atol=1e-9 * max(1.0, np.abs(bias).max()))
    assert seen >= 3


@pytest.mark.parametrize("limits", ["none", "loose urdf"])
def test_u_star_meeting_every_row_is_returned_as_it_is(tiago, tiago_base, rng, limits):
    pref, _, base = tiago_base
    for q, nu, coords, target in _cases(tiago, pref, base, rng, 4):
        u_star = base.compute(q, nu, target, coords).u
        cap = JointCap(JOINT, 2.0 * abs(u_star[JOINT]) + 1.0, tiago.n_nu)
        law = LimitedWholeBodyController(
            base, None if limits == "none" else _loose_limits(tiago), dt_s=DT, extra_rows=[cap]
        )
        out = law.compute(q, nu, target, coords)
        every = stacked([r.bounds(cap.state) for r in law.rows])
        assert np.all(every.values >= every.lower) and np.all(every.values <= every.upper)  # u* meets every row
        assert out.u is cap.state.u_star and out.tau is cap.state.tau_star
        np.testing.assert_array_equal(out.u, u_star)
        assert not out.relaxation.limited and out.relaxation.soft_violation == 0.0


def _one(value, lower=-np.inf, upper=np.inf):
    return Bounds(np.array([value]), np.array([lower]), np.array([upper]))


@pytest.mark.parametrize("bound", [1e3, 5.0, 1.0, 0.5, 1e-3, 0.0, -0.5, -1e3])
def test_within_is_relative_above_one_and_absolute_below(bound):
    t = 1e-6
    slack = t * max(1.0, abs(bound))
    assert within(_one(bound + 0.5 * slack, upper=bound), t)
    assert not within(_one(bound + 2.0 * slack, upper=bound), t)
    assert within(_one(bound - 0.5 * slack, lower=bound), t)
    assert not within(_one(bound - 2.0 * slack, lower=bound), t)
    assert within(_one(bound, lower=bound, upper=bound), 0.0)  # on the bound: met without any slack


def test_within_infinite_sides_always_hold_and_every_row_counts():
    assert within(_one(-1e300, upper=0.0), 1e-9) and within(_one(1e300, lower=0.0), 1e-9)
    assert within(Bounds(np.zeros(0), np.zeros(0), np.zeros(0)), 1e-9)
    rows = Bounds(np.array([0.5, 3.0]), np.array([0.0, 0.0]), np.array([1.0, 2.0]))
    assert not within(rows, 1e-3)  # the second row is 1 beyond its bound of 2: half its bound, not a tolerance
    assert within(rows, 0.6)


def test_limited_input_refuses_two_effort_providers_and_counting_a_hard_provider(tiago, tiago_base):
    _, dyn, _ = tiago_base
    limits = urdf_limits(tiago)
    standard = limit_rows(tiago, limits, dyn.constraints.base_from_wheels, dt_s=DT)
    with pytest.raises(InputError, match="at most one"):
        LimitedInput([*standard, EffortRows(limits)], n_nu=tiago.n_nu, ee_dims=3)

    class CountedHard(JointCap):
        level = Level.HARD
        counts_binding = True

    with pytest.raises(InputError, match="give way"):
        LimitedInput([*standard, CountedHard(JOINT, 1.0, tiago.n_nu)], n_nu=tiago.n_nu, ee_dims=3)
    hard = JointCap(JOINT, 1.0, tiago.n_nu)
    hard.level = Level.HARD  # hard but not counted: accepted, as the efforts are
    counted = GivenRows(None)  # counted but SOFT_LAST: accepted, as the clearances are
    law = LimitedInput([*standard, hard, counted], n_nu=tiago.n_nu, ee_dims=3, options=LimitOptions())
    assert law.rows[-2:] == (hard, counted)


def test_u_star_meeting_every_row_is_returned_by_limited_input_too(tiago, tiago_base, rng):
    """The same shortcut one level down: LimitedInput.apply with a state built here."""
    pref, dyn, base = tiago_base
    q, nu, coords, target = next(_cases(tiago, pref, base, rng, 1))
    out = base.compute(q, nu, target, coords)
    big_h = dyn.reduced_inertia(q)
    state = RowState(q, nu, coords, out.u, out.tau, lambda: big_h)
    rows = limit_rows(tiago, _loose_limits(tiago), dyn.constraints.base_from_wheels, dt_s=DT)
    law = LimitedInput([*rows, JointCap(JOINT, abs(out.u[JOINT]), tiago.n_nu)], n_nu=tiago.n_nu, ee_dims=3)
    u, tau, relaxation = law.apply(state, out.outputs.phi)  # on the cap's bound exactly: met
    assert u is out.u and tau is out.tau and not relaxation.limited
