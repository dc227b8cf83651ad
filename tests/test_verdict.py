"""A full-mode run's verdict: delivered or not, when, where, by how much, without limits said (mobman.sim.verdict)."""

import warnings

import numpy as np
import pytest

import mobman
from mobman.control.constrained import SOFT_KINDS
from mobman.paths import CirclePath
from mobman.sim.simulation import simulate
from mobman.sim.verdict import run_verdict
from mobman.studies.scenarios import named_spec, run_named, whole_body_setup


@pytest.fixture(scope="module")
def setup():
    return whole_body_setup("tiago")


def _run(setup, limits, *, lift_m=0.0, speed_m_s=0.3, duration_s=4.0):
    spec = named_spec(setup, "circle", "full", duration_s=duration_s, limits=limits, speed_m_s=speed_m_s)
    start = np.array(setup.start_point()) + [0.0, 0.0, lift_m]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return simulate(spec.replace(path=CirclePath(tuple(start), 1.0, speed_m_s)))


def test_a_circle_out_of_reach_is_not_delivered_with_or_without_limits(setup):
    """2 m above the preferred hand height. Without limits the hand 'tracks' by driving the torso far beyond its
    0.35 m of travel: the verdict names the broken limit and says no limits were enforced. With the URDF's limits the
    hand stops below the path: the verdict says when and where it was off, for how long and by how much."""
    free = _run(setup, None, lift_m=2.0)
    line = free.info.outcome.verdict
    assert line.startswith("task NOT delivered: the URDF limits broken in ") and "torso_lift_joint" in line, line
    assert line.endswith("; run without limits, its law free to ask more than the robot has")
    assert np.max(free["arm_q"][:, 0]) > 0.35  # the torso, beyond its range: what the verdict reports
    kept = _run(setup, "urdf", lift_m=2.0)
    v = run_verdict(kept)
    assert not v.delivered and v.limits_enforced and v.first_lost_s == pytest.approx(2.0)
    error = np.linalg.norm(kept["ee"] - kept["ee_des"], axis=1)[kept.t >= 2.0]
    assert v.worst_error_m == pytest.approx(error.max()) and v.worst_error_m > 0.8  # ~ 2.59 m asked, 1.70 m reached
    assert v.out_of_tolerance_s == pytest.approx(2.0, abs=2e-3)
    assert kept.info.outcome.verdict == v.line() and v.line().startswith(
        "task NOT delivered: the end effector was off its path (0.05 m) at t = 2.000 s near ("
    )
    assert mobman.summarize(kept).line().endswith("; " + v.line())  # the summary says what mobman run says


def test_a_circle_too_fast_for_the_wheels_is_not_delivered_under_the_limits(setup):
    """2 m/s on TIAGo, whose wheels drive at most 1 m/s: with the URDF's limits the hand falls behind."""
    fast = _run(setup, "urdf", speed_m_s=2.0)
    v = run_verdict(fast)
    assert not v.delivered and v.first_lost_s is not None and v.worst_error_m > 0.1
    assert v.shortfall is not None and v.shortfall.share > 0.5  # the limits held the command back


def test_a_run_that_tracks_is_delivered(setup):
    ok = _run(setup, "urdf")
    v = run_verdict(ok)
    assert v.delivered and v.breaches == () and v.softened == () and v.first_lost_s is None and v.worst_error_m < 1e-3
    assert ok.info.outcome.verdict.startswith("task delivered: the end effector within 0.05 m of its path after 2 s")
    assert ok.info.outcome.verdict.endswith("URDF limits kept")


def test_a_box_on_the_hands_path_keeps_every_position_limit_and_the_verdict_says_what_gave_way(setup):
    """A box where the hand's circle passes, under the URDF's limits: the hand leaves its path round the box and the
    wrist (arm_5_joint) is driven onto its limit. The position rows keep it (it passed by 1.6 mrad with the old margin
    of 1e-5 rad: the held torques' drift, LimitOptions.position_margin); the verdict says when and how far the hand
    was off, and names every kind of limit broken and every softened row, if any."""
    from mobman.description.obstacles import BoxObstacle, World

    start = np.array(setup.start_point())
    box = BoxObstacle(center_m=(float(start[0]) - 1.0, float(start[1]) + 1.0), size_m=(0.2, 0.2), height_m=0.7)
    spec = named_spec(setup, "circle", "full", duration_s=10.0, limits="urdf", world=World((box,)))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = simulate(spec)
    v = run_verdict(res)
    assert v.limit_check.position_violations == 0 and "position" not in {b.kind for b in v.breaches}
    wrist = res["arm_q"][:, 5]
    assert wrist.max() > 2.0944 - 0.01 and wrist.max() <= 2.0944  # driven to its limit, kept inside it
    assert not v.delivered and v.first_lost_s is not None and v.worst_error_m > 0.3
    assert res.info.outcome.verdict == v.line()
    for b in v.breaches:  # each kind broken is named with its joint, value, limit and time
        assert f"{b.kind} {b.joint} " in v.line()
    soft, kinds = res["soft_violation"], res["soft_kind"]
    assert (v.softened == ()) == (soft.max() <= 1e-9)
    for f in v.softened:  # each kind softened: its samples, its worst violation and when, as the log has them
        code = SOFT_KINDS.index(f.kind)
        mask = (soft > 1e-9) & (kinds == code)
        assert f.samples == mask.sum() and f.worst == soft[mask].max() and f.text() in v.line()


def test_the_kind_of_row_softened_is_the_same_on_both_law_backends_and_the_verdict_names_it(tmp_path):
    """The paper robot with 200 kg fixed 3 m ahead, on MuJoCo under its URDF limits: the wheels' rate rows cannot be
    met with the efforts, and the law softens them (kind 'rates') in the same samples on the Python and the compiled
    law; the verdict names the kind."""
    pytest.importorskip("mujoco")
    from conftest import load_native_or_skip

    from mobman.description.urdf_generator import paper_robot_urdf

    load_native_or_skip()
    load = ('<link name="load"><inertial><origin xyz="0 0 0"/><mass value="200"/><inertia ixx="1" ixy="0" ixz="0" '
            'iyy="1" iyz="0" izz="1"/></inertial></link><joint name="lj" type="fixed"><parent link="chassis_link"/>'
            '<child link="load"/><origin xyz="3 0 0"/></joint></robot>')  # fmt: skip
    robot = mobman.load_urdf(paper_robot_urdf().replace("</robot>", load))
    setup = whole_body_setup(robot)
    logs = {}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for backend in ("python", "native"):
            spec = named_spec(setup, "circle", "full", duration_s=0.05, limits="urdf", plant="mujoco", backend=backend)
            logs[backend] = simulate(spec)
    kinds = {b: res["soft_kind"] for b, res in logs.items()}
    np.testing.assert_array_equal(kinds["python"], kinds["native"])
    assert (kinds["python"] == SOFT_KINDS.index("rates")).sum() > 10
    v = run_verdict(logs["native"])
    assert [f.kind for f in v.softened] == ["rates"] and "softened rows it could not meet: rates in " in v.line()


@pytest.mark.parametrize("orientation", ["level", "fixed"])
def test_a_hand_held_level_is_delivered_and_the_verdict_says_how_level(orientation):
    """TIAGo carries a cup level (or its whole start orientation made level) round the circle under its URDF limits:
    the verdict names the hand's worst angle after the transient, and a record read back keeps the task."""
    from mobman.sim.record import RunInfo

    res = run_named("tiago", "circle", "full", duration_s=3.0, limits="urdf", orientation=orientation, backend="python")
    verdict = run_verdict(res)
    assert verdict.delivered
    assert verdict.orientation is not None and verdict.orientation.kept
    assert verdict.orientation.kind == ("axis" if orientation == "level" else "full")
    assert verdict.orientation.worst_rad < np.radians(0.01)  # measured 0.0016 deg on the figure-eight
    word = "tilt" if orientation == "level" else "orientation"
    assert f"the hand's {word} within 5 deg of its target" in verdict.line()
    assert RunInfo.from_json(res.info.to_json()).orientation == res.info.orientation


def test_a_hand_that_cannot_turn_in_time_is_not_delivered():
    """A tool axis 90 deg from up at the start, judged after 0.5 s of a 1 s run: the verdict says the hand left its
    target orientation, when and by how much."""
    res = run_named("tiago", "circle", "full", duration_s=1.0, limits="urdf", orientation="level",
                    tool_axis=(0.0, 0.0, 1.0), backend="python")  # fmt: skip
    verdict = run_verdict(res)
    assert not verdict.delivered
    assert verdict.orientation is not None and not verdict.orientation.kept
    assert "the hand's tilt left its target (5 deg) at t = 0.500 s" in verdict.line()
