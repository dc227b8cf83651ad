"""Verdicts over a run's log (mobman.sim.metrics): tracking loss and the limits' shortfall, against hand-made logs."""

import numpy as np
import pytest

from mobman.errors import InputError
from mobman.sim.metrics import TRACKING_TOLERANCE_M, path_shortfall, tracking_loss
from mobman.studies.scenarios import run_named


@pytest.fixture(scope="module")
def circle():
    return run_named("tiago", "circle", duration_s=3.0)


def test_a_run_that_tracks_keeps_its_path_and_one_pushed_off_loses_it_at_the_first_sample_beyond(circle):
    """TIAGo's circle tracks to micrometres: kept at the default 0.05 m. The same log with its path moved 0.2 m from
    t = 2.5 s on: lost, first at 2.5 s, by 0.2 m (to the tracking error); a tolerance is a number > 0."""
    kept = tracking_loss(circle)
    assert not kept.lost and kept.tolerance_m == TRACKING_TOLERANCE_M and kept.largest_m < 1e-4
    assert "kept to its path within 0.05 m after 2 s" in kept.line()
    pushed = circle["ee_des"].copy()
    pushed[circle.t >= 2.5, 0] += 0.2
    circle.log["ee_des"] = pushed
    try:
        lost = tracking_loss(circle)
    finally:
        circle.log["ee_des"] = pushed - np.where(circle.t[:, None] >= 2.5, [0.2, 0.0, 0.0], 0.0)
    assert lost.lost and lost.first_time_s == pytest.approx(2.5, abs=1e-9)
    assert lost.largest_m == pytest.approx(0.2, abs=1e-4)
    assert lost.line().startswith("the end effector lost its path: first farther than 0.05 m from it at t = 2.500 s")
    import mobman

    circle.log["ee_des"] = pushed
    try:  # the summary's line says it too (judged after its settling time, half of this 3 s run)
        summary = mobman.summarize(circle)
    finally:
        circle.log["ee_des"] = pushed - np.where(circle.t[:, None] >= 2.5, [0.2, 0.0, 0.0], 0.0)
    assert summary.tracking is not None and summary.tracking.lost
    where = ", ".join(f"{c:.3f}" for c in pushed[circle.t >= 2.5][0])  # the path's point at 2.5 s
    assert summary.line().endswith(
        f"; task NOT delivered: the end effector left its path (0.05 m) at t = 2.500 s near ({where}) m, out of "
        "tolerance for 0.5 s, 0.2 m off at worst (t = 3.000 s); run without limits, its law free to ask more than the "
        "robot has"
    ), summary.line()
    assert "; task delivered: the end effector within 0.05 m of its path after 1.5 s" in mobman.summarize(circle).line()
    with pytest.raises(InputError, match="tolerance_m must be"):
        tracking_loss(circle, 0.0)


def test_a_run_without_limits_has_no_shortfall_and_a_limited_one_counts_its_relaxed_samples(circle):
    assert path_shortfall(circle, 2.0) is None  # no limited law, no relaxation logged
    limited = run_named("tiago", "figure8", speed_m_s=1.0, duration_s=3.0, limits="urdf")
    shortfall = path_shortfall(limited, 2.0)
    assert shortfall is not None and shortfall.unit == "m/s^2"
    relax = limited["ee_relaxation_m_s2"][limited.t >= 2.0]
    assert shortfall.share == pytest.approx(np.mean(relax > 1e-3), abs=1e-12)
    assert shortfall.largest == pytest.approx(relax.max(), rel=1e-12)


def test_a_full_mode_summary_leads_with_the_end_effector_and_a_short_run_is_judged_on_its_second_half():
    """The line ``mobman run`` prints: the end effector's errors first (a full-mode run's task); a 2 s run asked to
    settle for 5 s is judged after 1 s and says so, never "nan"."""
    import mobman

    result = mobman.run_named("paper", "circle", "full", duration_s=2.0, control_rate_hz=500.0)
    summary = mobman.summarize(result)
    ee = np.linalg.norm(result["ee_des"] - result["ee"], axis=1)[result.t >= 1.0]
    assert summary.settle_time_s == 1.0 and summary.settle_shortened
    assert summary.ee_rms_error_after_settle_m == pytest.approx(float(np.sqrt(np.mean(ee**2))), rel=1e-12)
    line = summary.line()
    assert line.startswith("paper_circle_full: end effector RMS error after 1 s (half the run) ") and "nan" not in line
    paper = mobman.summarize(mobman.run_named("paper", "circle", "paper", duration_s=6.0, control_rate_hz=500.0))
    assert paper.ee_rms_error_after_settle_m is None and not paper.settle_shortened
    assert paper.line().startswith("paper_circle_paper: Pr error final ")
