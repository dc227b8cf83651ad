"""The obstacle study (mobman.studies.avoidance, mobman.viz.avoidance) and its command, ``mobman avoidance``."""

from __future__ import annotations

import json

import numpy as np
import pytest

from mobman.cli import main
from mobman.description.obstacles import CylinderObstacle
from mobman.errors import MobmanError
from mobman.sim.record import RunInfo
from mobman.studies.avoidance import CASES, avoidance_table
from mobman.viz.avoidance import platform_clearance_m


def test_the_avoidance_command_writes_the_table_figure_and_logs(tmp_path, capsys):
    """A 3 s study (the platform has not reached the cylinder yet, so both runs stay clear): the table has one row
    per case, the JSON rows hold the same numbers, the figure and the logs are written."""
    assert main(["avoidance", "--out", str(tmp_path), "--duration", "3", "--no-html", "--quiet"]) == 0
    out = capsys.readouterr().out
    assert out.count("\n|") >= 3 and "| no avoidance |" in out and "| avoidance |" in out
    rows = json.loads((tmp_path / "avoidance.json").read_text())
    assert [r["case"] for r in rows] == list(CASES)
    assert all(r["completed"] and r["limit_violations"] == 0 for r in rows)
    assert rows[0]["pr_deviation_m"] == 0.0  # the run without avoidance is the nominal one
    assert rows[1]["pr_deviation_m"] > 0.0  # the detour starts when the end effector is within R of the cylinder
    assert (tmp_path / "avoidance.png").stat().st_size > 10_000
    for case in CASES:
        path = tmp_path / f"tiago_circle_cylinder_{case.replace(' ', '_')}.json"
        info = RunInfo.from_json(path.read_text(), str(path))
        assert info.avoidance is (case == "avoidance") and isinstance(info.world.obstacles[0], CylinderObstacle)


def test_the_table_reads_its_rows():
    from mobman.studies.avoidance import AvoidanceRow

    row = AvoidanceRow("avoidance", 0.3511, 0.75, 0.064, 0.019, 1.34e-5, 0.756, 0, 470.0, True)
    table = avoidance_table([row])
    assert "| avoidance | 351.1 (t = 0.75 s) | 64.0 | 19.0 | 0.0134 | 756 | 0 | 470 |" in table


def test_platform_clearance_needs_a_world(tiago):
    from mobman.sim.results import SimulationResult

    res = SimulationResult({"t": np.zeros(1), "coords": np.zeros((1, tiago.nv))}, robot=tiago)
    with pytest.raises(MobmanError, match="needs a run with its robot and a world"):
        platform_clearance_m(res)
