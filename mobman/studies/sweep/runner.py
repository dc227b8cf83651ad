"""Running a sweep: the points missing from the table go to an executor, their rows come back into
the table as they finish, and the output directory is brought up to date."""

from __future__ import annotations

import concurrent.futures as cf
import json
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from mobman.errors import InputError, MobmanError
from mobman.studies.sweep.config import SweepConfig
from mobman.studies.sweep.executors import check_workers, open_engine
from mobman.studies.sweep.figure import plot_overview
from mobman.studies.sweep.point import run_point
from mobman.studies.sweep.table import Appender, comparable, keep_unused, read_table, write_parquet, write_table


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
        figure: path of ``overview.png``, or ``None`` when not drawn.
        parquet: path of ``results.parquet``, or ``None`` without pyarrow.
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
        if self.parquet is not None:
            lines.append(f"parquet: {self.parquet}")
        if self.figure is not None:
            lines.append(f"figure: {self.figure}")
        failures = [r for r in self.rows if r["status"] == "failed"]
        for r in failures[:5]:
            lines.append(f"  failed point {r['index']} ({r['point_id']}): {r['error_type']}: {r['error']}")
        if len(failures) > 5:
            lines.append(f"  ... and {len(failures) - 5} more failures (see the table)")
        return "\n".join(lines)


def run_sweep(
    config: SweepConfig,
    out_dir: str | Path,
    executor: cf.Executor | None = None,
    workers: int | None = None,
    progress: bool = True,
    *,
    scheduler: str | None = None,
    figure: bool = True,
) -> SweepResult:
    """Run every point of ``config`` not yet in ``out_dir/results.csv`` and return the whole table.

    Args:
        config: the sweep.
        out_dir: output directory (created if needed); see :mod:`mobman.studies.sweep` for its files.
        executor: any :class:`concurrent.futures.Executor` whose workers can import mobman, e.g.
            ``dask.distributed.Client(...).get_executor()``; it is not shut down. Default: a local
            process pool (forkserver, or spawn where forkserver is missing; scripts that call this
            need the ``if __name__ == "__main__":`` guard).
        workers: size of the default process pool (default: the number of CPUs).
        progress: show a tqdm progress bar.
        scheduler: address of a running Dask scheduler (``"tcp://host:port"``) to use instead.
        figure: draw ``overview.png``.

    Raises:
        InputError: conflicting arguments, or ``out_dir`` holds a table that is not a sweep table.
        MobmanError: the output directory cannot be written, the Dask scheduler does not answer.

    Single runs that fail do not raise: they are rows with ``status="failed"``.
    """
    _check_arguments(config, executor, workers, scheduler)
    started = time.perf_counter()
    out = _prepare_out_dir(Path(out_dir), config)
    csv_path = out / "results.csv"
    points = config.points()
    wanted = {p["point_id"]: p for p in points}
    existing = read_table(csv_path)
    done = {r["point_id"]: r for r in existing if r["point_id"] in wanted}
    pending = [p for p in points if p["point_id"] not in done]
    finished: list[dict[str, Any]] = []
    n_workers: int | None = None
    label = "nothing"
    if pending:
        with open_engine(executor, workers, scheduler) as engine:
            n_workers, label = engine.workers, engine.label
            finished = _run_pending(
                engine.executor, pending, wanted, csv_path, total=len(points), initial=len(done), progress=progress
            )
    done.update((row["point_id"], row) for row in finished)
    rows = tuple(sorted(({**done[pid], "index": wanted[pid]["index"]} for pid in done), key=lambda r: r["index"]))
    keep_unused(out / "results_unused.csv", [r for r in existing if r["point_id"] not in wanted])
    write_table(csv_path, rows)
    parquet = write_parquet(out / "results.parquet", rows)
    fig_path = plot_overview(rows, out / "overview.png", title=config.name) if figure else None
    return SweepResult(
        config=config,
        out_dir=out,
        rows=rows,
        ran=tuple(row["point_id"] for row in finished),
        skipped=len(points) - len(pending),
        elapsed_s=time.perf_counter() - started,
        workers=n_workers,
        executor=label,
        figure=fig_path,
        parquet=parquet,
        csv=csv_path,
    )


def _check_arguments(config: Any, executor: cf.Executor | None, workers: int | None, scheduler: str | None) -> None:
    if not isinstance(config, SweepConfig):
        raise InputError(f"config must be a SweepConfig, got {type(config).__name__}")
    if sum(x is not None for x in (executor, scheduler)) > 1 or (workers is not None and executor is not None):
        raise InputError("give at most one of executor, scheduler; workers only sizes the default process pool")
    if workers is not None and scheduler is not None:
        raise InputError("workers sizes the local process pool; with a Dask scheduler the cluster decides")
    check_workers(workers)


def _prepare_out_dir(out: Path, config: SweepConfig) -> Path:
    """Create ``out`` if needed and write ``config.json`` into it."""
    try:
        out.mkdir(parents=True, exist_ok=True)
        (out / "config.json").write_text(json.dumps(config.to_dict(), indent=2) + "\n", encoding="utf-8")
    except OSError as exc:
        raise MobmanError(f"cannot write to the output directory {out}: {exc.strerror or exc}") from None
    return out


def _run_pending(
    executor: cf.Executor,
    pending: Sequence[Mapping[str, Any]],
    wanted: Mapping[str, Mapping[str, Any]],
    csv_path: Path,
    *,
    total: int,
    initial: int,
    progress: bool,
) -> list[dict[str, Any]]:
    """Submit the ``pending`` points, append each row to ``csv_path`` as it finishes, and return the
    rows in completion order. The progress bar (shown if ``progress``) counts ``total`` points, of
    which ``initial`` were done before. On any exception the runs not started are cancelled."""
    from tqdm.auto import tqdm

    finished: list[dict[str, Any]] = []
    appender = Appender(csv_path)
    bar = tqdm(total=total, initial=initial, desc="sweep", unit="run", disable=not progress)
    futures: list[cf.Future[dict[str, Any]]] = []
    try:
        futures = [executor.submit(run_point, p) for p in pending]
        for fut in cf.as_completed(futures):
            row = _row(fut, len(finished), csv_path)
            row["index"] = wanted[row["point_id"]]["index"]
            appender.add(row)
            finished.append(row)
            bar.update(1)
    finally:
        for fut in futures:
            fut.cancel()
        bar.close()
        appender.close()
    return finished


def _row(fut: cf.Future[dict[str, Any]], n_finished: int, csv_path: Path) -> dict[str, Any]:
    """The row a finished run returned; a dead worker process is a :class:`MobmanError`."""
    try:
        return fut.result()
    except cf.BrokenExecutor as exc:
        raise MobmanError(
            f"a worker process died ({exc}); the {n_finished} runs finished before are in {csv_path}, "
            "run the sweep again to resume"
        ) from None
