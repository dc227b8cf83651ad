"""What runs the points: a local process pool, a Dask scheduler, or an executor given by the caller."""

from __future__ import annotations

import concurrent.futures as cf
import multiprocessing
import os
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any

from mobman.errors import InputError, MobmanError


def check_workers(workers: int | None) -> None:
    """Refuse a number of worker processes that is not an integer >= 1 (``None`` is the default)."""
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int) or workers < 1):
        raise InputError(f"workers must be an integer >= 1, got {workers!r}")


def _process_pool(workers: int | None) -> tuple[cf.ProcessPoolExecutor, int]:
    """A pool of ``workers`` processes (default: the number of CPUs).

    The processes are started by forkserver, or spawn where forkserver is missing.
    """
    check_workers(workers)
    n = workers if workers is not None else (os.cpu_count() or 1)
    methods = multiprocessing.get_all_start_methods()
    ctx = multiprocessing.get_context("forkserver" if "forkserver" in methods else "spawn")
    return cf.ProcessPoolExecutor(max_workers=n, mp_context=ctx), n


def dask_executor(scheduler: str, timeout_s: float = 10.0) -> tuple[cf.Executor, Any]:
    """An executor on an existing Dask scheduler at ``scheduler`` (e.g. ``"tcp://host:8786"``) and its client.

    Close the client (``client.close()``) when done. The workers need mobman installed.
    ``timeout_s`` is how long to wait for the scheduler [s].

    Raises:
        MobmanError: dask.distributed is not installed, or the scheduler does not answer.
    """
    try:
        from distributed import Client
    except ImportError:
        raise MobmanError(
            "connecting to a Dask scheduler needs dask.distributed: pip install 'dask[distributed]'"
        ) from None
    try:
        client = Client(scheduler, timeout=f"{timeout_s}s")
    except (OSError, TimeoutError, ValueError) as exc:
        raise MobmanError(f"cannot connect to the Dask scheduler at {scheduler}: {exc}") from None
    return client.get_executor(), client


@dataclass(frozen=True)
class Engine:
    """An executor ready to take points.

    Attributes:
        executor: where to submit :func:`~mobman.studies.sweep.run_point`.
        workers: number of local worker processes, or ``None`` (another executor).
        label: what runs the points, for messages (e.g. ``"2 local worker process(es)"``).
    """

    executor: cf.Executor
    workers: int | None
    label: str


@contextmanager
def open_engine(executor: cf.Executor | None, workers: int | None, scheduler: str | None) -> Iterator[Engine]:
    """The caller's ``executor``, else a client of the Dask ``scheduler``, else a local process pool.

    The caller's executor is left running; the Dask client is closed on exit; the pool of ``workers`` processes is shut
    down on exit, pending runs cancelled.

    Raises:
        MobmanError: the Dask scheduler does not answer.
    """
    if executor is not None:
        yield Engine(executor, None, type(executor).__name__)
    elif scheduler is not None:
        remote, client = dask_executor(scheduler)
        try:
            yield Engine(remote, None, f"the Dask scheduler at {scheduler}")
        finally:
            client.close()
    else:
        pool, n_workers = _process_pool(workers)
        try:
            yield Engine(pool, n_workers, f"{n_workers} local worker process(es)")
        finally:
            pool.shutdown(wait=True, cancel_futures=True)
