"""Clearances as rows of the limited law's QP (mobman.control.clearance, mobman.control.constrained)."""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest

from mobman.control.clearance import ClearanceOptions, barrier_rows, braking_distance_m, with_braking_influence
from mobman.control.constrained import LimitedInput, limit_rows
from mobman.control.rows.base import RowState
from mobman.core.distances import Clearances, PairClearance
from mobman.core.dynamics import ReducedDynamics
from mobman.description.base_profile import tiago_base_profile
from mobman.description.limits import no_limits
from mobman.description.obstacles import BoxObstacle, World, load_world
from mobman.errors import InputError, PathBlockedWarning
from mobman.sim.actuation import ActuationOptions
from mobman.sim.metrics import clearance_check
from mobman.studies.avoidance import CYLINDER_WORLD, MEASURED_INFLUENCE_M
from mobman.studies.scenarios import run_named
from tests.conftest import GivenRows

ROOT = Path(__file__).resolve().parents[1]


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
        ({"influence_m": 0.04}, "must exceed margin_m"),
        ({"arm_influence_m": 0.01, "self_margin_m": 0.02}, "must exceed both margins"),
        ({"self_collision": 1}, "self_collision"),
        ({"detour": "yes"}, "detour"),
        ({"vertex_band_m": -0.02}, "vertex_band_m"),
        ({"vertex_band_m": float("nan")}, "vertex_band_m"),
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
    rows = barrier_rows(Clearances.from_pairs(pairs, 0, s.shape[0]), s, nu, options)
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
    rows = limit_rows(tiago, no_limits(tiago), dyn.constraints.base_from_wheels, dt_s=1e-3)
    rng = np.random.default_rng(5)
    q = tiago.configuration(tiago.neutral_coordinates())
    nu = np.zeros(tiago.n_nu)
    phi = rng.normal(size=(5, tiago.n_nu))
    u_star = rng.normal(size=tiago.n_nu)
    big_h, bias = dyn.inertia_and_bias(q, nu)
    tau_star = big_h @ u_star + bias
    row = rng.normal(size=(1, tiago.n_nu))
    from mobman.control.clearance import ClearanceRows

    state = RowState(q, nu, tiago.neutral_coordinates(), u_star, tau_star, lambda: big_h)
    met = ClearanceRows(row, np.array([row[0] @ u_star - 1.0]), np.array([0.1]), (("a", "b"),))
    limited = LimitedInput([*rows, GivenRows(met)], n_nu=tiago.n_nu, ee_dims=3)
    u, tau, relaxation = limited.apply(state, phi)
    assert u is u_star and tau is tau_star and not relaxation.limited and relaxation.clearance_rows == 0
    broken = ClearanceRows(row, np.array([row[0] @ u_star + 1.0]), np.array([0.0]), (("a", "b"),))
    limited = LimitedInput([*rows, GivenRows(broken)], n_nu=tiago.n_nu, ee_dims=3)
    u, tau, relaxation = limited.apply(state, phi)
    assert row[0] @ u == pytest.approx(broken.lower[0], abs=1e-8)
    assert relaxation.limited and relaxation.clearance_rows == 1
    assert tau == pytest.approx(big_h @ u + bias, abs=1e-9)


def _circle_with_cylinder(**clearance):
    """The issue's scenario: TIAGo under its URDF limits on the circle at 0.3 m/s, a cylinder on the platform's
    nominal path near t = 7.5 s (examples/world_cylinder.json), 10 s; with the warnings it raised."""
    from mobman.description.obstacles import load_world

    world = load_world("examples/world_cylinder.json")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        res = run_named(
            "tiago", "circle", "full", speed_m_s=0.3, limits="urdf", world=world, duration_s=10.0,
            clearance=ClearanceOptions(**clearance),
        )  # fmt: skip
    return res, world, [w for w in caught if issubclass(w.category, PathBlockedWarning)]


def _ee_rms_after_2_s_m(res) -> float:
    keep = res.t >= 2.0
    return float(np.sqrt(np.mean(np.sum((res["ee"][keep] - res["ee_des"][keep]) ** 2, axis=1))))


def test_tiago_goes_round_the_cylinder_and_keeps_its_path():
    """The detour of Pr's target (C2, C3) sends the platform round the cylinder outside the end effector's circle:
    the footprint (TIAGo's base collision geometry) stays beyond the margin for the whole run, the arm and the self
    pairs stay apart, and the end effector keeps its path within 2 mm RMS after 2 s, the arm absorbing the distance
    between the end effector and Pr. Without avoidance the platform drives through the cylinder (-0.349 m)."""
    res, world, blocked = _circle_with_cylinder()
    check = clearance_check(res, world, every=1, influence_m=1.0)
    assert check.platform_m >= 0.05
    assert check.arm_m > 0.0 and check.self_m > 0.0
    assert _ee_rms_after_2_s_m(res) < 2e-3
    assert res["detour_m"].max() > 0.3 and not blocked
    assert res.info.avoidance is True and res.info.clearance.detour is True


def test_without_the_detour_the_barrier_stops_the_platform_at_the_margin():
    """The rows alone (detour=False): every period's row is met, so the footprint stops at the 0.05 m margin
    (between periods d drifts by O(dt^2), below 1e-5 m here); the end effector moves on, the arm runs out of reach
    and the run says so (PathBlockedWarning)."""
    res, world, blocked = _circle_with_cylinder(detour=False)
    check = clearance_check(res, world, every=1)
    assert 0.05 - 1e-5 <= check.platform_m < 0.051
    assert check.arm_m > 0.0 and check.self_m > 0.0
    assert len(blocked) == 1 and _ee_rms_after_2_s_m(res) > 0.05
    assert not res["detour_m"].any()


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
    the margin, and the run warns once (PathBlockedWarning) with the first time.

    The hand is a convex hull; pressed by the path, the redundant arm turns it, and its nearest vertex keeps
    changing. Each vertex within 0.02 m of the hand's distance has a row of its own (ClearanceOptions.vertex_band_m),
    so the one that becomes the nearest is already held: the hand stays at the margin to 2e-5 m (the rows hold at
    each period; the torques held over a period let d drift by O(dt^2); measured 11 um under the 0.05 m). With the
    pair's row alone it ended 10.6 mm from the box (vertex_band_m=None, below)."""
    wall = World((BoxObstacle((0.63, 1.05), (0.8, 0.1), 1.2),))  # 1 m ahead of the end effector's start, along +Y
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        res = run_named("tiago", "line", "full", speed_m_s=0.3, limits="urdf", world=wall, duration_s=5.0)
    blocked = [w for w in caught if issubclass(w.category, PathBlockedWarning)]
    assert len(blocked) == 1 and "gave way to the clearances" in str(blocked[0].message)
    check = clearance_check(res, wall, every=1)
    assert check.arm_m >= 0.05 - 2e-5
    assert check.platform_m >= 0.05 - 1e-5
    err = np.linalg.norm(res["ee"][-1] - res["ee_des"][-1])
    assert err > 0.1  # the end effector did not follow its path through the box
    assert res.info.clearance.vertex_band_m == 0.02
    with pytest.warns(PathBlockedWarning):
        pair_only = run_named(
            "tiago", "line", "full", speed_m_s=0.3, limits="urdf", world=wall, duration_s=5.0,
            clearance=ClearanceOptions(vertex_band_m=None),
        )  # fmt: skip
    assert clearance_check(pair_only, wall, every=1).arm_m < 0.03  # the nearest vertex changes under the pair's row


def test_the_velocity_interface_keeps_the_clearances_too():
    """TIAGo's circle past the cylinder through the velocity interface (exact plant): the platform swings round the
    cylinder as the torque law's does (351.2 mm from it, 351.1 mm torque), the arm 66.0 mm from it (margin 50 mm),
    every clearance above its margin, and the end effector stays on its path (0.19 mm RMS after 2 s measured; 5 mm
    asserted): the rows count the drives' lag and brake within the joints' command accelerations, wheels included."""
    world = load_world(CYLINDER_WORLD)
    res = run_named("tiago", "circle", "full", speed_m_s=0.3, limits="urdf", duration_s=10.0, world=world,
                    actuation=ActuationOptions(mode="velocity"))  # fmt: skip
    late = res.t >= 2.0
    assert np.sqrt(np.mean(np.sum((res["ee"] - res["ee_des"])[late] ** 2, axis=1))) < 5e-3
    check = clearance_check(res, world, every=1, influence_m=MEASURED_INFLUENCE_M)
    margin = ClearanceOptions().margin_m
    assert check.platform_m > margin and check.arm_m > margin
    assert res["detour_m"].max() > 0.5 and res.info.avoidance  # Pr's target went round the obstacle
    assert res.info.backends.distances in ("native", "python")  # the record names who computed the clearances


def test_the_footprint_influence_covers_the_distance_to_brake_from_top_speed():
    """(C5) in closed form: d_m + w T + w^2 / (2 a); a larger given influence is kept."""
    options = ClearanceOptions()  # margin 0.05 m, influence 0.3 m
    wider = with_braking_influence(options, 1.0, 1.0, 0.1)
    assert wider.influence_m == pytest.approx(0.05 + 0.1 + 0.5, abs=1e-15)
    assert with_braking_influence(options, 0.3, 1.0) is options  # 0.095 m: within 0.3 m already
    with pytest.raises(InputError, match="deceleration_m_s2"):
        with_braking_influence(options, 1.0, 0.0)


def test_through_the_velocity_interface_with_a_base_profile_the_gate_is_not_run_into():
    """TIAGo's gate through the velocity interface under its base profile (1 m/s^2), the detour leading.

    With the rows met at the footprint's default 0.3 m the platform, at 0.83 m/s, ran 21 mm into a post (its profile
    cannot brake it in time); with the influence of (C5), 0.65 m here (a 0.1 s drive lag), it keeps the margin (54.1 mm
    measured). 9 s: the posts are passed by 8.7 s.
    """
    world = load_world(str(ROOT / "examples" / "world_gate.json"))
    actuation = ActuationOptions(mode="velocity", base_profile=tiago_base_profile(), command_period=10)
    with pytest.warns(PathBlockedWarning):  # the hand's task gives way near the posts: the run says so
        res = run_named("tiago", "line", "full", limits="urdf", duration_s=9.0, world=world, actuation=actuation)
    assert res.info.clearance.influence_m > 0.5  # the record says which influence the rows had
    check = clearance_check(res, world, every=1, influence_m=MEASURED_INFLUENCE_M)
    assert check.platform_m > ClearanceOptions().margin_m - 1e-3  # the barrier's discrete-time overshoot: < 1 mm
