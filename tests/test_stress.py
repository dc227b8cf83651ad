"""Stress scenarios on TIAGo with its URDF limits (mobman.studies.stress): the limited law keeps every
logged torque, rate and position within the URDF's limits; the unconstrained law does not."""

import numpy as np
import pytest

from mobman.errors import InputError
from mobman.studies.scenarios import run_named
from mobman.studies.stress import SCENARIOS, arm_excursions, stress_row, stress_study, stress_table

LIMITED = ("seed, limited", "arm_leads, limited")
DURATION_S = 6.0  # the 2 s transient and 4 s after it


@pytest.fixture(scope="module")
def study():
    rows, runs = stress_study("tiago", duration_s=DURATION_S, laws=(*LIMITED, "arm_leads, no limits"))
    return {(r.scenario, r.law): r for r in rows}, runs


def test_the_limited_law_breaks_no_urdf_limit_in_any_scenario(study):
    rows, _ = study
    for scenario, _, _ in SCENARIOS:
        for law in LIMITED:
            row = rows[(scenario, law)]
            assert row.failed_at_s is None, (scenario, law)
            assert row.violations == 0, (scenario, law, row)
            assert row.worst_torque_ratio <= 1.0 + 1e-6 and row.worst_rate_ratio <= 1.0 + 1e-6
            assert row.worst_position_excess <= 1e-6  # share of the range: the 1e-6 of check_limits


def test_without_limits_the_fast_scenarios_break_them(study):
    """The check that passes above can fail: the unconstrained law on the same runs breaks the limits."""
    rows, _ = study
    for scenario in ("figure-eight at 1 m/s", "0.2 m step of the target"):
        row = rows[(scenario, "arm_leads, no limits")]
        assert row.violations > 0 and max(row.worst_torque_ratio, row.worst_rate_ratio) > 1.0


def test_on_the_circle_the_arm_moves_and_the_end_effector_tracks_within_a_millimetre(study):
    rows, runs = study
    for law in LIMITED:
        row = rows[("circle at 0.3 m/s", law)]
        assert row.arm_excursion_rad >= 0.01, law
        assert row.ee_rms_m < 1e-3, law
    arm = runs[("circle at 0.3 m/s", "arm_leads, limited")]["arm_q"]
    late = runs[("circle at 0.3 m/s", "arm_leads, limited")].t > 4.0
    assert np.abs(arm[late] - arm[0]).max() < np.abs(arm - arm[0]).max()  # the arm returns as Pr catches up


def test_the_figure_eight_at_one_metre_per_second_completes(study):
    rows, _ = study
    row = rows[("figure-eight at 1 m/s", "arm_leads, limited")]
    assert row.failed_at_s is None and np.isfinite(row.ee_rms_m)
    assert row.limited_share is not None and row.limited_share > 0.0  # the limits bind there


def test_the_table_has_one_section_per_scenario_and_unknown_laws_are_refused(study):
    rows, _ = study
    table = stress_table(list(rows.values()))
    for scenario, _, _ in SCENARIOS:
        assert f"**{scenario}**" in table
    with pytest.raises(InputError, match="unknown law"):
        stress_study("tiago", laws=("bogus",))


def test_arm_excursions_keep_radians_and_metres_apart():
    rng = np.random.default_rng(3)
    arm_q = rng.normal(size=(50, 3))
    moved = np.abs(arm_q - arm_q[0]).max(axis=0)
    assert arm_excursions(arm_q, ("N", "N m", "N m")) == (max(moved[1], moved[2]), moved[0])
    assert arm_excursions(arm_q, ("N m",) * 3) == (moved.max(), None)
    with pytest.raises(InputError, match="arm joints"):
        arm_excursions(arm_q, ("N m",) * 2)


def test_the_torso_excursion_has_its_own_column_in_metres(study):
    rows, runs = study
    for (scenario, law), res in runs.items():
        torso = res["arm_q"][:, 0]  # TIAGo's torso lift: its first arm joint, prismatic
        revolute = res["arm_q"][:, 1:]
        assert rows[(scenario, law)].prismatic_excursion_m == np.abs(torso - torso[0]).max()
        assert rows[(scenario, law)].arm_excursion_rad == np.abs(revolute - revolute[0]).max()
    header = stress_table(list(rows.values())).splitlines()[2]
    assert "revolute excursion [rad]" in header and "prismatic excursion [m]" in header
    paper = run_named("paper", "circle", "full", duration_s=0.2)
    row = stress_row("circle", "paper", paper, None)
    assert row.prismatic_excursion_m is None and "prismatic" not in stress_table([row])
