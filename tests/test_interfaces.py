"""The torque against the velocity interface under TIAGo's own limits (mobman.studies.interfaces)."""

from __future__ import annotations

import json
import warnings

import pytest

from mobman.cli import main
from mobman.errors import InputError
from mobman.studies.interfaces import COMMAND_PERIOD, DELAY_PERIODS, interface_study, interface_table


def test_both_interfaces_keep_tiagos_limits_on_the_circle():
    """3 s of TIAGo's circle on MuJoCo: both interfaces follow the path (0.2 and 0.1 mm RMS after 2 s over 8 s,
    measured), keep the joint rates within 2 % of their limits, and the velocity interface's commands pass the
    emulated base controller unchanged."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        torque, velocity = interface_study(["circle, 0.3 m/s"], duration_s=3.0)
    assert (torque.interface, velocity.interface) == ("torque", "velocity")
    for row in (torque, velocity):
        assert row.completed and row.ee_rms_m < 1e-3 and row.rate_ratio <= 1.02 and row.effort_ratio <= 1.0 + 1e-9
    assert torque.limiter_changes is None and velocity.limiter_changes == 0
    table = interface_table([torque, velocity])
    assert table.splitlines()[0].count("|") == table.splitlines()[2].count("|") == 9  # 8 columns, nothing split
    assert (COMMAND_PERIOD, DELAY_PERIODS) == (10, 20)  # 100 Hz and 20 ms, as the command's help says


def test_an_unknown_scenario_is_refused_before_any_run():
    with pytest.raises(InputError, match="unknown scenario"):
        interface_study(["square"])


def test_the_command_writes_its_table(tmp_path, monkeypatch, capsys):
    import mobman.studies.interfaces as study

    monkeypatch.setattr(study, "SCENARIOS", {"circle, 0.3 m/s": ("circle", 0.3)})
    assert main(["interfaces", "--out", str(tmp_path), "--duration", "0.5", "--quiet"]) == 0
    rows = json.loads((tmp_path / "interfaces.json").read_text())
    assert [r["interface"] for r in rows] == ["torque", "velocity"]
    assert "base controller's changes" in (tmp_path / "interfaces.md").read_text()
