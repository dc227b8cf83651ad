"""Clearances as rows of the limited law's QP (mobman.control.clearance, mobman.control.constrained)."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from mobman.control.clearance import ClearanceOptions, barrier_rows, braking_distance_m
from mobman.control.constrained import LimitedInput
from mobman.core.distances import Clearances, PairClearance
from mobman.core.dynamics import ReducedDynamics
from mobman.description.limits import no_limits
from mobman.description.obstacles import BoxObstacle, World
from mobman.errors import InputError, PathBlockedWarning
from mobman.sim.actuation import ActuationOptions
from mobman.sim.metrics import clearance_check
from mobman.studies.scenarios import run_named


def _pair(kind: str, d: float, jacobian: np.ndarray, drift: float) -> PairClearance:
    z = np.zeros(3)
    return PairClearance(kind, "a", "b", d, z, z, np.array([1.0, 0.0, 0.0]), jacobian, drift)


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"margin_m": -0.01}, "margin_m"),
        ({"self_margin_m": float("nan")}, "self_margin_m"),
        ({"barrier_rate": 0.0}, "barrier_rate"),
        ({"arm_barrier_rate": -1.0}, "arm_barrier_rate"),
        ({"influence_m": 0.04}, "must exceed both margins"),
        ({"self_collision": 1}, "self_collision"),
    ],
)
def test_clearance_options_refuse_bad_values(kwargs, message):
    with pytest.raises(InputError, match=message):
        ClearanceOptions(**kwargs)


def test_barrier_rows_are_the_critically_damped_bound(tiago):
    """(C1) written out for two pairs by hand: lower = -c - 2 k J_d S nu - k^2 (d - d_m), with the self margin and
    the arm's rate for the self pair, the obstacle margin and the footprint's rate for the other."""
    dyn = ReducedDynamics(tiago, "full")
    s = dyn.S
    rng = np.random.default_rng(3)
    jac = rng.normal(size=(2, tiago.nv))
    nu = rng.normal(size=tiago.n_nu)
    options = ClearanceOptions(margin_m=0.05, self_margin_m=0.01, barrier_rate=3.0, arm_barrier_rate=5.0)
    pairs = (_pair("footprint", 0.2, jac[0], 0.4), _pair("self", 0.03, jac[1], -0.1))
    rows = barrier_rows(Clearances(pairs, 0), s, nu, options)
    assert np.allclose(rows.matrix, jac @ s, rtol=0, atol=1e-15)
    rate = jac @ s @ nu
    expected = [-0.4 - 6.0 * rate[0] - 9.0 * (0.2 - 0.05), 0.1 - 10.0 * rate[1] - 25.0 * (0.03 - 0.01)]
    assert rows.lower == pytest.approx(expected, abs=1e-12)
    assert rows.headroom_m == pytest.approx([0.15, 0.02], abs=1e-15)
    assert braking_distance_m(-0.3, 4.0) == pytest.approx(0.15)


def test_the_qp_meets_a_violated_clearance_row_and_leaves_a_met_one_alone(tiago):
    """With no joint limits at all (no_limits), a row that u* meets returns u* itself; a row that u* breaks is met
    with equality by the QP's input, which moves u* no more than the row needs in the objective's metric."""
    dyn = ReducedDynamics(tiago, "full")
    limited = LimitedInput(tiago, no_limits(tiago), dyn.constraints.base_from_wheels, dt_s=1e-3, ee_dims=3)
    rng = np.random.default_rng(5)
    q = tiago.configuration(tiago.neutral_coordinates())
    nu = np.zeros(tiago.n_nu)
    phi = rng.normal(size=(5, tiago.n_nu))
    u_star = rng.normal(size=tiago.n_nu)
    big_h, bias = dyn.inertia_and_bias(q, nu)
    tau_star = big_h @ u_star + bias
    row = rng.normal(size=(1, tiago.n_nu))
    from mobman.control.clearance import ClearanceRows

    met = ClearanceRows(row, np.array([row[0] @ u_star - 1.0]), np.array([0.1]), (("a", "b"),))
    u, tau, relaxation = limited.apply(u_star, tau_star, phi, nu, q[:3], lambda: big_h, met)
    assert u is u_star and tau is tau_star and not relaxation.limited and relaxation.clearance_rows == 0
    broken = ClearanceRows(row, np.array([row[0] @ u_star + 1.0]), np.array([0.0]), (("a", "b"),))
    u, tau, relaxation = limited.apply(u_star, tau_star, phi, nu, q[:3], lambda: big_h, broken)
    assert row[0] @ u == pytest.approx(broken.lower[0], abs=1e-8)
    assert relaxation.limited and relaxation.clearance_rows == 1
    assert tau == pytest.approx(big_h @ u + bias, abs=1e-9)


@pytest.fixture(scope="module")
def tiago_circle_cylinder():
    """The issue's scenario: TIAGo under its URDF limits on the circle at 0.3 m/s, a cylinder on the platform's
    nominal path near t = 7.5 s (examples/world_cylinder.json)."""
    from mobman.description.obstacles import load_world

    world = load_world("examples/world_cylinder.json")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        res = run_named("tiago", "circle", "full", speed_m_s=0.3, limits="urdf", world=world, duration_s=10.0)
    return res, world, caught


def test_tiagos_platform_keeps_the_margin_to_the_cylinder(tiago_circle_cylinder):
    """The barrier keeps the footprint (TIAGo's base collision geometry) at the 0.05 m margin: every period's row
    is met, and between periods d drifts by O(dt^2) (below 1e-5 m here); the arm and the self pairs stay apart.
    Without avoidance the platform drives through the cylinder (platform clearance -0.349 m)."""
    res, world, _ = tiago_circle_cylinder
    check = clearance_check(res, world, every=1)
    assert check.platform_m >= 0.05 - 1e-5
    assert check.platform_m < 0.06  # the row bound: the platform was stopped at the margin
    assert check.arm_m > 0.0 and check.self_m > 0.0
    assert res.metadata["avoidance"] is True and res.metadata["clearance"]["margin_m"] == 0.05


def test_a_world_without_obstacles_gives_the_limits_only_run():
    """TIAGo on the figure-eight at 1 m/s, where the URDF limits bind: the avoiding law with an empty world (its
    self pairs are rows) gives the limits-only law's run to 1e-9."""
    kw = dict(speed_m_s=1.0, limits="urdf", duration_s=2.0)
    plain = run_named("tiago", "figure8", "full", **kw)
    empty = run_named("tiago", "figure8", "full", world=World(()), **kw)
    assert plain["limited"].any()
    for key in ("coords", "nu", "tau", "ee"):
        assert np.abs(plain[key] - empty[key]).max() <= 1e-9, key


def test_a_path_into_an_obstacle_relaxes_the_end_effector_and_stops_the_arm_at_the_margin():
    """A tall box across TIAGo's end-effector line: the arm's rows relax the end-effector task, the arm stops at
    the margin, and the run warns once (PathBlockedWarning) with the first time."""
    wall = World((BoxObstacle((0.63, 1.05), (0.8, 0.1), 1.2),))  # 1 m ahead of the end effector's start, along +Y
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        res = run_named("tiago", "line", "full", speed_m_s=0.3, limits="urdf", world=wall, duration_s=5.0)
    blocked = [w for w in caught if issubclass(w.category, PathBlockedWarning)]
    assert len(blocked) == 1 and "gave way to the clearances" in str(blocked[0].message)
    check = clearance_check(res, wall, every=1)
    assert check.arm_m > 0.0
    assert check.platform_m >= 0.05 - 1e-5
    err = np.linalg.norm(res["ee"][-1] - res["ee_des"][-1])
    assert err > 0.1  # the end effector did not follow its path through the box


def test_avoidance_refuses_the_velocity_interface():
    with pytest.raises(InputError, match="torque interface"):
        run_named(
            "tiago", "circle", "full", duration_s=0.1, world=World(()), actuation=ActuationOptions(mode="velocity")
        )
