import math

import numpy as np
import pytest

from mobman.control.gains import Gains
from mobman.control.whole_body import CoordinationGains, WholeBodyController
from mobman.core.dynamics import ReducedDynamics
from mobman.core.paper_coordinates import to_paper
from mobman.core.preferred import preferred_configuration
from mobman.description.paper_model import holonomic_combination
from mobman.description.parameters import PaperRobotParameters
from mobman.description.robots import paper_robot
from mobman.errors import InputError
from mobman.paths import PathSample, SplinePath
from mobman.sim.simulation import SimulationOptions, simulate_full_mode, simulate_paper_mode
from mobman.studies.interaction import errors_after, interaction_study
from mobman.studies.scenarios import run_named


@pytest.fixture(scope="module")
def circle_runs():
    return {name: run_named(name, "circle", "full") for name in ("paper", "tiago")}


@pytest.mark.parametrize("robot", ["paper", "tiago"])
def test_full_model_tracks_the_circle_to_well_below_a_millimetre(circle_runs, robot):
    res = circle_runs[robot]
    ee_rms, ee_max, pr_rms = errors_after(res, 2.0)
    assert ee_rms < 1e-3
    assert ee_max < 1e-3
    assert res.completed and len(res) == 10001


@pytest.mark.parametrize("robot", ["paper", "tiago"])
def test_manipulability_stays_above_90_percent_of_its_maximum_after_the_transient(circle_runs, robot):
    res = circle_runs[robot]
    w = res["manipulability"] / res.info.max_manipulability
    assert w[res.t >= 2.0].min() >= 0.9


def test_log_has_the_whole_body_fields(circle_runs):
    res = circle_runs["tiago"]
    n = len(res)
    for key, shape in {
        "ee": (n, 3),
        "ee_des": (n, 3),
        "q": (n, 16),
        "v": (n, 13),
        "nu": (n, 10),
        "tau": (n, 10),
        "pr": (n, 2),
        "y": (n, 5),
    }.items():
        assert res[key].shape == shape, key
    assert res.info.redundant is True and res.info.mode == "full"


def test_redundancy_resolution_leaves_the_outputs_untouched(tiago, rng):
    pref = preferred_configuration(tiago)
    dyn = ReducedDynamics(tiago, "full")
    ctrl = WholeBodyController(dyn, pref.reference_point_m, ee_dims=3, preferred_arm_q=pref.arm_q)
    coords = tiago.neutral_coordinates(arm=pref.arm_q + rng.normal(scale=0.2, size=tiago.n_arm))
    q = tiago.configuration(coords)
    nu = rng.normal(scale=0.3, size=tiago.n_nu)
    target = PathSample(pref.end_effector_m + 0.01, np.array([0.0, 0.3, 0.0]), np.zeros(3))
    out = ctrl.compute(q, nu, target, coords)
    # the null-space posture term must not change the output accelerations: Phi u + Phidot nu = v_cmd
    np.testing.assert_allclose(out.outputs.phi @ out.u + out.outputs.phi_dot_nu, out.v_cmd, atol=1e-9)
    # and it must act: the commanded nudot differs from the least-norm one
    ln, _, _ = ctrl.solver(out.outputs.phi, out.v_cmd - out.outputs.phi_dot_nu)
    assert np.linalg.norm(out.u - ln) > 1e-3


def test_full_compensation_beats_no_compensation_on_the_end_effector_error():
    rows = {r.compensation: r for r in interaction_study("tiago", "circle", duration_s=4.0)}
    assert rows["full"].failed_at_s is None
    assert rows["none"].failed_at_s is None
    factor = rows["none"].ee_rms_m / rows["full"].ee_rms_m
    assert factor > 100.0  # measured about 1e4-1e5 on this run
    assert rows["full"].ee_rms_m < min(rows["platform"].ee_rms_m, rows["arm"].ee_rms_m)


def test_paper_and_full_mode_move_the_platform_alike_when_the_arm_links_are_massless():
    """With (nearly) massless arm links the coupled plant is the seed's platform, and both modes (full mode
    with the seed's coordination, Pr's feedforward the end effector's acceleration) must
    drive it the same way. The path starts at rest so that the end effector tracks it exactly in
    full mode too. The modes differ only in how the held torques discretize their (identical)
    continuous closed loops, so the difference is O(dt): below 1e-4 m at 1 kHz and about 4x
    smaller at 4 kHz (measured: 6.5e-5 m and 1.6e-5 m)."""
    robot = paper_robot(PaperRobotParameters().replace(m1=1e-9, m2=1e-9))
    pref = preferred_configuration(robot)
    start = pref.reference_point_m
    path = SplinePath([0.0, 2.0], [start, start + np.array([-0.2, 0.4])])
    gaps = []
    for rate in (1000.0, 4000.0):
        opts = SimulationOptions(duration_s=2.0, control_rate_hz=rate)
        paper = simulate_paper_mode(robot, path, pref.reference_point_m, options=opts)
        full = simulate_full_mode(
            robot, path, pref.reference_point_m, preferred_arm_q=pref.arm_q, coordination="seed", options=opts
        )
        assert np.abs(paper["q_paper"][-1, :3] - paper["q_paper"][0, :3]).max() > 0.1  # the platform moved
        gaps.append(np.abs(full["q_paper"][:, :3] - paper["q_paper"][:, :3]).max())
    assert gaps[0] < 1e-4
    assert 3.0 < gaps[0] / gaps[1] < 5.0


def test_sixty_second_online_path_runs_without_constraint_drift_or_blow_up():
    res = run_named("paper", "online", "full", duration_s=60.0, log_every=50)
    assert res.completed and res.t[-1] == pytest.approx(60.0)
    c = res.info.platform_parameters.r / (2 * res.info.platform_parameters.b)
    robot = paper_robot()
    combo = np.array([holonomic_combination(c, to_paper(robot, z)) for z in res["coords"]])
    assert np.abs(combo - combo[0]).max() < 1e-10  # round-off over 60000 RK4 steps
    ee_rms, _, _ = errors_after(res, 2.0)
    assert ee_rms < 1e-3
    assert np.abs(res["tau"]).max() < 100.0


def test_bad_coordination_setups_are_refused(paper_robot):
    dyn_paper = ReducedDynamics(paper_robot, "paper")
    with pytest.raises(InputError, match="full model"):
        WholeBodyController(dyn_paper, (1.1, -0.5), ee_dims=2)
    dyn = ReducedDynamics(paper_robot, "full")
    with pytest.raises(InputError, match="compensation"):
        WholeBodyController(dyn, (1.1, -0.5), ee_dims=2, compensation="some")  # type: ignore[arg-type]
    with pytest.raises(InputError, match="posture_kp"):
        CoordinationGains(posture_kp=-1.0)
    with pytest.raises(InputError, match="paper mode"):
        run_named("tiago", "circle", "paper", duration_s=0.1)
    with pytest.raises(InputError, match="unknown path"):
        run_named("paper", "zigzag", "full", duration_s=0.1)
    assert math.isfinite(dyn.kinetic_energy(paper_robot.configuration(paper_robot.neutral_coordinates()), np.zeros(4)))


@pytest.mark.parametrize(
    "ee_gains",
    [Gains(100.0, 20.0), Gains((100.0, 50.0), (20.0, 14.0)), Gains(((100.0, 10.0), (10.0, 50.0)), 20.0)],
)
@pytest.mark.parametrize(("coordination", "feedforward"), [("arm_leads", 0.0), ("seed", 1.0)])
def test_commanded_acceleration_is_the_stacked_law_for_scalar_vector_and_matrix_gains(
    paper_robot, rng, ee_gains, coordination, feedforward
):
    """Diagonal gains take a float path, full matrices a NumPy path; both give a_e and a_r of the docstring,
    with Pr's feedforward f a_e of the coordination (f = 0: the arm leads; 1: as in the seed)."""
    dyn = ReducedDynamics(paper_robot, "full")
    gains = CoordinationGains(end_effector=ee_gains, reference_point=Gains(4.0, (4.0, 5.0)))
    ctrl = WholeBodyController(dyn, (0.8, -0.5), ee_dims=2, gains=gains, coordination=coordination)
    kp_e, kd_e = ee_gains.matrices(2)
    kp_r, kd_r = gains.reference_point.matrices(2)
    for _ in range(10):
        target = PathSample(*rng.normal(size=(3, 2)))
        y, yd = rng.normal(size=4), rng.normal(size=4)
        a_e = target.acceleration + kd_e @ (target.velocity - yd[:2]) + kp_e @ (target.position - y[:2])
        a_r = feedforward * a_e + kd_r @ (yd[:2] - yd[2:]) + kp_r @ (y[:2] - y[2:])
        got = ctrl._commanded_acceleration(target, y, yd)
        np.testing.assert_allclose(got, np.concatenate([a_e, a_r]), rtol=1e-13, atol=1e-12)


def test_an_unknown_coordination_or_limit_handling_is_refused(paper_robot):
    dyn = ReducedDynamics(paper_robot, "full")
    with pytest.raises(InputError, match="coordination must be one of"):
        WholeBodyController(dyn, (0.8, -0.5), ee_dims=2, coordination="rigid")
    pref = preferred_configuration(paper_robot)
    path = SplinePath([0.0, 1.0], [pref.reference_point_m, pref.reference_point_m + 0.1])
    with pytest.raises(InputError, match="limit_handling must be one of"):
        simulate_full_mode(paper_robot, path, pref.reference_point_m, preferred_arm_q=pref.arm_q, limit_handling="drop")


def test_an_orientation_task_with_more_rows_than_inputs_is_refused(paper_robot, panda_on_platform):
    """An orientation needs the spatial position; rows beyond the inputs are refused in one line (the paper robot's
    4 inputs against 3 + 2 + 3 rows), and the Panda's 9 inputs take the whole rotation's."""
    from mobman.control.whole_body import check_enough_inputs
    from mobman.core.orientation import OrientationTask
    from mobman.errors import InputError

    with pytest.raises(InputError, match="needs the spatial end-effector position"):
        WholeBodyController(ReducedDynamics(paper_robot, "full"), (0.8, 0.0), ee_dims=2,
                            orientation=OrientationTask("full"))  # fmt: skip
    with pytest.raises(InputError, match="has 4 inputs .* too few for the 5 position rows and the 3 orientation rows"):
        check_enough_inputs(paper_robot, 5, OrientationTask("full"))
    check_enough_inputs(panda_on_platform, 5, OrientationTask("full"))
    pref = preferred_configuration(panda_on_platform)
    law = WholeBodyController(ReducedDynamics(panda_on_platform, "full"), pref.reference_point_m, ee_dims=3,
                              preferred_arm_q=pref.arm_q, orientation=OrientationTask("full"))  # fmt: skip
    assert law.redundant  # 9 inputs, 8 rows
