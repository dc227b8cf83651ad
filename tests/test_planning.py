"""The platform's planner (mobman.planning): the plan's kinematics, its bounds, its schedule, and a run it leads."""

from __future__ import annotations

import math
import threading

import numpy as np
import pytest

from mobman.core.platform_plan import PlatformSample, platform_point, reference_point_motion, unicycle_step
from mobman.description.base_profile import tiago_base_profile
from mobman.description.obstacles import BoxObstacle, CylinderObstacle
from mobman.errors import InputError
from mobman.paths import CallbackPath, PathSample
from mobman.planning import MotionLimits, PlannerOptions, PlanResult, PlatformOcp, PlatformPlan, motion_limits
from mobman.planning.capsules import capsule_gaps, obstacle_rows
from mobman.planning.planner import PlatformPlanner
from mobman.sim.actuation import ActuationOptions
from mobman.studies.scenarios import build_named

pytest.importorskip("casadi")

TIAGO_LIMITS = MotionLimits((-0.2, 1.0), (-1.0, 1.0), (-2.09, 2.09), (-2.09, 2.09), 1.0, 0.2022)
PR_M = np.array([0.626, -0.077])


def test_reference_point_motion_is_the_derivative_of_pr_along_the_unicycle():
    """(P2): Pr's velocity and acceleration against central differences of Pr along (P1) with the inputs held.

    Step 1e-4 s: the differences' error is O(h^2) ~ 1e-8 of the rates; RK4's O(h^5) per step is far below it.
    """
    z, u, h = np.array([0.3, -0.2, 0.7, 0.4, -0.6]), np.array([0.5, 1.2]), 1e-4
    ahead, back = unicycle_step(z, u, h), _rewind(z, u, h)
    pr = [reference_point_motion(tuple(s[:3]), tuple(s[3:]), tuple(u), PR_M).position for s in (back, z, ahead)]
    now = reference_point_motion(tuple(z[:3]), tuple(z[3:]), tuple(u), PR_M)
    np.testing.assert_allclose(now.velocity, (pr[2] - pr[0]) / (2 * h), atol=1e-7)
    np.testing.assert_allclose(now.acceleration, (pr[2] - 2 * pr[1] + pr[0]) / h**2, atol=1e-4)


def _rewind(z, u, h):
    """The state h before ``z`` under inputs ``u``: (P1) integrated backwards (the rates of -t)."""
    flipped = z.copy()
    flipped[3:] = -z[3:]  # going back in time: the pose moves with -v, -omega, whose rates are +a, +alpha
    out = unicycle_step(flipped, u, h)
    out[3:] = -out[3:]
    return out


def test_tiago_profile_gives_the_plan_its_reverse_limit():
    limits = motion_limits(build_named("tiago", "line", "full", duration_s=0.01).robot, tiago_base_profile())
    assert limits.speed_m_s == (-0.2, 1.0)
    assert limits.acceleration_m_s2 == (-1.0, 1.0)
    assert limits.yaw_rate_rad_s == pytest.approx((-2.09, 2.09))
    assert limits.wheel_speed_m_s == pytest.approx(0.0985 * 10.152284264)


def test_a_capsule_holds_its_box_and_overshoots_its_long_face_as_documented():
    box = BoxObstacle((0.4, -0.3), (1.0, 0.2), 0.5, yaw_rad=0.3)
    row = obstacle_rows([box])
    c, s = math.cos(0.3), math.sin(0.3)
    for lx, ly in ((0.5, 0.1), (-0.5, 0.1), (0.5, -0.1), (-0.5, -0.1), (0.0, 0.1), (0.2, -0.1)):
        point = np.array((0.4 + c * lx - s * ly, -0.3 + s * lx + c * ly))
        assert capsule_gaps(row, point)[0] <= 1e-12  # corners and faces inside
    face = np.array((0.4 - s * 0.1, -0.3 + c * 0.1))  # the middle of a long face
    assert capsule_gaps(row, face)[0] == pytest.approx(-(math.sqrt(2.0) - 1.0) * 0.1, abs=1e-12)
    disc = obstacle_rows([CylinderObstacle((1.0, 2.0), 0.3, 0.5)])
    assert capsule_gaps(disc, np.array((1.0, 2.5)))[0] == pytest.approx(0.2, abs=1e-12)


def _ocp(**options):
    return PlatformOcp(PR_M, 0.2557, TIAGO_LIMITS, np.array([0.093, 0.014]), 0.685, PlannerOptions(**options))


def test_a_hand_backing_away_gets_a_plan_within_the_reverse_limit():
    """The hand runs backwards at 0.4 m/s, twice what TIAGo's base may reverse: every plan keeps v >= -0.2 m/s.

    Without the costs on reversing and on the heading the plan would follow the hand backwards: the bound binds.
    """
    ocp = _ocp(reverse_weight=0.0, heading_weight=0.0)
    o = ocp.options
    state = np.zeros(5)
    for t0 in (0.0, 0.05, 0.1):
        taus = t0 + o.dt_s * np.arange(o.nodes + 1)
        hand = np.column_stack((PR_M[0] - 0.4 * taus, np.full_like(taus, PR_M[1]), -np.ones_like(taus), 0 * taus))
        result = ocp.solve(t0, state, hand, np.zeros((0, 5)))
        assert result.plan is not None, result.status
        v, a = result.plan.states[:, 3], result.plan.controls[:, 0]
        assert v.min() >= -0.2 - 1e-6 and v.min() < -0.19  # it backs up as fast as it may, no faster
        assert a.min() >= -1.0 - 1e-6 and a.max() <= 1.0 + 1e-6
        state = result.plan.states[1]


def test_a_plan_keeps_its_margin_from_a_post_in_the_way():
    ocp = _ocp()
    o = ocp.options
    taus = o.dt_s * np.arange(o.nodes + 1)
    hand = np.column_stack((PR_M[0] + 0.3 * taus, np.full_like(taus, PR_M[1]), np.ones_like(taus), 0 * taus))
    post = obstacle_rows([CylinderObstacle((0.9, -0.05), 0.08, 1.0)])
    result = ocp.solve(0.0, np.zeros(5), hand, post)
    assert result.plan is not None and result.slack_m2[0] < 1e-6
    gaps = [capsule_gaps(post, xy)[0] - 0.2557 for xy in result.plan.platform_positions()]
    assert min(gaps) >= o.margin_m - 1e-4  # at the nodes: (P3) with its margin


def _decay_ratios(plan, rows, margin_m, r_fp=0.2557):
    """D_k / D_{k-1} of (P3) along ``plan`` for the one capsule of ``rows`` (D from the plan's own nodes)."""
    rho = rows[0, 4]
    reach = np.array([capsule_gaps(rows, xy)[0] + rho for xy in plan.platform_positions()])
    d = reach**2 - (rho + r_fp + margin_m) ** 2
    assert d.min() >= -1e-6
    return d[1:] / d[:-1]


def test_a_plan_closes_on_a_wall_no_faster_than_the_laws_barrier_lets_it():
    """The hand runs on over a low wall across its way: the platform's plan stops before it.

    With the law's footprint rate k = 4 1/s and dt = 0.2 s, gamma = 0.4: D shrinks by at most 40 % per node (P3),
    so the plan brakes early, as the law's row would make it. Without a law's rate (gamma = 1) the same plan closes
    faster than that: the bound is what holds it."""
    wall = obstacle_rows([BoxObstacle((1.3, -0.077), (0.1, 1.0), 0.3)])
    o = PlannerOptions()
    taus = o.dt_s * np.arange(o.nodes + 1)
    hand = np.column_stack((PR_M[0] + 0.3 * taus, np.full_like(taus, PR_M[1]), np.ones_like(taus), 0 * taus))
    ratios = {}
    for name, barrier in (("law", 4.0), ("none", None)):
        ocp = PlatformOcp(PR_M, 0.2557, TIAGO_LIMITS, np.array([0.093, 0.014]), 0.685, o, barrier=barrier)
        result = ocp.solve(0.0, np.zeros(5), hand, wall)
        assert result.plan is not None and result.slack_m2[0] < 1e-6, result.status
        ratios[name] = _decay_ratios(result.plan, wall, o.margin_m)
    gamma = 0.5 * o.dt_s * 4.0
    assert ratios["law"].min() >= 1.0 - gamma - 1e-6
    assert ratios["none"].min() < 1.0 - gamma - 0.05


def test_the_plan_keeps_the_hand_beyond_the_workspaces_inner_radius():
    """A hand standing 0.2 m ahead of the arm's base, Pr's pull on it made negligible: with rho_in = 0.35 m the plan
    backs the platform away until the hand is at least rho_in from C (within the reverse limit); without it the
    platform stays where it is."""
    centre = np.array([0.093, 0.014])
    hand_xy = centre + (0.2, 0.0)
    hand = np.tile([hand_xy[0], hand_xy[1], 0.0, 0.0], (PlannerOptions().nodes + 1, 1))
    far = {}
    for rho_in in (0.35, 0.0):
        options = PlannerOptions(track_weight=1e-6, heading_weight=0.0)
        ocp = PlatformOcp(PR_M, 0.2557, TIAGO_LIMITS, centre, 0.685, options, workspace_inner_radius_m=rho_in)
        result = ocp.solve(0.0, np.zeros(5), hand, np.zeros((0, 5)))
        assert result.plan is not None, result.status
        states = result.plan.states
        assert states[:, 3].min() >= -0.2 - 1e-6
        c = np.array([platform_point(state, centre) for state in states])
        far[rho_in] = np.linalg.norm(hand_xy - c, axis=1)
    assert far[0.35][-10:].min() >= 0.35 - 1e-3
    assert far[0.0].max() < 0.25


def test_the_tracks_beside_the_path_are_solved_when_the_warm_plan_takes_a_slack():
    """A hand 3 m ahead, beyond any reach in 6 s at the start: the warm plan takes a reach slack, so the tracks at
    -0.45 and +0.45 m are solved too, the cheapest kept; with a hand in reach none is by default, and with
    explore_every = 4 they take turns, one every second plan (each track every fourth plan)."""
    ocp = _ocp(explore_every=4)
    o = ocp.options
    far_hand = np.tile([PR_M[0] + 3.0, PR_M[1], 1.0, 0.0], (o.nodes + 1, 1))
    result = ocp.solve(0.0, np.zeros(5), far_hand, np.zeros((0, 5)))
    assert result.plan is not None and result.slack_m2[1] > 1e-4
    assert result.starts == 3 and result.start in ("cold", "-0.45 m", "+0.45 m")
    near_hand = np.tile([PR_M[0], PR_M[1], 0.0, 0.0], (o.nodes + 1, 1))
    ocp.reset()
    starts, tracks = [], []
    for k in range(1, 6):
        starts.append(ocp.solve(0.05 * k, np.zeros(5), near_hand, np.zeros((0, 5))).starts)
        tracks.append(sorted(name for name in ocp._warm if name != "warm"))
    assert starts == [1, 2, 1, 2, 1]
    assert tracks[1] == ["+0.45 m"] and tracks[3] == ["+0.45 m", "-0.45 m"]
    by_default = _ocp()  # explore_every None: the tracks only when the warm plan is not clean
    assert [by_default.solve(0.05 * k, np.zeros(5), near_hand, np.zeros((0, 5))).starts for k in range(1, 6)] == [1] * 5


def test_the_arms_workspace_has_its_inner_radius_a_share_of_the_preferred_reach():
    """rho_in = INNER_SHARE |hand - C| at TIAGo's preferred posture, C the first turning arm joint (arm_1), both by
    Pinocchio's forward kinematics here; rho_a is the sampled reach, beyond it."""
    import pinocchio as pin

    from mobman.planning.reach import INNER_SHARE, arm_workspace
    from mobman.studies.scenarios import whole_body_setup

    setup = whole_body_setup("tiago")
    robot, arm_q = setup.robot, setup.preferred.arm_q
    workspace = arm_workspace(robot, arm_q)
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, robot.configuration(robot.neutral_coordinates(arm=arm_q)))
    hand = data.oMf[robot.model.getFrameId(robot.end_effector_frame)].translation[:2]
    base = data.oMi[robot.model.getJointId("arm_1_joint")].translation[:2]
    np.testing.assert_allclose(workspace.centre_m, base, atol=1e-12)
    assert workspace.inner_radius_m == pytest.approx(INNER_SHARE * np.linalg.norm(hand - base), abs=1e-12)
    assert workspace.inner_radius_m < np.linalg.norm(hand - base) < workspace.radius_m


class _TimedOcp:
    """An OCP whose solves take the wall times it is given (and fail where it is told)."""

    def __init__(self, solve_s, fail=()):
        self.options = PlannerOptions()
        self._solve_s, self._fail, self.calls = list(solve_s), set(fail), 0

    def reset(self):
        self.calls = 0

    def solve(self, t0, state, hand, obstacles):
        k, self.calls = self.calls, self.calls + 1
        o = self.options
        if k in self._fail:
            return PlanResult(None, "failed", self._solve_s[k], (math.nan, math.nan), 3)
        states = np.tile(state, (o.nodes + 1, 1))
        states[:, 0] = k  # which plan: its x
        plan = PlatformPlan(t0, o.dt_s, states, np.zeros((o.nodes, 2)), PR_M)
        return PlanResult(plan, "ok", self._solve_s[k], (0.0, 0.5 if k == 3 else 0.0), 3)


def test_the_law_goes_on_with_the_last_plan_while_one_is_late_or_fails():
    path = CallbackPath(lambda t: (np.zeros(3), np.zeros(3), np.zeros(3)), dims=3, known_in_advance=True)
    ocp = _TimedOcp([0.01, 0.12] + [0.01] * 8, fail={2})
    planner = PlatformPlanner(ocp, path, np.zeros((0, 5)), np.eye(2))  # type: ignore[arg-type]
    now = PathSample(np.zeros(3), np.zeros(3), np.zeros(3))
    seen = {}
    for k in range(0, 401):
        t = k * 0.001
        sample = planner.reference(t, np.zeros(8), np.zeros(8), now)
        seen[k] = None if sample is None else round(float(sample.position[0] - PR_M[0]))
    planner.close()
    r = planner.record
    assert seen[49] is None and seen[50] == 0  # the first plan, taken up one period after it was asked for
    assert r.late == [False, True] + [False] * (len(r.late) - 2)
    assert seen[199] == 0 and seen[200] == 1  # plan 1 took 0.12 s: taken up at 0.05 + 3 periods, not at 0.10
    assert seen[250] == 1  # plan 2 failed: plan 1 stays
    assert seen[300] == 3  # plan 3 taken up on time
    assert r.failures == 1 and r.requested_s[:3] == pytest.approx([0.0, 0.05, 0.2])
    said = planner.line()  # what the run prints
    assert f"{len(r.solve_s)} plans" in said and "1 late, 1 failed" in said and "a clearance" not in said
    assert "from t = 0.25 s the plans could not keep the hand's reach (largest slack 0.5 m^2)" in said


class _HeldOcp(_TimedOcp):
    """An OCP whose first solve ends only when the test lets it (``release``)."""

    def __init__(self):
        super().__init__([0.01] * 20)
        self.release = threading.Event()

    def solve(self, t0, state, hand, obstacles):
        if self.calls == 0:
            self.release.wait(timeout=60.0)
        return super().solve(t0, state, hand, obstacles)


def test_on_a_robot_the_law_never_waits_for_a_plan():
    """``waits`` False (a robot's time goes on): a solve not ended at its period is looked for again each period,
    its plan taken up at the first period after it ended and recorded late; the law meanwhile has none."""
    path = CallbackPath(lambda t: (np.zeros(3), np.zeros(3), np.zeros(3)), dims=3, known_in_advance=True)
    ocp = _HeldOcp()
    planner = PlatformPlanner(ocp, path, np.zeros((0, 5)), np.eye(2), waits=False)  # type: ignore[arg-type]
    now = PathSample(np.zeros(3), np.zeros(3), np.zeros(3))
    for k in range(200):  # 0.2 s, four planner periods, the first solve held all along: no period waited for it
        assert planner.reference(k * 0.001, np.zeros(8), np.zeros(8), now) is None
    ocp.release.set()
    planner._pending.result(timeout=60.0)  # the solve has ended (in the planner's thread)
    sample = planner.reference(0.2, np.zeros(8), np.zeros(8), now)
    assert sample is not None and round(float(sample.position[0] - PR_M[0])) == 0  # plan 0, taken up now
    planner.close()
    r = planner.record
    assert r.late[0] and r.adopted_s[0] == pytest.approx(0.2) and r.requested_s[0] == 0.0


def test_the_planner_is_refused_where_no_limited_law_can_follow_it():
    with pytest.raises(InputError, match="planner leads a limited law"):
        build_named("tiago", "line", "full", duration_s=0.1, planner=PlannerOptions())
    with pytest.raises(InputError, match="horizon_s"):
        PlannerOptions(horizon_s=-1.0)


def test_through_the_velocity_interface_pr_is_commanded_along_the_plan():
    """(P6): with nothing binding, the command's Pr rows are p' + K_r (p - y_r), to rounding (Phi nu_cmd, 1e-12 m/s
    for entries of order 1 and a well-conditioned Phi), where the law alone commands its own v_r; the end effector's
    rows are the law's either way. (The shift was once dropped in every period where no row bound.)"""
    sim = build_named("tiago", "line", "full", duration_s=0.1, limits="urdf", planner=PlannerOptions(),
                      actuation=ActuationOptions(mode="velocity"))  # fmt: skip
    law = sim.drive.law
    assert type(law).__name__ == "LimitedVelocityLaw"  # the compiled velocity law takes no plan
    coords = sim.initial_state[: sim.robot.nv]
    q, nu = sim.robot.configuration(coords), np.zeros(sim.robot.n_nu)
    p = np.array((0.626, -0.077, 0.5908))
    target = PathSample(p, np.array((0.0, 0.05, 0.0)), np.zeros(3))
    plan = PlatformSample(np.array((0.64, -0.07)), np.array((0.02, 0.01)), np.zeros(2))

    def settled(sample):  # the same state until the command's rate rows, from rest, no longer bind
        law.reset()
        for _ in range(400):
            cmd = law.compute(q, nu, sample, coords)
        assert not cmd.relaxation.limited
        return cmd

    alone, led = settled(target), settled(target._replace(platform=plan))
    phi, y = led.outputs.phi, led.outputs.y
    k_r = law.law.gains.reference_point_per_s
    np.testing.assert_allclose((phi @ led.nu_cmd)[3:5], plan.velocity + k_r * (plan.position - y[3:5]), atol=1e-12)
    np.testing.assert_allclose((phi @ led.nu_cmd)[:3], (phi @ alone.nu_cmd)[:3], atol=1e-12)
    assert np.abs((phi @ alone.nu_cmd)[3:5] - (phi @ led.nu_cmd)[3:5]).max() > 1e-3


def _backing_run(planner):
    """The run of a hand backing away at 0.4 m/s for 2 s, led by the planner or not; its simulation and result."""
    backwards = CallbackPath(
        lambda t: (np.array((0.626 - 0.4 * t, -0.077, 0.5908)), np.array((-0.4, 0.0, 0.0)), np.zeros(3)),
        dims=3,
        known_in_advance=True,
    )
    actuation = ActuationOptions(base_profile=tiago_base_profile()) if planner else None
    limits = "urdf" if planner else None
    sim = build_named(
        "tiago", "line", "full", duration_s=2.0, path=backwards, limits=limits, actuation=actuation,
        planner=PlannerOptions() if planner else None, backend="python",
    )  # fmt: skip
    return sim, sim.run()


def test_a_run_led_by_the_planner_backs_up_no_faster_than_the_profile_where_the_law_alone_does():
    """The hand backs away at 0.4 m/s: the law alone reverses the platform at about that; led by the plan, within
    TIAGo's 0.2 m/s (1 mm/s for the law's tracking of the plan).

    The log's plan age is that of the plan the record says was in use: the last one taken up (which plans are late
    depends on this machine's speed, what the log says of them does not).
    """
    alone = _backing_run(planner=False)[1]
    assert alone["v_p0"].min() < -0.3
    sim, led = _backing_run(planner=True)
    assert led["v_p0"].min() >= -0.2 - 1e-3
    record = sim.planner.record
    taken = [(a, r) for a, r in zip(record.adopted_s, record.requested_s) if np.isfinite(a)]
    assert taken and np.isfinite(led["pr_plan"][-1]).all()
    for t, age in zip(led.t, led["plan_age_s"]):
        in_use = [r for a, r in taken if a <= t + 1e-12]
        assert (np.isnan(age) and not in_use) or age == pytest.approx(t - in_use[-1], abs=1e-9)
