"""The torque against the velocity interface under TIAGo's own limits (mobman.studies.interfaces)."""

from __future__ import annotations

import json
import warnings

import pytest

from mobman.cli import main
from mobman.errors import InputError
from mobman.studies.interfaces import COMMAND_PERIOD, DELAY_PERIODS, interface_study, interface_table


def test_every_interface_keeps_tiagos_limits_on_the_circle():
    """3 s of TIAGo's circle on MuJoCo: the three interfaces follow the path (0.2, 0.1 and 2.2 mm RMS after 2 s over
    8 s measured, the last with odometry and noisy fixes), keep the joint rates within 2 % of their limits, the
    velocity interface's commands pass the emulated base controller unchanged, and the limits leave the end
    effector's command whole (but for 3 % of the samples with the fixes' jumps)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        rows = interface_study(["circle, 0.3 m/s"], duration_s=3.0)
    assert [r.interface for r in rows] == ["torque", "velocity", "velocity, drives"]
    for row in rows:
        assert row.completed and row.rate_ratio <= 1.02 and row.effort_ratio <= 1.0 + 1e-9
    # the fixes' jumps (2 mm at 10 Hz) ask the end effector for more than its accelerations allow now and then
    assert rows[0].shortfall_share == rows[1].shortfall_share == 0.0 and rows[2].shortfall_share < 0.05
    assert rows[0].ee_rms_m < 1e-3 and rows[1].ee_rms_m < 1e-3 and rows[2].ee_rms_m < 5e-3
    assert rows[0].limiter_changes is None and rows[1].limiter_changes == rows[2].limiter_changes == 0
    table = interface_table(rows)
    assert table.splitlines()[0].count("|") == table.splitlines()[2].count("|") == 10  # 9 columns, nothing split
    assert (COMMAND_PERIOD, DELAY_PERIODS) == (10, 20)  # 100 Hz and 20 ms, as the command's help says


def test_an_unknown_scenario_is_refused_before_any_run():
    with pytest.raises(InputError, match="unknown scenario"):
        interface_study(["square"])


def test_the_command_writes_its_table(tmp_path, monkeypatch, capsys):
    import mobman.studies.interfaces as study

    monkeypatch.setattr(study, "SCENARIOS", {"circle, 0.3 m/s": ("circle", 0.3)})
    assert main(["interfaces", "--out", str(tmp_path), "--duration", "0.5", "--quiet"]) == 0
    rows = json.loads((tmp_path / "interfaces.json").read_text())
    assert [r["interface"] for r in rows] == ["torque", "velocity", "velocity, drives"]
    assert "base controller's changes" in (tmp_path / "interfaces.md").read_text()


def test_the_latency_study_keeps_the_path_within_twice_its_error_without_delay():
    """TIAGo's circle on its drives, 3 s runs: at 0, 10, 20 and 30 ms on the command path the end effector stays
    within twice its error without delay (1.27 times at 30 ms over 8 s, measured), the true rates within 2 % of their
    limits, and the base controller changes nothing."""
    from mobman.studies.interfaces import DELAYS_MS, latency_study, latency_table

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        (row,) = latency_study(["circle, 0.3 m/s"], duration_s=3.0)
    assert row.completed and len(row.ee_rms_m) == len(DELAYS_MS) == 4
    assert max(row.ee_rms_m) <= 2.0 * row.ee_rms_m[0] and max(row.rate_ratio) <= 1.02
    assert sum(row.limiter_changes) == 0
    assert latency_table([row]).splitlines()[2].startswith("| circle, 0.3 m/s | ")
    with pytest.raises(InputError, match="unknown scenario"):
        latency_study(["square"])
