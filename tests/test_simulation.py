import dataclasses
import math
import warnings

import numpy as np
import pytest

from mobman.errors import (
    InputError,
    MobmanError,
    NearSingularWarning,
    ReachError,
    SimulationError,
    SingularityError,
)
from mobman.paths import CallbackPath, LinePath
from mobman.sim.results import SimulationResult
from mobman.sim.runner import NEAR_SINGULAR_SHARE, near_singular_message
from mobman.sim.simulation import SimulationOptions, simulate_paper_mode
from mobman.studies.scenarios import CASE_I, run_paper_case

PR = (1.1, -0.5)


def _line(angle_deg=90.0, speed=0.5):
    return LinePath(PR, math.radians(angle_deg), speed)


@pytest.mark.parametrize(
    "field, value",
    [
        ("control_rate_hz", 0.0),
        ("control_rate_hz", -10.0),
        ("duration_s", 0.0),
        ("duration_s", float("nan")),
        ("substeps", 0),
        ("log_every", 1.5),
    ],
)
def test_bad_options_are_refused(field, value):
    with pytest.raises(InputError, match=field):
        SimulationOptions(**{field: value})


def test_singular_reference_point_is_refused_before_running(paper_robot):
    with pytest.raises(SingularityError, match="axle line"):
        simulate_paper_mode(paper_robot, _line(), (0.0, -0.5))


@pytest.mark.parametrize(
    "function, message",
    [
        (lambda t: (np.array([np.nan, 0.0]), np.zeros(2), np.zeros(2)), "not finite"),
        (lambda t: (np.zeros(3), np.zeros(2), np.zeros(2)), "shape"),
        (lambda t: (np.zeros(2), np.zeros(2)), "must return"),
    ],
)
def test_bad_path_callbacks_are_refused_with_the_time(paper_robot, function, message):
    with pytest.raises(MobmanError, match=message):
        simulate_paper_mode(paper_robot, CallbackPath(function), PR, options=SimulationOptions(duration_s=0.1))


def test_a_path_that_turns_bad_mid_run_keeps_the_partial_log(paper_robot):
    def target(t):
        p = np.array([1.1, -0.5 + 0.5 * t])
        return (p if t < 0.05 else p * np.nan), np.array([0.0, 0.5]), np.zeros(2)

    with pytest.raises(SimulationError, match=r"t = 0.05") as info:
        simulate_paper_mode(paper_robot, CallbackPath(target), PR, options=SimulationOptions(duration_s=0.2))
    part = info.value.partial_result
    assert part is not None and not part.completed
    assert len(part) == 50 and part.t[-1] == pytest.approx(0.049)
    assert info.value.time_s == pytest.approx(0.05)


def test_target_out_of_reach_reports_time_and_distance_and_keeps_the_log(paper_robot, tmp_path):
    # 3 m/s is more than the platform's loop can follow with Kp = Kd = 4 before the error exceeds the arm
    with pytest.raises(ReachError, match=r"out of the arm's reach at t = .* m too far") as info:
        simulate_paper_mode(paper_robot, _line(speed=3.0), PR, options=SimulationOptions(duration_s=3.0))
    err = info.value
    assert err.distance_m > err.reach_m[1] == pytest.approx(1.0)
    assert 0.0 < err.time_s < 3.0
    part = err.partial_result
    assert len(part) > 10 and part.t[-1] < err.time_s
    saved = part.save(tmp_path, "partial")
    assert saved.npz.is_file() and saved.json.is_file()


def test_rk4_error_is_far_below_the_tracking_tolerance(paper_robot):
    """Halving the RK4 step four times over changes the final state by < 1e-9 m: the integration error
    of 1 step per millisecond is negligible next to the 1e-3 m tracking requirement."""
    ends = []
    for substeps in (1, 16):
        res = simulate_paper_mode(
            paper_robot, _line(), PR, options=SimulationOptions(duration_s=2.0, substeps=substeps)
        )
        ends.append(res["q_paper"][-1])
    assert 0.0 < np.abs(ends[0] - ends[1]).max() < 1e-9  # > 0: the substeps were taken


def test_decimated_logs_keep_every_nth_sample_and_the_last(paper_robot):
    res = simulate_paper_mode(paper_robot, _line(), PR, options=SimulationOptions(duration_s=1.0, log_every=30))
    assert len(res) == 1000 // 30 + 2
    assert res.t[-1] == pytest.approx(1.0) and res.t[1] == pytest.approx(0.03)


def test_same_inputs_give_bitwise_identical_logs(paper_robot):
    opts = SimulationOptions(duration_s=0.5)
    a = simulate_paper_mode(paper_robot, _line(), PR, options=opts)
    b = simulate_paper_mode(paper_robot, _line(), PR, options=opts)
    for key in a.log:
        assert np.array_equal(a[key], b[key]), key


def test_save_and_load_round_trip(tmp_path):
    res = run_paper_case(CASE_I.__class__("short", "short", 90.0, duration_s=0.2))
    saved = res.save(tmp_path, "short")
    back = type(res).load(saved.npz)
    assert back.completed and back.info.label.case == "short"
    assert back.info == res.info  # the record comes back equal
    for key in res.log:
        np.testing.assert_array_equal(back[key], res[key])


def test_unwritable_output_is_a_clear_error(tmp_path):
    res = run_paper_case(CASE_I.__class__("short", "short", 90.0, duration_s=0.05))
    blocker = tmp_path / "file"
    blocker.write_text("x")
    with pytest.raises(MobmanError, match="cannot write results"):
        res.save(blocker / "sub", "x")


def test_a_diverging_simulation_stops_at_the_first_non_finite_state_and_keeps_the_log(paper_robot):
    from mobman.control.gains import Gains
    from mobman.control.whole_body import CoordinationGains
    from mobman.core.preferred import preferred_configuration
    from mobman.sim.simulation import simulate_full_mode

    pref = preferred_configuration(paper_robot)
    # gains far beyond what a 1 ms sample can stabilise: the sampled loop blows up
    gains = CoordinationGains(end_effector=Gains(kp=1e9, kd=1e6))
    with pytest.raises(SimulationError, match=r"diverged at t = .* s: .* was ") as info:
        with np.errstate(all="ignore"):
            simulate_full_mode(
                paper_robot,
                _line(),
                pref.reference_point_m,
                preferred_arm_q=pref.arm_q,
                gains=gains,
                options=SimulationOptions(duration_s=2.0),
            )
    part = info.value.partial_result
    assert 0 < info.value.time_s < 2.0
    assert len(part) > 0 and part.t[-1] < info.value.time_s
    for key in ("q", "nu", "tau"):
        assert np.all(np.isfinite(part[key])), key


def test_an_arm_singularity_during_a_run_is_damped_and_reported(paper_robot):
    from mobman.core.preferred import preferred_configuration
    from mobman.sim.simulation import simulate_full_mode

    pref = preferred_configuration(paper_robot)
    stretched = paper_robot.neutral_coordinates(arm=(0.0, 1e-9))  # elbow straight: J_arm singular
    with pytest.warns(NearSingularWarning, match="so the arm was near a singular posture"):
        res = simulate_full_mode(
            paper_robot,
            LinePath((1.6, 0.0), 0.0, 0.1),
            pref.reference_point_m,
            preferred_arm_q=pref.arm_q,
            initial_coords=stretched,
            options=SimulationOptions(duration_s=0.5),
        )
    assert res.info.outcome.near_singular_samples > 0
    assert res.info.outcome.first_near_singular_time_s == 0.0
    for key in ("q", "nu", "tau", "ee"):
        assert np.all(np.isfinite(res[key])), key


@pytest.mark.parametrize(
    "coords, message",
    [(np.full(7, np.nan), "finite"), (np.zeros(5), r"shape \(7,\)"), ([0.0] * 6 + [np.inf], "finite")],
)
def test_bad_initial_states_are_refused(paper_robot, coords, message):
    with pytest.raises(InputError, match=message):
        simulate_paper_mode(paper_robot, _line(), PR, initial_coords=coords, options=SimulationOptions(duration_s=0.1))


def test_bad_reference_points_are_refused(paper_robot):
    with pytest.raises(InputError, match="finite"):
        simulate_paper_mode(paper_robot, _line(), (np.nan, 0.0))
    with pytest.raises(InputError, match="shape"):
        simulate_paper_mode(paper_robot, _line(), (1.0, 0.0, 0.0))


def test_a_built_simulation_can_be_inspected_and_run_twice_alike(paper_robot):
    from mobman.paths import LinePath
    from mobman.sim.simulation import build_full_mode, build_paper_mode
    from mobman.studies.scenarios import preferred_reference_point

    pr = preferred_reference_point(paper_robot)
    path = LinePath(tuple(pr), np.pi / 2, 0.5)
    opts = SimulationOptions(duration_s=0.2)
    sim = build_paper_mode(paper_robot, path, pr, options=opts)
    assert sim.mode == "paper" and sim.options is opts and sim.recorder.n == 0
    assert sim.info.mode == "paper" and sim.info.outcome is None and len(sim.initial_state) == 7
    first, second = sim.run(), sim.run()
    for key in first.log:
        assert np.array_equal(first[key], second[key]), key
    full = build_full_mode(paper_robot, path, pr, preferred_arm_q=(0.0, -np.pi / 2), options=opts)
    assert full.mode == "full" and full.controller.coordination == "arm_leads"
    assert full.plant.backend in ("native", "python")
    assert full.initial_state.shape == (paper_robot.nv + paper_robot.n_nu,)  # (coords, nu)
    assert len(full.run()) == len(first)


def test_a_run_with_pr_near_the_axle_warns_once_with_the_share_the_time_and_the_advice(paper_robot):
    pr = (0.05, -0.5)  # 5 cm ahead of the axle: Pr's block of Phi caps sigma_min at 0.0059 m/rad
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        res = simulate_paper_mode(
            paper_robot, LinePath(pr, math.pi / 2, 0.5), pr, options=SimulationOptions(duration_s=1.0)
        )
    found = [w for w in caught if issubclass(w.category, NearSingularWarning)]
    assert len(found) == 1
    assert found[0].filename == __file__  # it names the caller's line, not mobman's
    text = str(found[0].message)
    assert "\n" not in text
    assert res.info.outcome.near_singular_samples == 1001
    smallest = res["sigma_min"].min()
    assert smallest < 0.01
    for part in (
        "near-singular in 100.0% of the run (1001 of 1001 samples with sigma_min < 0.01 m/rad",
        "the first at t = 0.000 s",
        f"smallest logged sigma_min {smallest:.3g} m/rad",
        "0.0500 m ahead of the wheel axle",
        "reference_point_m",
        "min_pr_regularity",
    ):
        assert part in text, part


def test_the_default_paper_runs_do_not_warn(paper_robot):
    from mobman.core.preferred import preferred_configuration
    from mobman.sim.simulation import simulate_full_mode

    with warnings.catch_warnings():
        warnings.simplefilter("error", NearSingularWarning)
        res = run_paper_case(CASE_I)
        pref = preferred_configuration(paper_robot)
        full = simulate_full_mode(
            paper_robot,
            LinePath(tuple(pref.reference_point_m), math.pi / 2, 0.3),
            pref.reference_point_m,
            preferred_arm_q=pref.arm_q,
            initial_coords=paper_robot.neutral_coordinates(arm=pref.arm_q),
            options=SimulationOptions(duration_s=2.0, backend="python"),
        )
    assert res.info.outcome.near_singular_samples == 0 and full.info.outcome.near_singular_samples == 0


def test_the_warning_rule_is_more_than_one_percent_of_the_samples(paper_robot):
    base = simulate_paper_mode(paper_robot, _line(), PR, options=SimulationOptions(duration_s=0.01))
    n = 1000
    at_share = int(NEAR_SINGULAR_SHARE * n)

    def with_count(count):
        outcome = dataclasses.replace(base.info.outcome, near_singular_samples=count, first_near_singular_time_s=0.25)
        return SimulationResult(log=base.log, info=dataclasses.replace(base.info, outcome=outcome), robot=paper_robot)

    assert near_singular_message(paper_robot, with_count(0), n, 0.01) is None
    assert near_singular_message(paper_robot, with_count(at_share), n, 0.01) is None
    text = near_singular_message(paper_robot, with_count(at_share + 1), n, 0.01)
    assert text is not None and "1.1% of the run (11 of 1000 samples" in text and "t = 0.250 s" in text
    assert "the arm was near a singular posture" in text  # Pr = (1.1, -0.5) is regular: 0.092 m/rad
    # the same count against a threshold above what Pr's block allows names Pr instead
    assert "ahead of the wheel axle" in near_singular_message(paper_robot, with_count(at_share + 1), n, 0.1)


def test_every_diverging_run_suggests_the_rate_its_gains_need(paper_robot):
    """The hint comes from the runner itself: a full-mode run built and run directly at 7 Hz (its end-effector
    gains Kp = 100, Kd = 20 need 10 Hz with the torques held) says which rate to try."""
    import re

    from mobman.errors import SimulationError
    from mobman.sim.simulation import simulate_full_mode
    from mobman.studies.scenarios import named_path, whole_body_setup

    setup = whole_body_setup("paper")
    path = named_path("circle", setup.start_point())
    with pytest.raises(SimulationError) as caught:
        simulate_full_mode(
            setup.robot, path, setup.preferred.reference_point_m, preferred_arm_q=setup.preferred.arm_q,
            options=SimulationOptions(duration_s=10.0, control_rate_hz=7.0, backend="python"),
        )  # fmt: skip
    match = re.search(r"try control_rate_hz=(\d+) or higher", str(caught.value))
    assert match and int(match.group(1)) >= 10 and caught.value.partial_result is not None


def test_a_pose_the_arm_cannot_take_is_warned_with_the_orientation_rows_as_its_cause():
    """The Panda turning its hand through keyframes that bring the arm to a singular pose near the end of a circle:
    the position rows alone stay regular there, and the warning says the orientation rows made Phi singular."""
    import dataclasses

    import pinocchio as pin

    from mobman.core.orientation import OrientationTask
    from mobman.errors import NearSingularWarning
    from mobman.pose_paths import PosePath, SlerpOrientation
    from mobman.sim.simulation import simulate
    from mobman.studies.hand_orientation import hand_rotation
    from mobman.studies.scenarios import named_spec, whole_body_setup

    setup = whole_body_setup("panda-on-platform")
    r0 = hand_rotation(setup.robot, setup.robot.neutral_coordinates(arm=setup.preferred.arm_q))
    turns = ([0, 0, 0.6], [0.4, 0, 0], [0, -0.4, 0.3], [0, 0, 0])
    keys = [r0] + [pin.exp3(np.array(w, dtype=float)) @ r0 for w in turns]
    spec = named_spec(setup, "circle", "full", duration_s=8.0, limits="urdf", backend="python")
    spec = dataclasses.replace(spec, path=PosePath(spec.path, SlerpOrientation([0, 2, 4, 6, 8], keys)),
                               law=dataclasses.replace(spec.law, orientation=OrientationTask("full")))  # fmt: skip
    with pytest.warns(NearSingularWarning, match="the hand's orientation rows made it singular") as caught:
        simulate(spec)
    message = str(caught[0].message)
    assert "the end effector's position and Pr alone give sigma_min 0.0" in message
