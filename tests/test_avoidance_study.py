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
        assert info.avoidance is (case != "no avoidance") and isinstance(info.world.obstacles[0], CylinderObstacle)


def test_the_table_reads_its_rows():
    from mobman.studies.avoidance import AvoidanceRow

    row = AvoidanceRow("avoidance", 0.3511, 0.75, 0.064, 0.019, 1.34e-5, 0.756, 0, 470.0, True, -0.061, 0.97, False)
    table = avoidance_table([row])
    assert (
        "| avoidance | 351.1 (t = 0.75 s) | 64.0 | 19.0 | 0.0134 | 756 | 0 | -0.06 to 0.97 | NOT delivered | 470 |"
        in table
    )


def test_platform_clearance_needs_a_world(tiago):
    from mobman.sim.results import SimulationResult

    res = SimulationResult({"t": np.zeros(1), "coords": np.zeros((1, tiago.nv))}, robot=tiago)
    with pytest.raises(MobmanError, match="needs a run with its robot and a world"):
        platform_clearance_m(res)


@pytest.mark.parametrize("name", ["cylinder", "gate", "corridor", "curve_box", "pocket", "dead_end", "side_pocket"])
def test_each_scenarios_world_is_its_example_file(name):
    """The study's worlds are the ones examples/world_<name>.json gives a user, obstacle for obstacle."""
    from pathlib import Path

    from mobman.description.obstacles import load_world
    from mobman.studies.avoidance import SCENARIOS

    example = Path(__file__).resolve().parents[1] / "examples" / f"world_{name}.json"
    assert load_world(example).obstacles == load_world(SCENARIOS[name].world_json).obstacles


def test_a_harder_world_runs_with_the_base_profile_and_says_its_task(tmp_path, capsys):
    """The gate, 1 s (before the posts): both cases delivered, P0's speed inside TIAGo's profile ([-0.2, 1.0] m/s),
    the files named after the scenario; an unknown scenario is refused naming the choices."""
    assert main(["avoidance", "--scenario", "gate", "--out", str(tmp_path), "--duration", "1", "--no-html",
                 "--quiet"]) == 0  # fmt: skip
    rows = json.loads((tmp_path / "avoidance_gate.json").read_text())
    assert [r["case"] for r in rows] == list(CASES)
    assert all(-0.2 - 1e-9 <= r["p0_speed_min_m_s"] <= r["p0_speed_max_m_s"] <= 1.0 + 1e-9 for r in rows)
    assert all(r["delivered"] for r in rows)
    assert (tmp_path / "avoidance_gate.png").is_file()
    assert (tmp_path / "tiago_line_gate_avoidance.json").is_file()
    capsys.readouterr()
    from mobman.studies.avoidance import scenario

    with pytest.raises(MobmanError, match="unknown avoidance scenario 'door'; choose one of"):
        scenario("door")
