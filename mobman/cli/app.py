"""The ``mobman`` command line: the parser of every command (:func:`build_parser`), the flags and :func:`main`.

The flags are those each API keyword of an error message is spelled as (:data:`API_FLAGS`); :func:`main` runs a command
and turns a :class:`mobman.errors.MobmanError` into one line and exit code 2, and an interrupted command (Ctrl-C or
SIGTERM) into one line and exit code 130, a run's partial log kept.
"""

from __future__ import annotations

import argparse
import signal
import sys
import threading
from collections.abc import Sequence
from typing import Any

from mobman.cli.common import INTERRUPTED_EXIT, KERNEL_COMMANDS, _Parser, kernels_note
from mobman.cli.native_inspect import _add_native_and_inspect
from mobman.cli.reproduce import _add_reproduce
from mobman.cli.ros2 import _add_ros2
from mobman.cli.run import _add_run
from mobman.cli.studies import _add_studies
from mobman.errors import MobmanError, RunInterrupted

#: The flag of each API keyword an error message may name (:meth:`mobman.errors.MobmanError.spelled`).
API_FLAGS = {
    "wheel_joints": "--wheel-joints",
    "arm_joints": "--arm-joints",
    "end_effector_frame": "--end-effector-frame",
    "wheel_radius": "--wheel-radius",
    "package_dirs": "--package-dir",
    "control_rate_hz": "--rate",
    "duration_s": "--duration",
    "speed_m_s": "--speed",
    "actuation": "--actuation",
    "limit_handling": "--limit-handling",
    "compensation": "--compensation",
    "limits": "--limits",
    "plant": "--plant",
    "delay_periods": "--actuation-delay",
    "seed": "--seed",
    "localization_rate_hz": "--localization-rate",
    "odometry": "--odometry",
    "margin_m": "--clearance-margin",
    "coordination": "--coordination",
    "world": "--obstacles",
    "workers": "--workers",
    "radius_m": "--radius",
    "center_m": "--center",
    "path": "--path",
    "no_worker_timeout_s": "--no-worker-timeout",
    "scheduler": "--scheduler",
    "orientation": "--orientation",
    "tool_axis": "--tool-axis",
    "planner": "--planner",
}


def build_parser() -> argparse.ArgumentParser:
    """The ``mobman`` command line: one subcommand per job."""
    from mobman import __version__
    from mobman.studies.sweep.cli import add_cli as add_sweep_cli

    parser = _Parser(
        prog="mobman", description="Modelling and control of differential-drive mobile manipulators on Pinocchio."
    )
    parser.add_argument("--version", action="version", version=f"mobman {__version__}")
    parser.add_argument("--debug", action="store_true", help="show tracebacks")
    sub = parser.add_subparsers(dest="command", required=True)
    _add_reproduce(sub)
    _add_run(sub)
    _add_studies(sub)
    add_sweep_cli(sub)
    _add_native_and_inspect(sub)
    _add_ros2(sub)
    return parser


def _show_warning(message: Any, category: Any, filename: str, lineno: int, file: Any = None, line: Any = None) -> None:
    """A warning as one line on stderr, "mobman: warning: ...", without the source line Python shows."""
    print(f"mobman: warning: {message}", file=sys.stderr if file is None else file)


def _takes_kernels(args: argparse.Namespace) -> bool:
    """Whether the command runs full-mode simulations, whose time depends on the compiled kernels."""
    if args.command == "reproduce":
        return getattr(args, "plant", None) is not None  # the seed's cases in full mode
    return args.command in KERNEL_COMMANDS and getattr(args, "mode", "full") != "paper"


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command of ``argv`` (None: ``sys.argv[1:]``) and return its exit code.

    A :class:`mobman.errors.MobmanError` is printed as one line, "mobman: error: ...", with the options it names
    spelled as flags (:data:`API_FLAGS`), and gives exit code 2; with ``--debug`` it is raised instead. Warnings are
    printed as one line each.
    """
    import warnings

    parser = build_parser()
    args = parser.parse_args(argv)
    if _takes_kernels(args) and (note := kernels_note()):
        print(f"mobman: note: {note}", file=sys.stderr)
    previous = _terminate_as_interrupt()
    try:
        with warnings.catch_warnings():
            warnings.showwarning = _show_warning
            return int(args.func(args))
    except RunInterrupted as exc:  # its partial log was saved on its way (common._keep_partial_log)
        if args.debug:
            raise
        print(f"mobman: {exc}", file=sys.stderr)
        return INTERRUPTED_EXIT
    except KeyboardInterrupt:  # outside a run: nothing to keep
        if args.debug:
            raise
        print("mobman: interrupted", file=sys.stderr)
        return INTERRUPTED_EXIT
    except MobmanError as exc:
        if args.debug:
            raise
        print(f"mobman: error: {exc.spelled(API_FLAGS)}", file=sys.stderr)
        return 2
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)



def _terminate_as_interrupt() -> Any:
    """Make SIGTERM stop a command as Ctrl-C does (a run then keeps its partial log); the previous handler.

    None when signals cannot be set here (not the main thread).
    """
    if threading.current_thread() is not threading.main_thread():
        return None

    def _interrupt(signum: int, frame: Any) -> None:
        raise KeyboardInterrupt

    return signal.signal(signal.SIGTERM, _interrupt)
