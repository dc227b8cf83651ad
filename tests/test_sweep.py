"""Parameter sweeps: configuration, single runs, executors, resumption, failures, CLI."""

from __future__ import annotations

import concurrent.futures as cf
import csv
import io
import json
from pathlib import Path

import pytest

from mobman.errors import InputError
from mobman.studies.sweep import (
    COLUMNS,
    DEFAULTS,
    PARAMETERS,
    SweepConfig,
    add_cli,
    comparable,
    main,
    point_id,
    read_table,
    run_point,
    run_sweep,
)
from mobman.studies.sweep.runner import _Pending

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "sweep_backward_motion.json"

#: Short runs: 1 s at 200 Hz take ~0.2 s each.
SHORT = {"duration_s": 1.0, "control_rate_hz": 200.0}


def small_config() -> SweepConfig:
    """Six points, two of which fail (Pr on the axle line)."""
    return SweepConfig.grid({"path_angle_deg": [90.0, -45.0, 180.0], "x_r": [0.8, -0.3]}, **SHORT)


def csv_rows(path: Path) -> list[list[str]]:
    with path.open(newline="", encoding="utf-8") as fh:
        return list(csv.reader(fh))


def csv_text(rows: list[list[str]]) -> str:
    buf = io.StringIO()
    csv.writer(buf, lineterminator="\n").writerows(rows)
    return buf.getvalue()


# ---------------------------------------------------------------------------------------------------------------
# configuration


def test_grid_expands_to_the_cartesian_product_with_defaults() -> None:
    cfg = SweepConfig.grid(
        {"x_r": [0.6, 0.8], "path_angle_deg": {"start": -90, "stop": 90, "step": 45}, "kp": 9.0}, **SHORT
    )
    pts = cfg.points()
    assert cfg.n_points == len(pts) == 10
    assert cfg.varied() == ("x_r", "path_angle_deg")
    assert [p["index"] for p in pts] == list(range(10))
    assert {(p["x_r"], p["path_angle_deg"]) for p in pts} == {
        (x, a) for x in (0.6, 0.8) for a in (-90.0, -45.0, 0.0, 45.0, 90.0)
    }
    for p in pts:
        assert p["kp"] == 9.0
        assert p["y_r"] == DEFAULTS["y_r"] and p["speed_m_s"] == DEFAULTS["speed_m_s"] and p["kd"] == DEFAULTS["kd"]
        assert p["duration_s"] == 1.0 and p["control_rate_hz"] == 200.0 and p["settle_time_s"] == 0.5
    assert len({p["point_id"] for p in pts}) == 10


def test_start_stop_step_includes_stop_without_round_off() -> None:
    cfg = SweepConfig.grid({"x_r": {"start": 0.2, "stop": 1.0, "step": 0.1}})
    assert dict(cfg.parameters)["x_r"] == (0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0)


def test_random_sampling_is_seeded_in_range_and_extends() -> None:
    ranges = {"path_angle_deg": {"low": -180, "high": 180}, "x_r": {"low": 0.2, "high": 1.0}, "kd": 6.0}
    a = SweepConfig.random(ranges, samples=8, seed=3, **SHORT).points()
    b = SweepConfig.random(ranges, samples=8, seed=3, **SHORT).points()
    c = SweepConfig.random(ranges, samples=12, seed=3, **SHORT).points()
    d = SweepConfig.random(ranges, samples=8, seed=4, **SHORT).points()
    assert a == b
    assert c[:8] == a  # more samples extend the list
    assert [p["point_id"] for p in a] != [p["point_id"] for p in d]
    for p in a:
        assert -180 <= p["path_angle_deg"] < 180 and 0.2 <= p["x_r"] < 1.0
        assert p["kd"] == 6.0 and p["y_r"] == DEFAULTS["y_r"]
    assert len({p["x_r"] for p in a}) == 8
    # adding a ranged parameter leaves the other parameters' draws alone
    more = SweepConfig.random({**ranges, "kp": {"low": 1, "high": 9}}, samples=8, seed=3, **SHORT).points()
    assert [p["x_r"] for p in more] == [p["x_r"] for p in a]


def test_json_round_trip(tmp_path: Path) -> None:
    cfg = SweepConfig.random({"y_r": {"low": -0.5, "high": 0.5}, "speed_m_s": 0.3}, samples=5, seed=1, name="r")
    path = tmp_path / "c.json"
    path.write_text(json.dumps(cfg.to_dict()), encoding="utf-8")
    again = SweepConfig.from_json(path)
    assert again == cfg
    assert again.points() == cfg.points()


def test_example_config_loads() -> None:
    cfg = SweepConfig.from_json(EXAMPLE)
    assert cfg.sampling == "grid" and cfg.n_points == 24 * 5 * 3
    assert set(cfg.varied()) == {"path_angle_deg", "x_r", "y_r"}


@pytest.mark.parametrize(
    ("data", "message"),
    [
        ({"parameters": {"x_r": [0.8]}, "duratoin_s": 2}, "unknown key(s) 'duratoin_s'"),
        ({"parameters": {"z_r": [0.1]}}, "unknown sweep parameter 'z_r'"),
        ({"parameters": {"x_r": []}}, "parameters.x_r: the list of values is empty"),
        ({"parameters": {"x_r": [0.8, "far"]}}, "parameters.x_r[1] must be a number, got 'far'"),
        ({"parameters": {"x_r": [0.8, 0.8]}}, "values repeat"),
        ({"parameters": {"speed_m_s": [0.5, -1.0]}}, "parameters.speed_m_s value must be > 0"),
        ({"parameters": {"kp": 0}}, "parameters.kp value must be > 0"),
        ({"parameters": {"x_r": {"start": 0, "stop": 1}}}, "needs exactly the keys start, stop, step"),
        ({"parameters": {"x_r": {"start": 0, "stop": 1, "step": -0.1}}}, "does not lead from start"),
        ({"parameters": {"x_r": True}}, "must be a number, got True"),
        ({"parameters": [0.8]}, "parameters must be a JSON object"),
        ({"sampling": "sobol"}, "sampling must be one of"),
        ({"sampling": "random", "parameters": {"x_r": {"low": 0, "high": 1}}}, "needs samples >= 1"),
        ({"sampling": "random", "samples": 4, "parameters": {"x_r": [0.1, 0.2]}}, "not a list"),
        ({"sampling": "random", "samples": 4, "parameters": {"x_r": {"low": 1, "high": 0}}}, "low must be < high"),
        ({"sampling": "random", "samples": 4, "parameters": {"kd": {"low": -1, "high": 2}}}, "must lie in (0, inf)"),
        ({"sampling": "random", "samples": 2.5}, "samples must be an integer"),
        ({"samples": 3}, "samples is for random sampling"),
        ({"seed": -1}, "seed must be an integer >= 0"),
        ({"duration_s": 0}, "duration_s must be > 0"),
        ({"control_rate_hz": "fast"}, "control_rate_hz must be a number"),
        ({"duration_s": 1, "settle_time_s": 2}, "settle_time_s must lie in [0, duration_s = 1.0]"),
        ({"name": ""}, "name must be a non-empty string"),
    ],
)
def test_bad_configurations_are_refused_with_clear_messages(data: dict, message: str) -> None:
    with pytest.raises(InputError) as info:
        SweepConfig.from_dict(data)
    assert message in str(info.value)


def test_from_json_reports_the_file(tmp_path: Path) -> None:
    bad = tmp_path / "bad.json"
    bad.write_text('{"parameters": {"x_r": [0.8,]}}', encoding="utf-8")
    with pytest.raises(InputError, match=r"bad\.json is not valid JSON: .* line 1"):
        SweepConfig.from_json(bad)
    with pytest.raises(InputError, match="sweep configuration .* does not exist"):
        SweepConfig.from_json(tmp_path / "missing.json")
    wrong = tmp_path / "wrong.json"
    wrong.write_text('{"parameters": {"x_r": [0.8]}, "workers": 4}', encoding="utf-8")
    with pytest.raises(InputError, match=r"wrong\.json: unknown key\(s\) 'workers'"):
        SweepConfig.from_json(wrong)
    with pytest.raises(InputError, match="must be a JSON object"):
        SweepConfig.from_dict([1, 2])  # type: ignore[arg-type]


def test_point_id_is_stable_and_ignores_index() -> None:
    base = {**DEFAULTS, "duration_s": 10.0, "control_rate_hz": 1000.0, "settle_time_s": 5.0}
    assert (
        point_id(base)
        == point_id({**base, "index": 7})
        == point_id({k: int(v) if v == int(v) else v for k, v in base.items()})
    )
    assert point_id({**base, "x_r": 0.0}) == point_id({**base, "x_r": -0.0})
    assert point_id({**base, "kp": 4.000001}) != point_id(base)
    assert point_id({**base, "duration_s": 4.0}) != point_id(base)
    assert point_id(base) == "9a045321dadfd36f"  # fixed format: tables stay resumable across versions
    with pytest.raises(InputError, match="lacks|missing"):
        point_id({"x_r": 0.8})


# ---------------------------------------------------------------------------------------------------------------
# single runs


def _point(**overrides: float) -> dict:
    cfg = SweepConfig.grid(
        {k: [v] for k, v in overrides.items() if k in PARAMETERS}, duration_s=2.0, control_rate_hz=500.0
    )
    return cfg.points()[0]


def test_backward_motion_as_in_the_paper() -> None:
    """Default Pr: along +Y P0 moves backward for about a second, at -45 deg it never does."""
    case_i = run_point(_point(path_angle_deg=90.0))
    case_ii = run_point(_point(path_angle_deg=-45.0))
    assert case_i["status"] == case_ii["status"] == "ok"
    assert case_i["backward_motion_s"] > 0.5
    assert case_i["backward_motion_start_s"] is not None and case_i["backward_motion_start_s"] < 0.1
    assert case_ii["backward_motion_s"] == 0.0 and case_ii["backward_motion_start_s"] is None
    for row in (case_i, case_ii):
        assert set(row) == set(COLUMNS)
        # e'' + 4 e' + 4 e = 0 with e(0) = 0, e'(0) = 0.5 m/s: e(2 s) = 0.5 * 2 * exp(-4)
        assert row["final_error_m"] == pytest.approx(0.5 * 2.0 * 2.718281828**-4, rel=0.05)
        assert 0.9 < row["min_manipulability_ratio"] <= 1.0
        assert row["peak_torque_nm"] > 0.0 and row["wall_time_s"] > 0.0


def test_backward_motion_follows_the_ray_from_p0_through_pr() -> None:
    """P0 reverses iff the path leaves more than 90 deg from the ray P0 -> Pr, and mirroring the
    scenario about the X axis (y_r -> -y_r, angle -> -angle) leaves the backward time unchanged."""

    def back(**kw: float) -> float:
        row = run_point(SweepConfig.grid({k: [v] for k, v in kw.items()}, **SHORT).points()[0])
        assert row["status"] == "ok"
        return float(row["backward_motion_s"])

    # y_r = 0: the ray is the heading, so 80 deg keeps P0 going forward and 100 deg reverses it
    assert back(y_r=0.0, path_angle_deg=80.0) == 0.0
    assert back(y_r=0.0, path_angle_deg=100.0) > 0.2
    # default Pr (0.8, -0.5): the ray points at atan2(-0.5, 0.3 + 0.8) = -24.4 deg
    assert back(path_angle_deg=60.0) == 0.0 and back(path_angle_deg=-110.0) == 0.0
    assert back(path_angle_deg=70.0) > 0.0 and back(path_angle_deg=-120.0) > 0.0
    assert back(y_r=0.5, path_angle_deg=-90.0) == pytest.approx(back(y_r=-0.5, path_angle_deg=90.0), abs=0.051)


def test_failing_points_are_rows_not_exceptions() -> None:
    axle = run_point(_point(x_r=-0.3))
    assert axle["status"] == "failed" and axle["error_type"] == "SingularityError"
    assert "axle line" in axle["error"] and axle["backward_motion_s"] is None
    far = run_point(_point(x_r=2.0))
    assert far["status"] == "failed" and far["error_type"] == "ReachError"
    assert "the arm reaches [0.0000, 1.0000] m" in far["error"] and far["failed_at_s"] == 0.0
    with pytest.raises(InputError, match="lacks"):
        run_point({"x_r": 0.8})


# ---------------------------------------------------------------------------------------------------------------
# executors, table, resumption


def test_process_pool_and_dask_give_identical_tables(tmp_path: Path) -> None:
    distributed = pytest.importorskip("distributed")
    cfg = small_config()
    local = run_sweep(cfg, tmp_path / "pool", workers=2, progress=False)
    with (
        distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster,
        distributed.Client(cluster) as client,
    ):
        remote = run_sweep(cfg, tmp_path / "dask", executor=client.get_executor(), progress=False)
        # the same cluster by address: drop one row, the sweep connects and runs just that point
        header, *rows = csv_rows(remote.csv)
        remote.csv.write_text(csv_text([header, *rows[1:]]), encoding="utf-8")
        by_address = run_sweep(cfg, tmp_path / "dask", scheduler=cluster.scheduler_address, progress=False)
    assert by_address.ran == (rows[0][1],) and by_address.comparable() == remote.comparable()
    assert local.workers == 2 and remote.workers is None
    assert local.executor == "2 local worker process(es)" and remote.executor == "ClientExecutor"
    assert by_address.executor == f"the Dask scheduler at {cluster.scheduler_address}"
    assert len(local.ran) == len(remote.ran) == 6
    assert [r["index"] for r in local.rows] == list(range(6))
    assert local.comparable() == remote.comparable()
    assert comparable(read_table(local.csv)) == comparable(read_table(remote.csv)) == local.comparable()
    wall = COLUMNS.index("wall_time_s")
    pool_text = [row[:wall] for row in csv_rows(local.csv)]
    dask_text = [row[:wall] for row in csv_rows(remote.csv)]
    assert pool_text == dask_text
    statuses = {(r["path_angle_deg"], r["x_r"]): r["status"] for r in local.rows}
    assert statuses[(90.0, -0.3)] == "failed" and statuses[(90.0, 0.8)] == "ok"
    assert local.n_failed == 3
    assert json.loads((tmp_path / "pool" / "config.json").read_text()) == cfg.to_dict()
    assert (tmp_path / "pool" / "overview.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_resume_runs_only_missing_points(tmp_path: Path) -> None:
    cfg = small_config()
    out = tmp_path / "sweep"
    with cf.ThreadPoolExecutor(2) as ex:
        full = run_sweep(cfg, out, executor=ex, progress=False, figure=False)
    assert len(full.ran) == 6 and full.skipped == 0

    # delete two rows and truncate a third, as an interrupted sweep would leave it
    header, *rows = csv_rows(full.csv)
    dropped = {rows[1][1], rows[4][1]}
    kept = [r for r in rows if r[1] not in dropped]
    full.csv.write_text(csv_text([header, *kept[:-1]]) + csv_text([kept[-1]])[:25], encoding="utf-8")
    truncated = kept[-1][1]
    assert {r["point_id"] for r in read_table(full.csv)} == {r[1] for r in kept[:-1]}

    with cf.ThreadPoolExecutor(2) as ex:
        again = run_sweep(cfg, out, executor=ex, progress=False, figure=False)
    assert set(again.ran) == dropped | {truncated}
    assert again.skipped == 3
    assert again.comparable() == full.comparable()
    assert comparable(read_table(full.csv)) == full.comparable()

    # nothing left to do: no executor is started, nothing runs
    third = run_sweep(cfg, out, progress=False, figure=False)
    assert third.ran == () and third.skipped == 6 and third.comparable() == full.comparable()
    assert "none left to run, 6 already in the table; 3 failed" in third.summary()


def test_changed_config_keeps_foreign_rows_aside(tmp_path: Path) -> None:
    out = tmp_path / "s"
    with cf.ThreadPoolExecutor(2) as ex:
        first = run_sweep(
            SweepConfig.grid({"path_angle_deg": [0.0, 90.0]}, **SHORT), out, executor=ex, progress=False, figure=False
        )
        second = run_sweep(
            SweepConfig.grid({"path_angle_deg": [90.0, 180.0]}, **SHORT), out, executor=ex, progress=False, figure=False
        )
    assert second.skipped == 1 and len(second.ran) == 1
    assert [r["path_angle_deg"] for r in second.rows] == [90.0, 180.0]
    assert second.rows[0]["backward_motion_s"] == first.rows[1]["backward_motion_s"]
    assert [r["path_angle_deg"] for r in read_table(out / "results_unused.csv")] == [0.0]
    assert first.set_aside == 0 and second.set_aside == 1
    assert f"set aside: 1 rows of points this configuration no longer has, in {out / 'results_unused.csv'}" in (
        second.summary()
    )


def test_foreign_table_and_bad_arguments_are_refused(tmp_path: Path) -> None:
    (tmp_path / "results.csv").write_text("a,b\n1,2\n", encoding="utf-8")
    with pytest.raises(InputError, match="not a mobman sweep table"):
        run_sweep(small_config(), tmp_path, progress=False)
    with cf.ThreadPoolExecutor(1) as ex, pytest.raises(InputError, match="at most one of executor"):
        run_sweep(small_config(), tmp_path / "x", executor=ex, scheduler="tcp://127.0.0.1:1", progress=False)
    with pytest.raises(InputError, match="workers must be an integer >= 1"):
        run_sweep(small_config(), tmp_path / "y", workers=0, progress=False)


def test_unreachable_scheduler_is_a_clear_error() -> None:
    pytest.importorskip("distributed")
    from mobman.errors import MobmanError
    from mobman.studies.sweep import dask_executor

    with pytest.raises(MobmanError, match="cannot connect to the Dask scheduler at tcp://127.0.0.1:1"):
        dask_executor("tcp://127.0.0.1:1", timeout_s=0.5)


def test_parquet_copy_when_pyarrow_is_installed(tmp_path: Path) -> None:
    pq = pytest.importorskip("pyarrow.parquet")
    cfg = SweepConfig.grid({"path_angle_deg": [90.0], "x_r": [0.8, -0.3]}, **SHORT)
    with cf.ThreadPoolExecutor(2) as ex:
        res = run_sweep(cfg, tmp_path, executor=ex, progress=False, figure=False)
    assert res.parquet is not None
    table = pq.read_table(res.parquet).to_pylist()
    assert [r["status"] for r in table] == ["ok", "failed"]
    assert table[0]["backward_motion_s"] == res.rows[0]["backward_motion_s"]


# ---------------------------------------------------------------------------------------------------------------
# command line


def test_cli(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    import argparse

    parser = argparse.ArgumentParser()
    sub = parser.add_subparsers(dest="command")
    add_cli(sub)
    args = parser.parse_args(["sweep", "c.json", "--out", "o", "--workers", "3", "--no-progress"])
    assert (args.config, args.out, args.workers, args.progress, args.scheduler) == ("c.json", "o", 3, False, None)

    cfg = tmp_path / "c.json"
    cfg.write_text(json.dumps({"parameters": {"path_angle_deg": [90, -45]}, **SHORT}), encoding="utf-8")
    assert main([str(cfg), "--out", str(tmp_path / "o"), "--workers", "1", "--no-progress"]) == 0
    out = capsys.readouterr().out
    assert "2 points, 2 run now on 1 local worker process(es), 0 already in the table; 0 failed" in out
    assert "runs/s" in out and "overview.png" in out

    cfg.write_text(json.dumps({"parameters": {"x_r": "near"}}), encoding="utf-8")
    assert main([str(cfg), "--out", str(tmp_path / "o2"), "--no-progress"]) == 2
    assert "parameters.x_r must be a number, got 'near'" in capsys.readouterr().err


def test_python_m_runs_the_sweep_command() -> None:
    """``python -m mobman.studies.sweep`` (the package's ``__main__``) is the ``sweep`` command."""
    import subprocess
    import sys

    done = subprocess.run(
        [sys.executable, "-m", "mobman.studies.sweep", "--help"], capture_output=True, text=True, check=False
    )
    assert done.returncode == 0, done.stderr
    assert done.stdout.startswith("usage: python -m mobman.studies.sweep sweep [-h] --out OUT")


class InterruptedExecutor(cf.Executor):
    """Runs jobs at once in this process; the job number ``stop_at`` is 'interrupted' (Ctrl-C)."""

    def __init__(self, stop_at: int):
        self.stop_at = stop_at
        self.calls = 0

    def submit(self, fn, /, *args, **kwargs):  # type: ignore[no-untyped-def]
        fut: cf.Future = cf.Future()
        self.calls += 1
        if self.calls >= self.stop_at:
            fut.set_exception(KeyboardInterrupt())
        else:
            fut.set_result(fn(*args, **kwargs))
        return fut


def test_interrupted_sweep_keeps_finished_rows_and_resumes(tmp_path: Path) -> None:
    cfg = small_config()
    with pytest.raises(KeyboardInterrupt):
        run_sweep(cfg, tmp_path, executor=InterruptedExecutor(stop_at=4), progress=False)
    first = read_table(tmp_path / "results.csv")
    assert len(first) <= 3  # rows of the runs finished before the interruption (order of completion varies)
    ex = InterruptedExecutor(stop_at=10**6)
    res = run_sweep(cfg, tmp_path, executor=ex, progress=False, figure=False)
    assert ex.calls == len(res.ran) == 6 - len(first) and res.skipped == len(first)
    assert set(res.ran).isdisjoint(r["point_id"] for r in first)
    assert [r["index"] for r in res.rows] == list(range(6))
    assert {r["point_id"] for r in res.rows} == {p["point_id"] for p in cfg.points()}


def test_overview_of_random_points_is_a_scatter(tmp_path: Path) -> None:
    from mobman.studies.sweep import plot_overview

    rows = [
        {
            "path_angle_deg": 10.0 * i,
            "x_r": 0.2 + 0.05 * i,
            "y_r": 0.1 * i,
            "status": "ok" if i % 3 else "failed",
            "backward_motion_s": 0.1 * i if i % 3 else None,
        }
        for i in range(9)
    ]
    path = plot_overview(rows, tmp_path / "f" / "o.png", title="random")
    assert path.read_bytes()[:4] == b"\x89PNG"


def test_the_overviews_colour_bar_says_when_p0_moved_backward_all_the_run(tmp_path: Path, monkeypatch) -> None:
    """Cells as long as the run are a lower bound: the colour bar's top tick says 'all the run' (it read as a scale
    that saturated below its largest cells)."""
    from matplotlib.figure import Figure

    from mobman.studies.sweep import plot_overview

    drawn = []
    monkeypatch.setattr(Figure, "savefig", lambda fig, *a, **k: drawn.append(fig))
    rows = [
        {"path_angle_deg": a, "x_r": x, "y_r": 0.0, "status": "ok", "duration_s": 4.0,
         "backward_motion_s": 3.98 if a == 180.0 else 0.5 * x}
        for a in (90.0, 180.0) for x in (0.2, 0.4)
    ]  # fmt: skip
    plot_overview(rows, tmp_path / "o.png", title="grid")
    bar = next(ax for ax in drawn[0].axes if ax.get_ylabel() == "P0 backward-motion duration [s]")
    assert bar.get_yticklabels()[-1].get_text() == "3.98 (all the run)"
    for r in rows:
        r["backward_motion_s"] = 1.0
    plot_overview(rows, tmp_path / "o.png", title="grid")
    bar = next(ax for ax in drawn[1].axes if ax.get_ylabel() == "P0 backward-motion duration [s]")
    assert bar.get_yticklabels()[-1].get_text() == "1"


def test_a_large_sweep_makes_its_points_as_it_takes_them(tmp_path: Path) -> None:
    """A random sweep at the 1,000,000-point cap: taking its first pending points makes those points only (their
    ids recorded, nothing beyond), and they are the points of the 3-sample sweep with the same seed. The runner
    takes points as it submits jobs, a window at a time (before, it made all million first: 42 s and 3.3 GB)."""
    ranges = {"x_r": {"low": 0.2, "high": 1.0}, "y_r": {"low": -0.5, "high": 0.5}}
    big = SweepConfig.random(ranges, samples=1_000_000, seed=3, **SHORT)
    pending = _Pending(big, {})
    first = pending.take(3)
    assert first == SweepConfig.random(ranges, samples=3, seed=3, **SHORT).points()
    assert list(pending.index.values()) == [0, 1, 2] and pending.skipped == 0
    done = {first[0]["point_id"]: {}, first[2]["point_id"]: {}}
    again = _Pending(big, done)  # points found done are skipped and counted, in order
    assert again.take(1) == [first[1]]
    assert again.skipped == 1 and list(again.index.values()) == [0, 1]
    fourth = again.take(1)[0]
    assert fourth["index"] == 3 and again.skipped == 2 and len(again.index) == 4
