"""Running a sweep: the points missing from the table go to an executor.

Their rows come back into the table as they finish, and the output directory is brought up to date.
"""

from __future__ import annotations

import concurrent.futures as cf
import json
import math
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from mobman._validation import finite_float
from mobman.errors import InputError, MobmanError
from mobman.studies.sweep.config import SweepConfig
from mobman.studies.sweep.distribution import plot_distribution
from mobman.studies.sweep.executors import DASK_NO_WORKER_TIMEOUT_S, check_workers, open_engine
from mobman.studies.sweep.figure import plot_overview
from mobman.studies.sweep.full_point import with_preferred
from mobman.studies.sweep.point import run_points
from mobman.studies.sweep.schema import FULL_METRIC_COLUMNS, TABLE_COLUMNS
from mobman.studies.sweep.stats import EE_METRIC, Quantiles, Sensitivity, quantiles, sensitivities
from mobman.studies.sweep.table import (
    Appender,
    comparable,
    keep_unused,
    read_table,
    table_mode,
    write_parquet,
    write_table,
)

#: The full-mode metrics :meth:`SweepResult.statistics` describes [m].
STATISTICS_METRICS: tuple[str, ...] = ("ee_rms_after_settle_m", "ee_max_after_settle_m", "pr_rms_after_settle_m")


@dataclass(frozen=True)
class SweepResult:
    """What :func:`run_sweep` did.

    Attributes:
        config: the configuration.
        out_dir: the output directory.
        rows: every point's row, sorted by ``index`` (see :data:`COLUMNS`).
        ran: ``point_id`` of the points simulated by this call, in completion order.
        skipped: number of points found already done in ``results.csv``.
        elapsed_s: wall time of this call, executor start-up included [s].
        workers: number of local worker processes, or ``None`` (another executor, or nothing ran).
        executor: what ran the points, for messages (e.g. ``"2 local worker process(es)"``).
        figure: path of ``overview.png`` (paper mode) or ``distribution.png`` (full mode), or ``None``
            when not drawn.
        parquet: path of ``results.parquet``, or ``None`` without pyarrow.
        set_aside: rows of points the configuration no longer has, moved from the table into
            ``results_unused.csv`` by this call (a changed configuration).
    """

    config: SweepConfig
    out_dir: Path
    rows: tuple[dict[str, Any], ...]
    ran: tuple[str, ...]
    skipped: int
    elapsed_s: float
    workers: int | None = None
    executor: str = "nothing"
    figure: Path | None = None
    parquet: Path | None = None
    csv: Path = field(default=Path("results.csv"))
    set_aside: int = 0

    @property
    def n_failed(self) -> int:
        """Number of failed points in the table."""
        return sum(1 for r in self.rows if r["status"] == "failed")

    @property
    def runs_per_second(self) -> float:
        """Points simulated by this call per second of :attr:`elapsed_s` [1/s]."""
        return len(self.ran) / self.elapsed_s if self.elapsed_s > 0 else float("nan")

    def comparable(self) -> list[tuple[str, ...]]:
        """The table without wall times, for comparing sweeps (see :func:`comparable`)."""
        return comparable(self.rows)

    def statistics(self) -> dict[str, Quantiles]:
        """Median, 95th percentile and worst value [m] over the ``ok`` runs of each of :data:`STATISTICS_METRICS`.

        Full mode only; empty in paper mode.
        """
        if self.config.mode != "full":
            return {}
        return {m: quantiles([r[m] for r in self.rows if r["status"] == "ok"]) for m in STATISTICS_METRICS}

    def sensitivities(self, metric: str = EE_METRIC) -> dict[str, Sensitivity]:
        """How ``metric`` (a full-mode metric column) depends on each varied parameter.

        Full mode only; empty in paper mode.
        """
        if self.config.mode != "full":
            return {}
        if metric not in FULL_METRIC_COLUMNS:
            raise InputError(f"unknown metric {metric!r}; the metrics are {', '.join(FULL_METRIC_COLUMNS)}")
        return sensitivities(self.rows, self.config.varied(), metric)

    def summary(self) -> str:
        """A few lines for a terminal."""
        now = f"{len(self.ran)} run now on {self.executor}" if self.ran else "none left to run"
        speed = (
            f"{len(self.ran)} runs in {self.elapsed_s:.1f} s: {self.runs_per_second:.2f} runs/s"
            if self.ran
            else f"done in {self.elapsed_s:.1f} s"
        )
        lines = [
            f"sweep '{self.config.name}': {len(self.rows)} points, {now}, "
            f"{self.skipped} already in the table; {self.n_failed} failed",
            speed,
            f"table: {self.csv}",
        ]
        if self.set_aside:
            lines.append(f"set aside: {self.set_aside} rows of points this configuration no longer has, in "
                         f"{self.csv.with_name('results_unused.csv')}")  # fmt: skip
        if self.parquet is not None:
            lines.append(f"parquet: {self.parquet}")
        if self.figure is not None:
            lines.append(f"figure: {self.figure}")
        lines += self._distribution_lines()
        failures = [r for r in self.rows if r["status"] == "failed"]
        for r in failures[:5]:
            lines.append(f"  failed point {r['index']} ({r['point_id']}): {r['error_type']}: {r['error']}")
        if len(failures) > 5:
            lines.append(f"  ... and {len(failures) - 5} more failures (see the table)")
        return "\n".join(lines)

    def _distribution_lines(self) -> list[str]:
        """Full mode: the quantiles of the errors [m], the outcomes, and the sensitivity to each varied parameter."""
        lines = []
        for metric, q in self.statistics().items():
            lines.append(f"{metric} over {q.n} ok runs: median {q.median:.3g}, p95 {q.p95:.3g}, worst {q.worst:.3g}")
        if self.config.mode == "full":
            outcomes: dict[str, int] = {}
            for r in self.rows:
                outcomes[str(r["outcome"])] = outcomes.get(str(r["outcome"]), 0) + 1
            lines.append("outcomes: " + ", ".join(f"{n} {o}" for o, n in sorted(outcomes.items())))
        for name, sens in self.sensitivities().items():
            medians = ", ".join(f"{b.stats.median:.3g}" for b in sens.bins)
            rho = sens.rank_correlation
            rho_text = f"{rho:+.2f}" if math.isfinite(rho) else "n/a (fewer than three points, or a constant)"
            lines.append(
                f"{EE_METRIC} vs {name}: Spearman rho {rho_text}, slope {sens.slope:.3g} "
                f"(jointly {sens.joint_slope:.3g}) per unit, bin medians {medians}"
            )
        return lines


def run_sweep(
    config: SweepConfig,
    out_dir: str | Path,
    executor: cf.Executor | None = None,
    workers: int | None = None,
    progress: bool = True,
    *,
    scheduler: str | None = None,
    figure: bool = True,
    batch: int = 1,
    no_worker_timeout_s: float | None = None,
) -> SweepResult:
    """Run every point of ``config`` not yet in ``out_dir/results.csv`` and return the whole table.

    Args:
        config: the sweep.
        out_dir: output directory (created if needed); see :mod:`mobman.studies.sweep` for its files.
        executor: any :class:`concurrent.futures.Executor` whose workers can import mobman, e.g.
            ``dask.distributed.Client(...).get_executor()``; it is not shut down. Default: a local
            process pool (spawned processes that die with this one; scripts that call this
            need the ``if __name__ == "__main__":`` guard).
        workers: size of the default process pool (default: the number of CPUs).
        progress: show a tqdm progress bar.
        scheduler: address of a running Dask scheduler (``"tcp://host:port"``) to use instead.
        figure: draw ``overview.png`` (paper mode) or ``distribution.png`` (full mode).
        batch: points per job (>= 1): each job runs ``batch`` points one after the other and returns their
            rows together (:func:`run_points`), which divides the executor's cost per job among them; the
            table still gets every row, and an interrupted sweep loses at most the jobs then running.
        no_worker_timeout_s: with ``scheduler``: how long [s] (> 0) the scheduler may have no worker before the
            sweep stops with a message (default :data:`mobman.studies.sweep.executors.DASK_NO_WORKER_TIMEOUT_S`).

    Raises:
        InputError: conflicting arguments, or ``out_dir`` holds a table that is not a sweep table or one of
            the other mode.
        MobmanError: the output directory cannot be written, the Dask scheduler does not answer.

    Single runs that fail do not raise: they are rows with ``status="failed"``.
    """
    _check_arguments(config, executor, workers, scheduler)
    if isinstance(batch, bool) or not isinstance(batch, int) or batch < 1:
        raise InputError(f"batch must be an integer >= 1, got {batch!r}")
    if no_worker_timeout_s is not None:
        if scheduler is None:
            raise InputError("{no_worker_timeout_s} applies to a sweep on a Dask {scheduler}",
                             options={"no_worker_timeout_s": None, "scheduler": None})  # fmt: skip
        finite_float("no_worker_timeout_s", no_worker_timeout_s, positive=True)
    timeout = DASK_NO_WORKER_TIMEOUT_S if no_worker_timeout_s is None else float(no_worker_timeout_s)
    started = time.perf_counter()
    _check_table_mode(Path(out_dir) / "results.csv", config.mode)
    out = _prepare_out_dir(Path(out_dir), config)
    csv_path = out / "results.csv"
    columns = TABLE_COLUMNS[config.mode]
    existing = read_table(csv_path)
    found = {r["point_id"]: r for r in existing}
    pending = _Pending(config, found)
    finished: list[dict[str, Any]] = []
    n_workers: int | None = None
    label = "nothing"
    if pending.peek():
        with open_engine(executor, workers, scheduler, timeout) as engine:
            n_workers, label = engine.workers, engine.label
            finished = _run_pending(
                engine.executor, pending, csv_path, columns, total=config.n_points, progress=progress, batch=batch,
                stalled=engine.stalled, window=max(16, 4 * (engine.workers or 2)),
            )  # fmt: skip
    pending.drain()
    index = pending.index
    done = {pid: row for pid, row in found.items() if pid in index}
    done.update((row["point_id"], row) for row in finished)
    rows = tuple(sorted(({**done[pid], "index": index[pid]} for pid in done), key=lambda r: r["index"]))
    unused = [r for r in existing if r["point_id"] not in index]
    keep_unused(out / "results_unused.csv", unused)
    write_table(csv_path, rows, columns)
    parquet = write_parquet(out / "results.parquet", rows)
    fig_path = _draw(config, rows, out) if figure else None
    return SweepResult(
        config=config,
        out_dir=out,
        rows=rows,
        ran=tuple(row["point_id"] for row in finished),
        skipped=pending.skipped,
        elapsed_s=time.perf_counter() - started,
        workers=n_workers,
        executor=label,
        figure=fig_path,
        parquet=parquet,
        csv=csv_path,
        set_aside=len(unused),
    )


def _check_arguments(config: Any, executor: cf.Executor | None, workers: int | None, scheduler: str | None) -> None:
    if not isinstance(config, SweepConfig):
        raise InputError(f"config must be a SweepConfig, got {type(config).__name__}")
    if sum(x is not None for x in (executor, scheduler)) > 1 or (workers is not None and executor is not None):
        raise InputError("give at most one of executor, scheduler; workers only sizes the default process pool")
    if workers is not None and scheduler is not None:
        raise InputError("workers sizes the local process pool; with a Dask scheduler the cluster decides")
    check_workers(workers)


def _check_table_mode(csv_path: Path, mode: str) -> None:
    """Refuse a ``results.csv`` of the other mode (or no sweep table at all)."""
    found = table_mode(csv_path)
    if found is not None and found != mode:
        raise InputError(
            f"{csv_path} holds a {found}-mode sweep and the configuration is a {mode}-mode one; "
            "choose another output directory"
        )


def _draw(config: SweepConfig, rows: Sequence[Mapping[str, Any]], out: Path) -> Path:
    """The sweep's figure: ``overview.png`` (paper mode) or ``distribution.png`` (full mode)."""
    if config.mode == "paper":
        return plot_overview(rows, out / "overview.png", title=config.name)
    return plot_distribution(
        rows, out / "distribution.png", parameters=config.varied(), random=config.sampling == "random",
        title=config.name,
    )  # fmt: skip


def _prepare_out_dir(out: Path, config: SweepConfig) -> Path:
    """Create ``out`` if needed and write ``config.json`` into it."""
    try:
        out.mkdir(parents=True, exist_ok=True)
        (out / "config.json").write_text(json.dumps(config.to_dict(), indent=2) + "\n", encoding="utf-8")
    except OSError as exc:
        raise MobmanError(f"cannot write to the output directory {out}: {exc.strerror or exc}") from None
    return out


class _Pending:
    """The points of ``config`` whose rows are not in ``found`` (by id), taken lazily, in index order.

    As it goes it records every point's index by id (:attr:`index`) and counts the points found done
    (:attr:`skipped`). Full-mode points carry their robot's preferred configuration, computed once in this process
    (see :mod:`mobman.studies.sweep.full_point`).
    """

    def __init__(self, config: SweepConfig, found: Mapping[str, Any]):
        self._points = config.iter_points()
        self._found, self._full = found, config.mode == "full"
        self._next: dict[str, Any] | None = None
        self.index: dict[str, int] = {}
        self.skipped = 0

    def peek(self) -> dict[str, Any] | None:
        """The next pending point, without taking it (None: none left)."""
        if self._next is None:
            for point in self._points:
                self.index[point["point_id"]] = point["index"]
                if point["point_id"] in self._found:
                    self.skipped += 1
                    continue
                self._next = with_preferred([point])[0] if self._full else point
                break
        return self._next

    def take(self, n: int) -> list[dict[str, Any]]:
        """Up to ``n`` pending points."""
        out: list[dict[str, Any]] = []
        while len(out) < n and (point := self.peek()) is not None:
            out.append(point)
            self._next = None
        return out

    def drain(self) -> None:
        """Go through the points left, to record their indices (a sweep stopped early, or all done)."""
        while self.take(1024):
            pass


def _run_pending(
    executor: cf.Executor,
    pending: _Pending,
    csv_path: Path,
    columns: Sequence[str],
    *,
    total: int,
    progress: bool,
    batch: int = 1,
    stalled: Callable[[], str | None] | None = None,
    window: int = 16,
) -> list[dict[str, Any]]:
    """Run the ``pending`` points in jobs of ``batch`` points, ``window`` jobs at a time; the rows, as they finished.

    Each row is appended to ``csv_path`` (a table of ``columns``) as its job finishes, and a new job is submitted:
    the points are made as they are needed, so the first row of a large sweep comes as soon as its first job ends.
    The progress bar (shown if ``progress``) counts ``total`` points, those found done included. While no job
    finishes, ``stalled()`` (when given) is asked every :data:`STALL_POLL_S` whether the executor can go on: a
    message ends the sweep with a MobmanError. On any exception the runs not started are cancelled.
    """
    from tqdm.auto import tqdm

    finished: list[dict[str, Any]] = []
    appender = Appender(csv_path, columns)
    bar = tqdm(total=total, desc="sweep", unit="run", disable=not progress)
    jobs: dict[cf.Future[list[dict[str, Any]]], Sequence[Mapping[str, Any]]] = {}
    counted = 0

    def submit() -> None:
        nonlocal counted
        while len(jobs) < window and (points := pending.take(batch)):
            jobs[executor.submit(run_points, points)] = points
        bar.update(pending.skipped - counted)  # the points found done so far
        counted = pending.skipped

    try:
        submit()
        while jobs:
            done, _ = cf.wait(set(jobs), timeout=STALL_POLL_S, return_when=cf.FIRST_COMPLETED)
            if not done and stalled is not None and (why := stalled()) is not None:
                raise MobmanError(f"{why}; the {len(finished)} runs finished before are in {csv_path}")
            for fut in done:
                for row in _rows(fut, jobs.pop(fut), columns, len(finished), csv_path):
                    row["index"] = pending.index[row["point_id"]]
                    appender.add(row)
                    finished.append(row)
                    bar.update(1)
            submit()
    finally:
        for fut in jobs:
            fut.cancel()
        bar.close()
        appender.close()
    return finished


#: How often a sweep whose jobs do not finish asks whether its executor can go on [s].
STALL_POLL_S = 5.0


def _rows(
    fut: cf.Future[list[dict[str, Any]]],
    points: Sequence[Mapping[str, Any]],
    columns: Sequence[str],
    n_finished: int,
    csv_path: Path,
) -> list[dict[str, Any]]:
    """The rows a finished job returned.

    A dead local worker process is a :class:`MobmanError` (the pool cannot go on); a job the executor lost otherwise
    (Dask's ``KilledWorker``: its workers died running it) gives a failed row for each of its ``points``.
    """
    try:
        return fut.result()
    except cf.BrokenExecutor as exc:
        raise MobmanError(
            f"a worker process died ({exc}); the {n_finished} runs finished before are in {csv_path}, "
            "run the sweep again to resume"
        ) from None
    except Exception as exc:  # noqa: BLE001 (a point's own errors are rows already: this is the executor's)
        if type(exc).__name__ != "KilledWorker":
            raise
        return [lost_row(point, exc, columns) for point in points]


def lost_row(point: Mapping[str, Any], exc: BaseException, columns: Sequence[str]) -> dict[str, Any]:
    """The failed row of a point whose run the executor lost (``exc``: why), with the point's own cells."""
    row: dict[str, Any] = dict.fromkeys(columns)
    row.update({k: v for k, v in point.items() if k in row})
    row.update(status="failed", error_type=type(exc).__name__, error=" ".join(str(exc).split()), failed_at_s=None)
    if "outcome" in row:
        row["outcome"] = "failed"
    return row
