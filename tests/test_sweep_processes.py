"""Sweeps and their processes: none left behind by kill -9 or SIGTERM, lost Dask jobs as failed rows, a scheduler
with no workers stopping the sweep with a message."""

from __future__ import annotations

import concurrent.futures as cf
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from mobman.errors import MobmanError
from mobman.studies.sweep import SweepConfig, read_table, run_sweep

#: A sweep long enough to be killed while its workers run: 40 points of 60 s at 1 kHz (about 1 s each).
LONG = {"duration_s": 60.0, "control_rate_hz": 1000.0}


def _descendants(pid: int) -> set[int]:
    """Every process below ``pid`` (children, theirs, ...), from /proc."""
    children: dict[int, list[int]] = {}
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            children.setdefault(int(fields[1]), []).append(int(entry.name))
    found, todo = set(), [pid]
    while todo:
        for child in children.get(todo.pop(), []):
            found.add(child)
            todo.append(child)
    return found


def _alive(pids: set[int]) -> set[int]:
    alive = set()
    for pid in pids:
        try:
            state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
        except OSError:
            continue
        if state != "Z":  # a zombie has ended (its parent, if any, has not reaped it)
            alive.add(pid)
    return alive


@pytest.mark.skipif(sys.platform != "linux", reason="the parent-death signal is Linux's")
@pytest.mark.parametrize("how", [signal.SIGKILL, signal.SIGTERM], ids=["kill -9", "SIGTERM"])
def test_a_killed_sweep_leaves_no_process_behind(tmp_path, how):
    config = tmp_path / "sweep.json"
    points = {"x_r": [0.6 + 0.01 * i for i in range(40)]}
    config.write_text(json.dumps({"sampling": "grid", **LONG, "parameters": points}))
    command = [sys.executable, "-m", "mobman.cli", "sweep", str(config), "--out", str(tmp_path / "out"), "--workers",
               "2", "--no-progress"]  # fmt: skip
    sweep = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        deadline = time.monotonic() + 60
        while len(_descendants(sweep.pid)) < 3 and time.monotonic() < deadline:  # two workers and a tracker
            time.sleep(0.1)
        time.sleep(1.0)  # the workers run their first points
        below = _descendants(sweep.pid)
        assert len(below) >= 2, below
        sweep.send_signal(how)
        sweep.wait(timeout=30)
        deadline = time.monotonic() + 10
        while _alive(below) and time.monotonic() < deadline:
            time.sleep(0.1)
        assert not _alive(below), [Path(f"/proc/{p}/cmdline").read_bytes()[:80] for p in _alive(below)]
    finally:
        sweep.kill()
    if how == signal.SIGTERM:
        err = sweep.stderr.read().decode() if sweep.stderr else ""
        assert "Traceback" not in err, err


class KilledWorker(Exception):
    """Stands for dask.distributed's: the executor lost a job (its workers died running it)."""


class LosingExecutor(cf.Executor):
    """Runs every job but the second, which it loses as Dask does when its workers die."""

    def __init__(self):
        self.calls = 0

    def submit(self, fn, /, *args, **kwargs):
        self.calls += 1
        future: cf.Future = cf.Future()
        if self.calls == 2:
            future.set_exception(KilledWorker("Attempted to run task run_points on 3 workers, all died"))
        else:
            future.set_result(fn(*args, **kwargs))
        return future


def test_a_job_the_executor_lost_is_a_failed_row_and_the_sweep_goes_on(tmp_path):
    cfg = SweepConfig.grid({"x_r": [0.6, 0.7, 0.8]}, duration_s=0.5, control_rate_hz=200.0)
    result = run_sweep(cfg, tmp_path, executor=LosingExecutor(), progress=False, figure=False)
    rows = read_table(tmp_path / "results.csv")
    assert len(rows) == len(result.rows) == 3
    lost = [r for r in rows if r["status"] == "failed"]
    assert len(lost) == 1 and lost[0]["error_type"] == "KilledWorker" and "all died" in lost[0]["error"]
    assert lost[0]["x_r"] == 0.7  # the point's own cells are kept


def test_a_scheduler_without_workers_stops_the_sweep_with_a_message(tmp_path, monkeypatch):
    distributed = pytest.importorskip("distributed")
    from mobman.studies.sweep import runner

    monkeypatch.setattr(runner, "STALL_POLL_S", 0.2)
    cfg = SweepConfig.grid({"x_r": [0.6, 0.7]}, duration_s=0.5, control_rate_hz=200.0)
    with distributed.LocalCluster(n_workers=0, processes=False, dashboard_address=None) as cluster:
        started = time.monotonic()
        with pytest.raises(MobmanError, match="has had no workers for 1 s"):
            run_sweep(cfg, tmp_path, scheduler=cluster.scheduler_address, progress=False, figure=False,
                      no_worker_timeout_s=1.0)  # fmt: skip
        assert time.monotonic() - started < 30
    assert os.path.exists(tmp_path / "results.csv")


def test_the_no_worker_timeout_is_a_flag_of_a_dask_sweep(tmp_path, capsys):
    from mobman.cli.app import main

    (tmp_path / "cfg.json").write_text('{"parameters": {"x_r": [0.6]}, "duration_s": 0.5}', encoding="utf-8")
    args = ["sweep", str(tmp_path / "cfg.json"), "--out", str(tmp_path / "o"), "--no-progress"]
    assert main([*args, "--no-worker-timeout", "5"]) == 2
    err = capsys.readouterr().err.strip().splitlines()[-1]
    assert err == "mobman: error: --no-worker-timeout applies to a sweep on a Dask --scheduler"
    assert main([*args, "--scheduler", "tcp://127.0.0.1:1", "--no-worker-timeout", "0"]) == 2
    assert "--no-worker-timeout must be > 0" in capsys.readouterr().err
