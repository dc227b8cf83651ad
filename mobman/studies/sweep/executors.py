"""What runs the points: a local process pool, a Dask scheduler, or an executor given by the caller."""

from __future__ import annotations

import concurrent.futures as cf
import multiprocessing
import os
import sys
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any

from mobman.errors import InputError, MobmanError


def check_workers(workers: int | None) -> None:
    """Refuse a number of worker processes that is not an integer >= 1 (``None`` is the default)."""
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int) or workers < 1):
        raise InputError(f"{{workers}} must be an integer >= 1, got {workers!r}", options={"workers": None})


def die_with_parent() -> None:
    """Have the kernel kill this process when its parent dies (Linux ``PR_SET_PDEATHSIG``; elsewhere nothing).

    A pool's initializer: a sweep killed with kill -9, or stopped by SIGTERM, leaves no worker behind.
    """
    if sys.platform != "linux":
        return
    import ctypes
    import signal

    libc = ctypes.CDLL(None, use_errno=True)
    libc.prctl(1, int(signal.SIGKILL), 0, 0, 0)  # PR_SET_PDEATHSIG = 1
    if os.getppid() == 1:  # the parent died before the call: go now
        os._exit(1)


def _process_pool(workers: int | None) -> tuple[cf.ProcessPoolExecutor, int]:
    """A pool of ``workers`` processes (default: the number of CPUs) that die with this process.

    The processes are spawned (their parent is this process, whose death kills them: :func:`die_with_parent`).
    """
    check_workers(workers)
    n = workers if workers is not None else (os.cpu_count() or 1)
    ctx = multiprocessing.get_context("spawn")
    return cf.ProcessPoolExecutor(max_workers=n, mp_context=ctx, initializer=die_with_parent), n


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
    stalled: Callable[[], str | None] | None = None


#: A Dask scheduler with no worker for this long stops the sweep [s].
DASK_NO_WORKER_TIMEOUT_S = 60.0


def _dask_stall(client: Any, scheduler: str, timeout_s: float) -> Callable[[], str | None]:
    """Asked while no job finishes: why the sweep cannot go on (the scheduler without workers for ``timeout_s``)."""
    since: list[float] = []

    def stalled() -> str | None:
        try:
            workers = len(client.scheduler_info().get("workers", {}))
        except Exception:  # noqa: BLE001 (any failure to ask is a scheduler gone)
            workers = 0
        if workers:
            since.clear()
            return None
        since.append(time.monotonic()) if not since else None
        if time.monotonic() - since[0] < timeout_s:
            return None
        return (f"the Dask scheduler at {scheduler} has had no workers for {timeout_s:g} s: start workers "
                f"(dask worker {scheduler}) and run the sweep again to resume")  # fmt: skip

    return stalled


@contextmanager
def open_engine(
    executor: cf.Executor | None,
    workers: int | None,
    scheduler: str | None,
    no_worker_timeout_s: float = DASK_NO_WORKER_TIMEOUT_S,
) -> Iterator[Engine]:
    """The caller's ``executor``, else a client of the Dask ``scheduler``, else a local process pool.

    A Dask scheduler without workers for ``no_worker_timeout_s`` [s] stops the sweep with a message.

    The caller's executor is left running; the Dask client is closed on exit; the pool of ``workers`` processes is shut
    down on exit, pending runs cancelled (after an error or an interrupt without waiting for the runs going on, whose
    processes die with this one).

    Raises:
        MobmanError: the Dask scheduler does not answer.
    """
    if executor is not None:
        yield Engine(executor, None, type(executor).__name__)
    elif scheduler is not None:
        remote, client = dask_executor(scheduler)
        try:
            yield Engine(remote, None, f"the Dask scheduler at {scheduler}",
                         _dask_stall(client, scheduler, no_worker_timeout_s))  # fmt: skip
        finally:
            client.close()
    else:
        pool, n_workers = _process_pool(workers)
        try:
            yield Engine(pool, n_workers, f"{n_workers} local worker process(es)")
        except BaseException:  # failed or interrupted: no wait for the runs going on (they die with this process)
            pool.shutdown(wait=False, cancel_futures=True)
            raise
        pool.shutdown(wait=True, cancel_futures=True)
