"""The ``sweep`` command: ``mobman sweep CONFIG --out DIR ...`` or ``python -m mobman.studies.sweep``."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from typing import Any

from mobman.errors import MobmanError
from mobman.studies.sweep.config import SweepConfig
from mobman.studies.sweep.runner import run_sweep


def _cli_sweep(args: argparse.Namespace) -> int:
    config = SweepConfig.from_json(args.config)
    what = "paper mode" if config.choices is None else f"full mode, {config.choices.describe()}"
    print(
        f"sweep '{config.name}': {config.n_points} points ({config.sampling}), {what}, "
        f"{config.duration_s:g} s at {config.control_rate_hz:g} Hz each",
        flush=True,
    )
    result = run_sweep(
        config, args.out, workers=args.workers, progress=args.progress, scheduler=args.scheduler, batch=args.batch,
        no_worker_timeout_s=args.no_worker_timeout,
    )  # fmt: skip
    print(result.summary())
    return 0


def add_cli(subparsers: Any) -> argparse.ArgumentParser:
    """Register ``mobman sweep CONFIG --out DIR [--workers N] [--scheduler tcp://...] [--batch N] [--no-progress]``.

    ``subparsers`` is what ``ArgumentParser.add_subparsers()`` returned; the command's handler is
    stored as ``func`` (returns the exit code) and raises :class:`MobmanError` on bad input.
    """
    sp = subparsers.add_parser(
        "sweep",
        help="a parameter sweep (paper case or whole-body runs) on a local process pool or a Dask cluster",
        description="Run a parameter sweep of the paper case or of whole-body runs (see docs/sweeps.md). "
        "Restarting it on the same --out directory runs only the points missing from results.csv.",
    )
    sp.add_argument("config", help="sweep configuration (JSON)")
    sp.add_argument(
        "--out", required=True, help="output directory (results.csv, config.json, overview.png or distribution.png)"
    )
    sp.add_argument("--workers", type=int, default=None, help="local worker processes (default: number of CPUs)")
    sp.add_argument("--scheduler", default=None, help="address of a running Dask scheduler, e.g. tcp://host:8786")
    sp.add_argument(
        "--no-worker-timeout", type=float, metavar="S", default=None,
        help="with --scheduler: stop the sweep, with a message, when the scheduler has had no worker for S s "
        "(default 60)",
    )  # fmt: skip
    sp.add_argument(
        "--batch", type=int, default=1, help="points per job (default 1; more divide a Dask scheduler's cost per job)"
    )
    sp.add_argument("--no-progress", dest="progress", action="store_false", help="no progress bar")
    sp.set_defaults(func=_cli_sweep)
    return sp


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m mobman.studies.sweep CONFIG --out DIR ...``: the sweep command on its own."""
    parser = argparse.ArgumentParser(prog="python -m mobman.studies.sweep")
    add_cli(parser.add_subparsers(dest="command", required=True))
    args = parser.parse_args(["sweep", *(sys.argv[1:] if argv is None else argv)])
    try:
        return int(args.func(args))
    except MobmanError as exc:
        print(f"mobman sweep: error: {exc}", file=sys.stderr)
        return 2
