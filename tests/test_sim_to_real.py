"""The controllers on the MuJoCo plant, through torques and the velocity interface, with odometry: the claims
of the sim-to-real table, on full 10 s runs."""

import numpy as np
import pytest

from mobman.errors import InputError
from mobman.sim.metrics import backward_motion
from mobman.studies.sim_to_real import SETTLE_S, run_case, sim_to_real_row, sim_to_real_study, sim_to_real_table

pytest.importorskip("mujoco")


def test_paper_case_i_on_mujoco_converges_and_backs_up():
    """Torque mode, exact sensing: Pr's true distance from the end effector stays below 5 mm after 5 s, and P0
    still moves backward at the start (for about a second, as on mobman's plant), although the wheels slip."""
    res = run_case("paper case i", plant="mujoco")
    assert res.info.plant == "mujoco" and res.completed
    late = res.t >= 5.0
    pr_error = np.linalg.norm(res["pr"] - res["ee"][:, :2], axis=1)
    assert pr_error[late].max() < 5e-3
    backward_s, start = backward_motion(res.t, res["v_p0"])
    assert backward_s > 0.5 and start < 0.1
    assert np.abs(res["slip"]).max() > 1e-3  # the contact really is not mobman's rolling constraint


def test_tiago_circle_on_mujoco_through_velocity_and_odometry():
    """Velocity mode with odometry: the end effector tracks the path in the odometry frame within 2 mm RMS
    after 2 s, while the odometry drifts from the truth (the wheels slip)."""
    res = run_case("tiago circle", plant="mujoco", actuation="velocity", sensing="odometry")
    row = sim_to_real_row("tiago circle", "mujoco", "velocity", "odometry", res, None)
    assert row.ee_rms_estimated_m < 2e-3
    assert row.odometry_drift_m > 1e-4  # a real drift, which the true error shows
    assert row.ee_rms_true_m > row.ee_rms_estimated_m
    assert row.slip_max_m_s > 0
    late = res.t >= SETTLE_S
    np.testing.assert_array_less(np.abs(res["nu_cmd"][late, :2]), 10.2)  # within TIAGo's wheel rate limit


def test_the_study_table_has_a_row_per_combination():
    rows, results = sim_to_real_study(("tiago circle",), ("exact",), ("torque", "velocity"), ("exact",), duration_s=2.5)
    assert [(r.actuation, r.sensing) for r in rows] == [("torque", "exact"), ("velocity", "exact")]
    assert set(results) == {"tiago circle / exact / torque / exact", "tiago circle / exact / velocity / exact"}
    table = sim_to_real_table(rows)
    assert table.count("\n") == 3 and "EE RMS estimated [mm]" in table
    assert all(r.slip_max_m_s == 0.0 and r.odometry_drift_m == 0.0 for r in rows)  # exact plant, exact sensing


@pytest.mark.parametrize("kwargs", [{"cases": ("atlas",)}, {"sensings": ("gps",)}, {"plants": ("gazebo",)}])
def test_unknown_study_choices_are_refused_before_any_run(kwargs):
    with pytest.raises(InputError, match="unknown"):
        sim_to_real_study(**kwargs)


def test_a_mujoco_run_animates_with_the_same_exporter(tmp_path):
    """The HTML animation of a MuJoCo run is drawn from its true state by the one exporter."""
    from mobman.viz.animation import export_run_html

    res = run_case("tiago circle", plant="mujoco", duration_s=0.3)
    page = export_run_html(res, tmp_path / "mujoco.html", fps=10.0)
    text = page.read_text(encoding="utf-8")
    assert page.stat().st_size > 1e5 and "<html" in text.lower()


def test_the_limited_law_keeps_tiagos_limits_on_mujoco():
    """TIAGo's figure-eight at 1 m/s with the URDF limits on the MuJoCo plant: no logged sample beyond a limit
    (the check of mobman.sim.metrics, 1e-6 relative), and the end effector still tracks within 2 mm RMS."""
    from mobman.description.limits import urdf_limits
    from mobman.sim.metrics import check_limits
    from mobman.studies.scenarios import run_named

    res = run_named("tiago", "figure8", "full", speed_m_s=1.0, limits="urdf", plant="mujoco")
    assert res.completed and check_limits(res, urdf_limits(res.robot)).total == 0
    row = sim_to_real_row("tiago figure8", "mujoco", "torque", "exact", res, None)
    assert row.ee_rms_true_m < 2e-3 and res["limited"].mean() > 0.1  # the QP was at work
