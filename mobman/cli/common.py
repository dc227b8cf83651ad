"""What the commands share: parser, loader, plant, actuation and sensing flags, checks, output directory, partial log.

In full: the argument parser whose help shows the defaults, the loader's flags and the robot they load, the plant,
actuation and sensing flags of a full-mode run and their options, the options shared by ``run`` and the studies, the
checks of positive numbers, the output directory, and the partial log a failed run leaves.
"""

from __future__ import annotations

import argparse
import contextlib
import difflib
import math
import os
import re
import sys
import tempfile
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any, NoReturn

from mobman.errors import MobmanError, SimulationError

#: The loader's options as flags of ``run --urdf`` and ``inspect``: flag, argparse keywords.
_URDF_OPTIONS: tuple[tuple[str, dict[str, Any]], ...] = (
    (
        "--wheel-joints",
        dict(nargs=2, metavar=("RIGHT", "LEFT"), help="driving wheel joints (default: the two named *wheel*)"),
    ),
    (
        "--arm-joints",
        dict(
            nargs="+",
            metavar="JOINT",
            help="arm joints to control, in order (default: those leading to --end-effector-frame, else the one "
            "serial chain from the platform to a tip; see docs/model.md)",
        ),
    ),
    ("--end-effector-frame", dict(metavar="LINK", help="end-effector link (default: the arm chain's tip link)")),
    (
        "--wheel-radius",
        dict(type=float, metavar="R", help="wheel radius [m] (default: the wheels' cylinders, else the axle height)"),
    ),
    (
        "--package-dir",
        dict(action="append", metavar="DIR", help="a directory of package:// paths, repeatable (default: none)"),
    ),
)


class _HelpFormatter(argparse.HelpFormatter):
    """Help that ends with "(default: X)" for every option with a default, unless its help says it already."""

    def _get_help_string(self, action: argparse.Action) -> str:
        text = action.help or ""
        default = action.default
        if default is None or default is argparse.SUPPRESS or isinstance(default, bool) or "default" in text:
            return text
        return f"{text} (default: %(default)s)" if action.option_strings or action.nargs in ("?", "*") else text


class _Parser(argparse.ArgumentParser):
    """An argument parser whose help shows the defaults, and whose errors are one line with a suggestion.

    Its subparsers are of this class too.
    """

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        kwargs.setdefault("formatter_class", _HelpFormatter)
        super().__init__(*args, **kwargs)

    def add_argument(self, *args: Any, **kwargs: Any) -> argparse.Action:
        """As argparse's; a choice among lower-case words is taken in any case (``--limits URDF``)."""
        choices = kwargs.get("choices")
        if choices is not None and "type" not in kwargs and all(isinstance(c, str) and c == c.lower() for c in choices):
            kwargs["type"] = _lower
        return super().add_argument(*args, **kwargs)

    def error(self, message: str) -> NoReturn:
        """Print ``prog: error: message`` and the closest valid word, on one line; exit with code 2."""
        self.exit(2, f"{self.prog}: error: {message}{_suggestion(self, message)} (see {self.prog} --help)\n")


def _lower(word: str) -> str:
    """``word`` in lower case (the type of the choices :meth:`_Parser.add_argument` makes case-insensitive)."""
    return word.lower()


def _suggestion(parser: argparse.ArgumentParser, message: str) -> str:
    """"; did you mean 'circle'?" for a mistyped choice or option of ``message`` (argparse's), else ""."""
    choice = re.search(r"invalid choice: '([^']*)' \(choose from (.*)\)", message)
    if choice:
        word, options = choice.group(1), re.findall(r"'([^']*)'", choice.group(2))
    else:
        unknown = re.search(r"unrecognized arguments: (\S+)", message)
        if not unknown:
            return ""
        word, options = unknown.group(1), [o for o in parser._option_string_actions if o.startswith("--")]
    exact = [o for o in options if o.lower() == word.lower()]
    close = exact or difflib.get_close_matches(word, options, n=1, cutoff=0.6)
    return f"; did you mean {close[0]!r}?" if close else ""


@contextlib.contextmanager
def _keep_partial_log(out: Path, name: str) -> Iterator[None]:
    """On a failed run, save its partial log as ``<name>_partial`` before the error goes on."""
    try:
        yield
    except SimulationError as exc:
        if exc.partial_result is not None:
            saved = exc.partial_result.save(out, f"{name}_partial")
            print(f"partial log saved to {saved.npz}", file=sys.stderr)
        raise


def _ensure_dir(path: str) -> Path:
    """The output directory ``path``, made if needed and checked writable before any work (a probe file)."""
    if not str(path).strip():
        raise MobmanError("the output directory is empty: give --out a directory")
    out = Path(path)
    try:
        if out.is_symlink() and not out.exists():
            raise MobmanError(f"the output directory {out} is a symbolic link to {os.readlink(out)}, which does not "
                              "exist: choose another --out")  # fmt: skip
        if out.exists() and not out.is_dir():
            raise MobmanError(f"the output directory {out} is a file, not a directory: choose another --out")
    except OSError as exc:  # a name too long, a loop of links, a folder that may not be read
        raise MobmanError(f"cannot use the output directory {out}: {exc.strerror or exc}") from None
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise MobmanError(f"cannot create output directory {out}: {exc.strerror or exc}") from None
    try:
        with tempfile.NamedTemporaryFile(dir=out, prefix=".mobman-write-check-"):
            pass
    except OSError as exc:
        raise MobmanError(f"cannot write to the output directory {out}: {exc.strerror or exc}") from None
    return out


def _check_positive(args: argparse.Namespace, *names: str) -> None:
    """Refuse a non-positive or non-finite option before any work is done (the message names the flag)."""
    from mobman._validation import finite_float

    for name in names:
        finite_float(f"--{name.replace('_', '-')}", getattr(args, name), positive=True)


def _urdf_robot(args: argparse.Namespace) -> Any:
    """The robot of ``--urdf`` (or inspect's file) and the loader's flags."""
    from mobman._validation import finite_float
    from mobman.description.loader import load_urdf

    if args.wheel_radius is not None:
        finite_float("--wheel-radius", args.wheel_radius, positive=True)
    return load_urdf(
        args.urdf,
        wheel_joints=tuple(args.wheel_joints) if args.wheel_joints else None,
        arm_joints=tuple(args.arm_joints) if args.arm_joints else None,
        end_effector_frame=args.end_effector_frame,
        wheel_radius=args.wheel_radius,
        package_dirs=tuple(args.package_dir or ()),
    )


def _add_interface_options(p: argparse.ArgumentParser, *, plant_default: str | None, plant_help: str) -> None:
    """Add the plant, actuation and sensing flags of a full-mode run (:func:`_interface`) to ``p``.

    ``run`` defaults to the exact plant, ``reproduce`` to the seed's paper mode (no plant).
    """
    from mobman.sim.actuation import ACTUATION_MODES

    p.add_argument("--plant", choices=("exact", "mujoco"), default=plant_default, help=plant_help)
    p.add_argument(
        "--actuation",
        choices=ACTUATION_MODES,
        default="torque",
        help="full mode: torque = joint torques; velocity = wheel and arm joint rates through the drives' "
        "velocity servo, as a TIAGo-like base and arm accept them",
    )
    p.add_argument("--actuation-delay", type=int, default=0, help="control periods before a command acts")
    p.add_argument(
        "--command-rate",
        type=float,
        metavar="HZ",
        help="the velocity law's command rate [Hz], a divisor of --rate: the drives hold each command and close "
        "their loops at --rate (default: --rate)",
    )
    p.add_argument(
        "--base-profile",
        metavar="FILE",
        help="the base controller's limits: a diff_drive_controller YAML file, 'tiago' for TIAGo's shipped one, or "
        "'none' (the velocity law keeps its twist inside it and the base's limiter is emulated; the torque "
        "interface's limited law keeps P0's motion inside it, with --limits urdf; default: 'tiago' for --robot "
        "tiago through --actuation velocity, else none)",
    )
    p.add_argument(
        "--drives",
        metavar="FILE",
        help="the joints' drives on the MuJoCo plant (--plant mujoco): a drive profile YAML file "
        "(mobman.description.drive_profile), 'tiago' for TIAGo's shipped one, or 'none' (default): armature and "
        "friction on the plant's joints, and through --actuation velocity one PI velocity loop per joint",
    )
    p.add_argument(
        "--odometry", action="store_true", help="the controller estimates the platform pose from wheel odometry"
    )
    p.add_argument("--wheel-encoder-resolution", type=float, default=0.0, help="wheel encoder count [rad] (0: exact)")
    p.add_argument("--arm-encoder-resolution", type=float, default=0.0, help="arm encoder count [rad, or m] (0: exact)")
    p.add_argument("--localization-rate", type=float, default=0.0, help="external pose fixes [Hz] (0: none)")
    p.add_argument("--localization-noise", type=float, default=0.0, help="position noise of a fix, std [m]")
    p.add_argument("--localization-heading-noise", type=float, default=0.0, help="heading noise of a fix, std [rad]")


def _interface(args: argparse.Namespace) -> dict[str, Any]:
    """The plant, actuation and sensing of a full-mode run from the flags, checked before any work."""
    from mobman.sim.actuation import ActuationOptions
    from mobman.sim.sensing import SensingOptions

    plant = getattr(args, "plant", None) or "exact"
    if plant == "mujoco":
        from mobman.sim.mujoco.options import mujoco_module

        mujoco_module()  # a missing package is said now, not after the run's set-up
    sensing = SensingOptions(
        wheel_encoder_resolution_rad=args.wheel_encoder_resolution,
        arm_encoder_resolution=args.arm_encoder_resolution,
        odometry=args.odometry,
        localization_rate_hz=args.localization_rate,
        localization_noise_m=args.localization_noise,
        localization_noise_rad=args.localization_heading_noise,
    )
    profile = None
    choice = getattr(args, "base_profile", None)
    if choice is None and args.actuation == "velocity" and getattr(args, "robot", None) == "tiago":
        choice = "tiago"  # TIAGo through its velocity interface: its own base controller's limits by default
    if choice is not None and choice != "none":
        from mobman.description.base_profile import load_base_profile, tiago_base_profile

        profile = tiago_base_profile() if choice == "tiago" else load_base_profile(Path(choice))
    drives = None
    choice = getattr(args, "drives", None)
    if choice is not None and choice != "none":
        from mobman.description.drive_profile import load_drive_profile, tiago_drive_profile

        drives = tiago_drive_profile() if choice == "tiago" else load_drive_profile(Path(choice))
    actuation = ActuationOptions(
        mode=args.actuation, delay_periods=args.actuation_delay, base_profile=profile,
        command_period=_command_period(args), drives=drives,
    )  # fmt: skip
    return {"plant": plant, "actuation": actuation, "sensing": sensing}


def _add_robot_and_path(p: argparse.ArgumentParser, *, urdf: bool = False) -> None:
    """Add --robot, --path, --out, --duration and --rate, shared by run and the studies, to ``p``.

    With ``urdf``, --urdf and the loader's flags as well.
    """
    from mobman.description.robots import ROBOT_NAMES
    from mobman.studies.scenarios import PATH_NAMES

    if urdf:
        p.add_argument("--robot", choices=ROBOT_NAMES, help="a robot mobman knows (default: paper, unless --urdf)")
        p.add_argument("--urdf", metavar="FILE", help="your own robot: a differential-drive URDF, instead of --robot")
        _add_urdf_options(p)
    else:
        p.add_argument("--robot", choices=ROBOT_NAMES, default="paper", help="a robot mobman knows")
    p.add_argument("--path", choices=PATH_NAMES, default="circle", help="the end effector's path")
    p.add_argument("--out", required=True, help="output directory")
    p.add_argument("--duration", type=float, default=10.0, help="simulated time [s]")
    p.add_argument("--rate", type=float, default=1000.0, help="control rate [Hz]")


def _add_urdf_options(p: argparse.ArgumentParser, aliases: Sequence[str] = ()) -> None:
    """The loader's flags (:data:`_URDF_OPTIONS`); ``aliases``: an older spelling of each, in order."""
    for i, (flag, kwargs) in enumerate(_URDF_OPTIONS):
        p.add_argument(flag, *aliases[i : i + 1], **kwargs)


#: The commands whose full-mode runs take the compiled kernels when they are built (several times faster).
#: The exit code of a command stopped by SIGINT or SIGTERM (128 + SIGINT, as a shell reports Ctrl-C).
INTERRUPTED_EXIT = 130

KERNEL_COMMANDS = ("run", "interaction", "faults", "stress", "sim-to-real", "interfaces", "avoidance", "sweep")


def kernels_note() -> str | None:
    """One line saying that the compiled kernels are missing and how to build them.

    None when they are built, or when no compiler could build them (``mobman native status`` explains that).
    """
    from mobman.backends.native import library
    from mobman.errors import BuildError

    try:
        tc = library.find_toolchain()
    except BuildError:
        return None
    if all(library.library_path(tc, ext).is_file() for ext in library.EXTENSIONS):
        return None
    return (
        "the compiled kernels are not built, so the runs take Python's law and plant, several times slower: "
        f"`mobman native build` builds them once ({library.KERNELS.duration})"
    )


def _command_period(args: argparse.Namespace) -> int:
    """The control periods per command of ``--command-rate`` (1 without it), refused unless it divides ``--rate``."""
    rate = getattr(args, "command_rate", None)
    if rate is None:
        return 1
    control = float(getattr(args, "rate", 1000.0))
    if not (rate > 0.0 and math.isfinite(rate)):
        raise MobmanError(f"--command-rate must be a number > 0 [Hz], got {rate}")
    period = control / rate
    if abs(period - round(period)) > 1e-9 * period or round(period) < 1:
        raise MobmanError(f"--command-rate {rate:g} Hz must divide --rate {control:g} Hz (e.g. {control / 10:g})")
    return int(round(period))
