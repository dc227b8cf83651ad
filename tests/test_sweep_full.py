"""Whole-body (full-mode) sweeps: configuration, rows, the per-process robot cache, executors, resumption,
distribution numbers and figure, CLI."""

from __future__ import annotations

import concurrent.futures as cf
import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from mobman.errors import InputError
from mobman.studies.sweep import (
    COLUMNS,
    FULL_COLUMNS,
    FULL_DEFAULTS,
    FULL_PARAMETERS,
    PARAMETERS,
    SweepConfig,
    comparable,
    full_point,
    main,
    plot_distribution,
    point_id,
    quantiles,
    read_table,
    run_point,
    run_sweep,
    sensitivity,
)
from mobman.studies.sweep.schema import MACHINE_COLUMNS
from mobman.studies.sweep.stats import joint_slopes, rank_correlation, sensitivities
from tests.test_sweep import csv_rows, csv_text

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "sweep_tiago_payload.json"

#: Short whole-body runs: 0.3 s at 1 kHz.
SHORT = {"duration_s": 0.3, "control_rate_hz": 1000.0}


def tiago_grid() -> SweepConfig:
    """Four TIAGo points on the circle: two payloads [kg] x two wheel-radius errors."""
    return SweepConfig.grid(
        {"payload_kg": [0.0, 1.5], "wheel_radius_error": [-0.02, 0.02]},
        mode="full", robot="tiago", path="circle", **SHORT,
    )  # fmt: skip


def single(**kwargs: object) -> dict:
    """The one point of a full-mode grid of fixed parameters (``kwargs``: parameters and choices)."""
    params = {k: v for k, v in kwargs.items() if k in FULL_PARAMETERS}
    settings = {k: v for k, v in kwargs.items() if k not in FULL_PARAMETERS}
    return SweepConfig.grid(params, mode="full", **{**SHORT, **settings}).points()[0]


# ---------------------------------------------------------------------------------------------------------------
# configuration


def test_example_is_the_tiago_payload_monte_carlo() -> None:
    cfg = SweepConfig.from_json(EXAMPLE)
    assert (cfg.mode, cfg.sampling, cfg.n_points, cfg.seed) == ("full", "random", 200, 1)
    assert cfg.choices is not None and (cfg.choices.robot, cfg.choices.path) == ("tiago", "circle")
    assert set(cfg.varied()) == {"payload_kg", "wheel_radius_error"}
    pts = cfg.points()
    assert all(0.0 <= p["payload_kg"] < 3.0 and -0.03 <= p["wheel_radius_error"] < 0.03 for p in pts)
    assert {p["speed_m_s"] for p in pts} == {0.3} and {p["settle_time_s"] for p in pts} == {2.5}
    assert len({p["point_id"] for p in pts}) == 200
    assert SweepConfig.from_dict(json.loads(json.dumps(cfg.to_dict()))) == cfg


@pytest.mark.parametrize(
    ("mode", "name", "valid"),
    [("full", "x_r", FULL_PARAMETERS), ("paper", "payload_kg", PARAMETERS), ("full", "kp", FULL_PARAMETERS)],
)
def test_unknown_parameters_of_a_mode_list_the_valid_ones(mode: str, name: str, valid: tuple[str, ...]) -> None:
    with pytest.raises(InputError) as info:
        SweepConfig.from_dict({"mode": mode, "parameters": {name: 1.0}})
    message = str(info.value)
    assert f"unknown sweep parameter {name!r} for mode {mode!r}" in message
    assert message.endswith(", ".join(valid)) and "\n" not in message


@pytest.mark.parametrize(
    ("data", "message"),
    [
        ({"mode": "half"}, "mode must be one of paper, full"),
        ({"robot": "tiago"}, 'robot: run-level choices are for "mode": "full"'),
        ({"mode": "full", "robot": "r2d2"}, "robot must be one of paper, tiago"),
        ({"mode": "full", "path": "zigzag"}, "path must be one of line, circle"),
        ({"mode": "full", "limits": "soft"}, "limits must be one of none, urdf"),
        ({"mode": "full", "limit_handling": "clip"}, 'limit_handling \'clip\' needs "limits": "urdf"'),
        ({"mode": "full", "plant": "gazebo"}, "plant must be one of exact, mujoco"),
        ({"mode": "full", "actuation": "force"}, "actuation must be one of torque, velocity"),
        ({"mode": "full", "odometry": "yes"}, "odometry must be true or false"),
        ({"mode": "full", "parameters": {"payload_kg": -1.0}}, "parameters.payload_kg value must be >= 0"),
        ({"mode": "full", "parameters": {"wheel_radius_error": [0.6]}}, "must lie in (-0.5, 0.5)"),
        ({"mode": "full", "parameters": {"noise_seed": [1.5]}}, "noise_seed value must be an integer >= 0"),
        ({"mode": "full", "parameters": {"ee_kp": 0}}, "parameters.ee_kp value must be > 0"),
        (
            {"mode": "full", "sampling": "random", "samples": 3, "parameters": {"rate_noise": {"low": -1, "high": 1}}},
            "must lie in [0, inf)",
        ),
        (
            {"mode": "full", "sampling": "random", "samples": 3, "parameters": {"path_seed": {"low": 0, "high": 2.5}}},
            "path_seed.high must be an integer >= 0",
        ),
        (
            {
                "mode": "full",
                "sampling": "random",
                "samples": 3,
                "parameters": {"wheel_radius_error": {"low": -0.6, "high": 0}},
            },
            "the range must lie in (-0.5, 0.5)",
        ),
    ],
)
def test_bad_full_configurations_are_refused(data: dict, message: str) -> None:
    with pytest.raises(InputError) as info:
        SweepConfig.from_dict(data)
    assert message in str(info.value)


def test_full_points_carry_their_choices_and_hash_them() -> None:
    cfg = SweepConfig.grid({"speed_m_s": [0.2, 0.4], "noise_seed": [0, 7]}, mode="full", robot="tiago", **SHORT)
    pts = cfg.points()
    assert len(pts) == 4 and [p["index"] for p in pts] == [0, 1, 2, 3]
    for p in pts:
        assert p["mode"] == "full" and p["robot"] == "tiago" and p["path"] == "circle"
        assert p["limits"] == "none" and p["odometry"] is False and isinstance(p["noise_seed"], int)
        assert all(p[k] == FULL_DEFAULTS[k] for k in FULL_PARAMETERS if k not in ("speed_m_s", "noise_seed"))
        assert point_id(p) == p["point_id"]
    assert len({p["point_id"] for p in pts}) == 4
    other_path = SweepConfig.grid({"speed_m_s": [0.2]}, mode="full", robot="tiago", path="line", **SHORT).points()
    assert other_path[0]["point_id"] != pts[0]["point_id"]
    # a paper-mode point is unchanged: no mode, no choices, the same id as before full mode existed
    paper = SweepConfig.grid({"x_r": [0.8]}).points()[0]
    assert set(paper) == {"index", "point_id", *PARAMETERS, "duration_s", "control_rate_hz", "settle_time_s"}


def test_random_integer_parameters_draw_integers() -> None:
    cfg = SweepConfig.random({"noise_seed": {"low": 10, "high": 20}, "rate_noise": {"low": 0.0, "high": 0.01}},
                             samples=30, seed=2, mode="full", **SHORT)  # fmt: skip
    seeds = [p["noise_seed"] for p in cfg.points()]
    assert all(isinstance(s, int) and 10 <= s < 20 for s in seeds) and len(set(seeds)) > 3
    assert SweepConfig.from_dict(cfg.to_dict()).points() == cfg.points()


# ---------------------------------------------------------------------------------------------------------------
# single runs


def test_full_row_has_every_column_and_the_effort_groups_with_units() -> None:
    tiago = run_point(single(robot="tiago"))
    assert set(tiago) == set(FULL_COLUMNS) and tiago["status"] == "ok" and tiago["error"] == ""
    assert tiago["outcome"] in ("within limits", "limits broken") and tiago["failed_at_s"] is None
    # TIAGo: wheels [N m], revolute arm joints [N m], its prismatic torso lift [N] (which carries the arm's weight)
    assert tiago["wheel_peak_torque_nm"] > 0.0 and tiago["arm_peak_torque_nm"] > 0.0
    assert tiago["arm_peak_force_n"] > tiago["arm_peak_torque_nm"]
    assert 0.0 <= tiago["ee_rms_after_settle_m"] <= tiago["ee_max_after_settle_m"]
    assert 0.0 < tiago["min_manipulability_ratio"] <= 1.01
    assert tiago["qp_active_share"] is None  # no limited law without limits
    assert 0.0 < tiago["simulation_wall_s"] <= tiago["wall_time_s"]
    paper = run_point(single(robot="paper"))
    assert paper["status"] == "ok" and paper["arm_peak_force_n"] is None and paper["arm_peak_torque_nm"] > 0.0


def test_urdf_limits_keep_the_figure_eight_within_them() -> None:
    """On the figure-eight at 1 m/s the unconstrained law breaks TIAGo's URDF limits, the limited law does not."""
    free = run_point(single(robot="tiago", path="figure8", speed_m_s=1.0, duration_s=1.0))
    limited = run_point(single(robot="tiago", path="figure8", speed_m_s=1.0, duration_s=1.0, limits="urdf"))
    assert free["outcome"] == "limits broken" and free["limit_violations"] > 0
    assert max(free["worst_effort_ratio"], free["worst_rate_ratio"]) > 1.0
    assert limited["outcome"] == "within limits" and limited["limit_violations"] == 0
    assert limited["worst_effort_ratio"] <= 1.0 + 1e-6 and limited["worst_rate_ratio"] <= 1.0 + 1e-6
    assert 0.0 < limited["qp_active_share"] <= 1.0


def test_failed_full_run_is_a_row_with_its_time() -> None:
    """Stiff end-effector gains at 100 Hz make the held torques diverge: a failed row, not an exception."""
    row = run_point(single(robot="paper", ee_kp=1e6, ee_kd=2e3, control_rate_hz=100.0, duration_s=1.0))
    assert row["status"] == "failed" and row["outcome"] == "failed" and row["error_type"] == "SimulationError"
    assert 0.0 < row["failed_at_s"] < 1.0 and "control_rate_hz" in row["error"] and "\n" not in row["error"]
    assert row["ee_rms_after_settle_m"] is None and row["limit_violations"] is None


def test_robot_is_loaded_once_per_process_and_faults_leave_it_alone(monkeypatch: pytest.MonkeyPatch) -> None:
    loads: list[str] = []
    real = full_point.whole_body_setup

    def counting(name: str) -> object:
        loads.append(name)
        return real(name)

    monkeypatch.setattr(full_point, "whole_body_setup", counting)
    full_point.robot_setup.cache_clear()
    full_point.robot_limits.cache_clear()
    try:
        nominal = run_point(single(robot="tiago"))
        faulty = run_point(single(robot="tiago", payload_kg=2.0, wheel_radius_error=0.03, limits="urdf"))
        again = run_point(single(robot="tiago"))
    finally:
        full_point.robot_setup.cache_clear()
        full_point.robot_limits.cache_clear()
    assert loads == ["tiago"]
    assert comparable([again]) == comparable([nominal])  # the payload run did not change the cached robot
    assert faulty["ee_rms_after_settle_m"] > 2.0 * nominal["ee_rms_after_settle_m"]


# ---------------------------------------------------------------------------------------------------------------
# executors, resumption


def test_process_pool_and_dask_give_identical_full_tables(tmp_path: Path) -> None:
    distributed = pytest.importorskip("distributed")
    cfg = tiago_grid()
    local = run_sweep(cfg, tmp_path / "pool", workers=2, progress=False)
    with (
        distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster,
        distributed.Client(cluster) as client,
    ):
        remote = run_sweep(cfg, tmp_path / "dask", executor=client.get_executor(), progress=False)
    assert len(local.ran) == len(remote.ran) == 4 and local.n_failed == remote.n_failed == 0
    assert local.comparable() == remote.comparable()
    assert comparable(read_table(local.csv)) == comparable(read_table(remote.csv)) == local.comparable()
    machine = [FULL_COLUMNS.index(c) for c in MACHINE_COLUMNS]
    pool_text = [[c for i, c in enumerate(row) if i not in machine] for row in csv_rows(local.csv)]
    dask_text = [[c for i, c in enumerate(row) if i not in machine] for row in csv_rows(remote.csv)]
    assert pool_text == dask_text and tuple(csv_rows(local.csv)[0]) == FULL_COLUMNS
    by_payload = {(r["payload_kg"], r["wheel_radius_error"]): r for r in local.rows}
    assert by_payload[(1.5, 0.02)]["ee_rms_after_settle_m"] > by_payload[(0.0, 0.02)]["ee_rms_after_settle_m"]
    assert (tmp_path / "pool" / "distribution.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert not (tmp_path / "pool" / "overview.png").exists()


class CountingExecutor(cf.Executor):
    """Runs jobs at once in this process and remembers which points it ran, and in how many jobs."""

    def __init__(self) -> None:
        self.points: list[str] = []
        self.jobs = 0

    def submit(self, fn: Any, /, *args: Any, **kwargs: Any) -> cf.Future[Any]:
        self.points += [p["point_id"] for p in args[0]]
        self.jobs += 1
        fut: cf.Future[Any] = cf.Future()
        fut.set_result(fn(*args, **kwargs))
        return fut


def test_resuming_a_half_finished_full_sweep_runs_only_the_missing_points(tmp_path: Path) -> None:
    cfg = tiago_grid()
    first = CountingExecutor()
    full = run_sweep(cfg, tmp_path, executor=first, progress=False, figure=False)
    assert sorted(first.points) == sorted(p["point_id"] for p in cfg.points()) and first.jobs == 4
    header, *rows = csv_rows(full.csv)
    kept = [rows[0], rows[3]]
    full.csv.write_text(csv_text([header, *kept]), encoding="utf-8")  # half the table is gone
    again = CountingExecutor()
    resumed = run_sweep(cfg, tmp_path, executor=again, progress=False, figure=False, batch=2)
    assert sorted(again.points) == sorted([rows[1][1], rows[2][1]]) and again.jobs == 1
    assert resumed.skipped == 2 and resumed.comparable() == full.comparable()
    done = CountingExecutor()
    assert run_sweep(cfg, tmp_path, executor=done, progress=False, figure=False).ran == () and done.points == []
    batched = CountingExecutor()
    whole = run_sweep(cfg, tmp_path / "batched", executor=batched, progress=False, figure=False, batch=3)
    assert batched.jobs == 2 and whole.comparable() == full.comparable()
    with pytest.raises(InputError, match="batch must be an integer >= 1"):
        run_sweep(cfg, tmp_path / "x", executor=done, progress=False, batch=0)


def test_a_directory_holds_one_mode(tmp_path: Path) -> None:
    paper = SweepConfig.grid({"path_angle_deg": [90.0]}, duration_s=0.5, control_rate_hz=200.0)
    with cf.ThreadPoolExecutor(1) as ex:
        run_sweep(paper, tmp_path, executor=ex, progress=False, figure=False)
        assert csv_rows(tmp_path / "results.csv")[0] == list(COLUMNS)
        with pytest.raises(InputError, match="holds a paper-mode sweep and the configuration is a full-mode one"):
            run_sweep(tiago_grid(), tmp_path, executor=ex, progress=False)


# ---------------------------------------------------------------------------------------------------------------
# distribution numbers and figure


def _synthetic_rows(n: int = 40) -> list[dict]:
    """Rows whose error is 2e-3 * payload + 5e-2 * radius error + 1e-3 [m], with a failed row."""
    rng = np.random.default_rng(5)
    rows = []
    for i in range(n):
        a, b = float(rng.uniform(0.0, 3.0)), float(rng.uniform(-0.03, 0.03))
        err = 2e-3 * a + 5e-2 * b + 1e-3
        outcome = "within limits" if i % 2 else "limits broken"
        rows.append({"status": "ok", "outcome": outcome, "payload_kg": a, "wheel_radius_error": b,
                     "ee_rms_after_settle_m": err})  # fmt: skip
    rows.append({"status": "failed", "outcome": "failed", "payload_kg": 1.0, "wheel_radius_error": 0.0,
                 "ee_rms_after_settle_m": None})  # fmt: skip
    return rows


def test_quantiles_and_sensitivities() -> None:
    rows = _synthetic_rows()
    errors = np.array([r["ee_rms_after_settle_m"] for r in rows if r["status"] == "ok"])
    q = quantiles(errors)
    assert q.n == 40 and q.worst == errors.max()
    assert q.median == pytest.approx(np.median(errors)) and q.p95 == pytest.approx(np.percentile(errors, 95))
    assert np.isnan(quantiles([]).median)
    joint = joint_slopes(rows, ["payload_kg", "wheel_radius_error"])
    assert joint["payload_kg"] == pytest.approx(2e-3, rel=1e-9)
    assert joint["wheel_radius_error"] == pytest.approx(5e-2, rel=1e-9)
    sens = sensitivities(rows, ["payload_kg", "wheel_radius_error"])
    assert sens["payload_kg"].rank_correlation > 0.8 and len(sens["payload_kg"].bins) == 5
    assert sum(b.stats.n for b in sens["payload_kg"].bins) == 40
    assert sens["payload_kg"].median_change > 0.0
    x = np.arange(6.0)
    assert rank_correlation(x, x**3) == pytest.approx(1.0) and rank_correlation(x, -x) == pytest.approx(-1.0)
    # a grid axis gets one bin per value
    grid = [{"status": "ok", "ee_kp": k, "ee_rms_after_settle_m": 1.0 / k + j} for k in (10.0, 100.0) for j in (0, 1)]
    bins = sensitivity(grid, "ee_kp").bins
    assert [(b.low, b.stats.n) for b in bins] == [(10.0, 2), (100.0, 2)]
    assert bins[0].stats.median == pytest.approx(0.6) and bins[1].stats.median == pytest.approx(0.51)


def test_distribution_figure_with_failures(tmp_path: Path) -> None:
    rows = _synthetic_rows()
    out = plot_distribution(rows, tmp_path / "d" / "f.png", parameters=["payload_kg", "wheel_radius_error"],
                            random=True, title="t")  # fmt: skip
    assert out.read_bytes()[:4] == b"\x89PNG"
    only_cdf = plot_distribution(rows[-1:], tmp_path / "g.png", parameters=[], random=True)
    assert only_cdf.read_bytes()[:4] == b"\x89PNG"


def test_statistics_and_cli_summary(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    cfg = {
        "name": "small", "mode": "full", "robot": "paper", "path": "circle", "sampling": "random", "samples": 3,
        "seed": 4, "parameters": {"payload_kg": {"low": 0.0, "high": 2.0}}, **SHORT,
    }  # fmt: skip
    path = tmp_path / "c.json"
    path.write_text(json.dumps(cfg), encoding="utf-8")
    assert main([str(path), "--out", str(tmp_path / "o"), "--workers", "1", "--no-progress"]) == 0
    out = capsys.readouterr().out
    assert "full mode, paper on the circle path" in out and "distribution.png" in out
    rows = read_table(tmp_path / "o" / "results.csv")
    q = quantiles([r["ee_rms_after_settle_m"] for r in rows])
    assert f"ee_rms_after_settle_m over 3 ok runs: median {q.median:.3g}, p95 {q.p95:.3g}, worst {q.worst:.3g}" in out
    assert "ee_rms_after_settle_m vs payload_kg: Spearman rho" in out
    with cf.ThreadPoolExecutor(1) as ex:
        result = run_sweep(SweepConfig.from_dict(cfg), tmp_path / "o", executor=ex, progress=False, figure=False)
    assert result.ran == () and result.statistics()["ee_rms_after_settle_m"] == q
    assert set(result.sensitivities()) == {"payload_kg"}
