"""Command-line interface: ``mobman reproduce``, ``run``, ``interaction``, ``faults``, ``stress``, ``sweep``,
``inspect``, ``native``.

Every option is checked before any work is done or anything is printed. Errors are printed as one line, with
the options they name spelled as this command line's flags (:data:`API_FLAGS`), and the exit code is 2 (bad
input or a failed run); ``--debug`` shows the traceback instead.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import sys
import time
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

from mobman.errors import BuildError, InputError, MobmanError, ModelError, SimulationError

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
}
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
    """An argument parser whose help shows the defaults (its subparsers are of this class too)."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        kwargs.setdefault("formatter_class", _HelpFormatter)
        super().__init__(*args, **kwargs)


def _reproduce(args: argparse.Namespace) -> int:
    from mobman.sim.metrics import summarize
    from mobman.studies.scenarios import PAPER_CASES, run_paper_case, run_paper_case_full
    from mobman.viz.animation import export_run_html
    from mobman.viz.figures import paper_figures

    _check_positive(args, "rate", "fps")
    interface = _interface(args)
    if args.plant is None and (interface["actuation"].mode != "torque" or not interface["sensing"].exact):
        raise InputError("--actuation, --odometry and the sensing flags need --plant exact or --plant mujoco")
    out = _ensure_dir(args.out)
    started = time.perf_counter()
    results, summaries = [], []
    for case in PAPER_CASES:
        where = "" if args.plant is None else f" (full mode on the {args.plant} plant)"
        print(f"running {case.title}{where} ...", flush=True)
        with _keep_partial_log(out, case.name):
            if args.plant is None:
                res = run_paper_case(case, control_rate_hz=args.rate, progress=not args.quiet)
            else:
                res = run_paper_case_full(case, control_rate_hz=args.rate, progress=not args.quiet, **interface)
        saved = res.save(out, case.name)
        print(f"  log: {saved.npz}, {saved.json}")
        if args.html:
            html = export_run_html(res, out / f"{case.name}.html", fps=args.fps)
            print(f"  animation: {html}")
        results.append(res)
        summaries.append(summarize(res, case.name))
    for path in paper_figures(results, out):
        print(f"  figure: {path}")
    (out / "summary.json").write_text(json.dumps([s.as_dict() for s in summaries], indent=2) + "\n", encoding="utf-8")
    print("\nsummary")
    for s in summaries:
        print("  " + s.line())
    print(f"done in {time.perf_counter() - started:.1f} s; results in {out}/")
    return 0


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
    out = Path(path)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise MobmanError(f"cannot create output directory {out}: {exc.strerror or exc}") from None
    return out


def _check_positive(args: argparse.Namespace, *names: str) -> None:
    """Refuse a non-positive or non-finite option before any work is done (the message names the flag)."""
    from mobman._validation import finite_float

    for name in names:
        finite_float(f"--{name.replace('_', '-')}", getattr(args, name), positive=True)


def _backend_line(backend: str | None, law_backend: str | None = None) -> str:
    """Which code ran the full-mode plant and law, and why."""
    if backend == "mujoco":
        law = "compiled kernels" if law_backend == "native" else "Python"
        return f"MuJoCo plant; the law in {law}"
    if backend == "native":
        return "compiled kernels (built; `mobman native status` shows where)"
    return "Python (the compiled kernels are not built: `mobman native build` builds them, about 2 min)"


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


def _run_robot(args: argparse.Namespace) -> tuple[Any, str]:
    """What ``run`` runs: a robot name or a loaded URDF robot, and the stem of its output files."""
    if args.urdf is None:
        given = [flag for flag, _ in _URDF_OPTIONS if getattr(args, flag[2:].replace("-", "_")) is not None]
        if given:
            raise InputError(f"{given[0]} applies to --urdf only; a named robot sets its own")
        return args.robot or "paper", args.robot or "paper"
    if args.robot is not None:
        raise InputError("give --robot or --urdf, not both")
    return _urdf_robot(args), Path(args.urdf).stem


def _check_meshes(robot: Any) -> None:
    """Refuse, before the run, a robot whose animation could not find its meshes."""
    from mobman.viz.geometry import visual_model

    try:
        visual_model(robot)
    except ModelError as exc:
        hint = "give the directory that holds its packages with {package_dirs}, or skip the animation with --no-html"
        exc.add_hint(hint, {"package_dirs": ("dir",)})
        raise


def _run(args: argparse.Namespace) -> int:
    from mobman.studies.scenarios import check_mode, run_named, whole_body_setup

    _check_positive(args, "duration", "rate", "speed", "fps")
    world = _load_obstacles(args)
    interface = _interface(args)
    avoidance = _avoidance(args, world, interface)
    if args.mode == "paper" and (interface["plant"] != "exact" or interface["actuation"].mode != "torque"
                                 or not interface["sensing"].exact):  # fmt: skip
        raise InputError("--plant, --actuation, --odometry and the sensing flags apply to --mode full")
    robot, stem = _run_robot(args)
    setup = whole_body_setup(robot)
    check_mode(setup, args.mode)
    if args.html and args.urdf is not None:
        _check_meshes(setup.robot)
    out = _ensure_dir(args.out)
    name = f"{stem}_{args.path}_{args.mode}" + ("" if args.plant == "exact" else f"_{args.plant}")
    print(f"running {stem} on the {args.path} path in {args.mode} mode for {args.duration:g} s ...", flush=True)
    with _keep_partial_log(out, name):
        res = run_named(
            setup,
            args.path,
            args.mode,
            duration_s=args.duration,
            control_rate_hz=args.rate,
            compensation=args.compensation,
            coordination=args.coordination,
            speed_m_s=args.speed,
            seed=args.seed,
            progress=not args.quiet,
            limits="urdf" if args.limits == "urdf" else None,
            limit_handling=args.limit_handling,
            world=world,
            **avoidance,
            **(interface if args.mode == "full" else {}),
        )
    _report_run(args, res, out, name)
    if world is not None:
        from mobman.sim.metrics import clearance_check

        print(clearance_check(res, world).line())
    return 0


def _load_obstacles(args: argparse.Namespace) -> Any:
    """The world of ``--obstacles`` (None without it), read before any work."""
    if args.obstacles is None:
        return None
    from mobman.description.obstacles import load_world

    if args.mode != "full":
        raise InputError("--obstacles applies to --mode full")
    return load_world(Path(args.obstacles))


def _avoidance(args: argparse.Namespace, world: Any, interface: dict[str, Any]) -> dict[str, Any]:
    """``avoidance`` and ``clearance`` of :func:`mobman.studies.scenarios.run_named` from ``--no-avoidance`` and
    ``--clearance-margin``, checked before any work (an empty dict without ``--obstacles``)."""
    if world is None:
        if args.no_avoidance or args.clearance_margin is not None:
            raise InputError("--no-avoidance and --clearance-margin apply with --obstacles")
        return {}
    if args.no_avoidance:
        if args.clearance_margin is not None:
            raise InputError("--clearance-margin applies to the avoiding law; drop it or --no-avoidance")
        return {"avoidance": False}
    from mobman.control.clearance import ClearanceOptions
    from mobman.sim.full_loop import check_avoidance

    check_avoidance(interface["actuation"].mode, args.limits == "urdf", args.limit_handling)
    default = ClearanceOptions()
    margin = default.margin_m if args.clearance_margin is None else args.clearance_margin
    reach = max(0.0, margin - default.margin_m)  # the influence distances keep their reach beyond the margin
    options = ClearanceOptions(
        margin_m=margin, influence_m=default.influence_m + reach, arm_influence_m=default.arm_influence_m + reach
    )
    return {"avoidance": True, "clearance": options}


def _report_run(args: argparse.Namespace, res: Any, out: Path, name: str) -> None:
    """Save the run's log, figures and animation, and print where they are and how the run went."""
    from mobman.studies.interaction import errors_after
    from mobman.viz.animation import export_run_html
    from mobman.viz.figures import plot_run_paths, plot_run_tracking

    saved = res.save(out, name)
    if args.mode == "full":
        print(f"  backend: {_backend_line(res.info.backends.plant, res.info.backends.law)}")
    print(f"  log: {saved.npz}, {saved.json}")
    for path in (plot_run_paths(res, out / f"{name}_paths.png"), plot_run_tracking(res, out / f"{name}_tracking.png")):
        print(f"  figure: {path}")
    if args.html:
        print(f"  animation: {export_run_html(res, out / f'{name}.html', fps=args.fps)}")
    settle = min(2.0, 0.5 * args.duration)  # the transient; shorter runs are judged on their second half
    ee_rms, ee_max, pr_rms = errors_after(res, settle)
    w = res["manipulability"] / res.info.max_manipulability
    print(
        f"end effector RMS error after {settle:g} s: {ee_rms:.3e} m (max {ee_max:.3e} m); Pr RMS error {pr_rms:.3e} m; "
        f"manipulability after {settle:g} s >= {100 * w[res.t >= settle].min():.2f} % of the preferred configuration's"
    )
    if args.mode == "full":
        _print_estimate(res, settle)
        _print_limit_check(res, enforced=args.limits == "urdf")


def _print_estimate(res: Any, settle: float) -> None:
    """What the robot believed (when its sensing was not exact) and how its wheels slipped (on MuJoCo)."""
    import numpy as np

    from mobman.sim.sensing import pose_error

    late = res.t >= settle
    if "ee_est" in res.log and res.info.sensing.describe() != "exact":
        est = np.linalg.norm(res["ee_est"] - res["ee_des"], axis=1)[late]
        drift = pose_error(res["pose_est"], res["coords"][:, :3])[-1]
        print(
            f"as the robot estimates it: end effector RMS error after {settle:g} s {np.sqrt(np.mean(est**2)):.3e} m "
            f"(sensing: {res.info.sensing.describe()}); pose estimate off by {drift[0]:.3e} m, "
            f"{drift[1]:.2e} rad at the end"
        )
    if "slip" in res.log:
        slip = np.hypot(res["slip"][:, 0], res["slip"][:, 1])
        print(f"wheel slip at P0: max {slip.max():.3e} m/s, RMS {np.sqrt(np.mean(slip**2)):.3e} m/s")


def _print_limit_check(res: Any, *, enforced: bool) -> None:
    """The run against the robot's URDF limits, whether or not they were enforced (a user learns when a run
    asks more than the robot's motors have)."""
    from mobman.description.limits import urdf_limits
    from mobman.sim.metrics import check_limits

    c = check_limits(res, urdf_limits(res.robot))
    limited = res.log.get("limited")
    share = f"; the law was limited in {100 * limited.mean():.1f} % of the samples" if limited is not None else ""
    detour = res.log.get("detour_m")
    if detour is not None and detour.any():
        share += f" (Pr's target moved round the obstacles in {100 * (detour > 0).mean():.1f} %)"
    what = "URDF limits" if enforced else "URDF limits (not enforced; --limits urdf enforces them)"
    print(
        f"{what}: {c.total} violating samples (torque {c.torque_violations}, rate {c.rate_violations}, "
        f"position {c.position_violations}); worst |tau| / effort {c.worst_torque_ratio:.3f}, "
        f"|nu| / velocity limit {c.worst_rate_ratio:.3f}{share}"
    )


def _write_study(out: Path, stem: str, table: str, rows: Sequence[Any]) -> None:
    """Write a study's Markdown table and its rows as JSON, and print the table."""
    (out / f"{stem}.md").write_text(table + "\n", encoding="utf-8")
    (out / f"{stem}.json").write_text(json.dumps([r.as_dict() for r in rows], indent=2) + "\n", encoding="utf-8")
    print(table)


def _interaction(args: argparse.Namespace) -> int:
    from mobman.studies.interaction import interaction_study, interaction_table

    _check_positive(args, "duration", "rate")
    out = _ensure_dir(args.out)
    rows = interaction_study(
        args.robot, args.path, duration_s=args.duration, control_rate_hz=args.rate, coordination=args.coordination
    )
    _write_study(out, f"interaction_{args.robot}_{args.path}", interaction_table(rows), rows)
    return 0


def _faults(args: argparse.Namespace) -> int:
    from mobman.studies.robustness import fault_study, fault_table

    _check_positive(args, "duration", "rate")
    out = _ensure_dir(args.out)
    rows = fault_study(
        args.robot, args.path, duration_s=args.duration, control_rate_hz=args.rate, coordination=args.coordination
    )
    _write_study(out, f"faults_{args.robot}_{args.path}", fault_table(rows), rows)
    return 0


def _stress(args: argparse.Namespace) -> int:
    from mobman.studies.stress import stress_study, stress_table
    from mobman.viz.figures import plot_coordination

    _check_positive(args, "duration", "rate")
    out = _ensure_dir(args.out)
    rows, runs = stress_study(args.robot, duration_s=args.duration, control_rate_hz=args.rate)
    _write_study(out, f"stress_{args.robot}", stress_table(rows), rows)
    scenario = next(iter(dict.fromkeys(s for s, _ in runs)))
    shown = {law: res for (s, law), res in runs.items() if s == scenario and law.endswith("limited")}
    print(f"  figure: {plot_coordination(shown, out / f'coordination_{args.robot}.png')}")
    return 0


def _sim_to_real(args: argparse.Namespace) -> int:
    from mobman.sim.mujoco import mujoco_module
    from mobman.studies.sim_to_real import sim_to_real_study, sim_to_real_table
    from mobman.viz.sim_to_real import plot_sim_to_real

    _check_positive(args, "duration")
    mujoco_module()  # a missing package is said before the first run
    out = _ensure_dir(args.out)
    rows, results = sim_to_real_study(duration_s=args.duration, progress=not args.quiet)
    _write_study(out, "sim_to_real", sim_to_real_table(rows), rows)
    print(f"  figure: {plot_sim_to_real(results, out / 'sim_to_real.png')}")
    return 0


def _avoidance_study(args: argparse.Namespace) -> int:
    from mobman.studies.avoidance import avoidance_study, avoidance_table
    from mobman.viz.animation import export_run_html
    from mobman.viz.avoidance import plot_avoidance

    _check_positive(args, "duration")
    out = _ensure_dir(args.out)
    rows, results = avoidance_study(duration_s=args.duration, progress=not args.quiet)
    _write_study(out, "avoidance", avoidance_table(rows), rows)
    for case, res in results.items():
        stem = "tiago_circle_cylinder_" + case.replace(" ", "_")
        res.save(out, stem)
        if args.html:
            print(f"  animation: {export_run_html(res, out / f'{stem}.html')}")
    print(f"  figure: {plot_avoidance(results, out / 'avoidance.png')}")
    return 0


def _inspect(args: argparse.Namespace) -> int:
    import warnings

    if (args.urdf is None) == (args.urdf_file is None):
        raise InputError("give the URDF file once: mobman inspect FILE, or mobman inspect --urdf FILE")
    args.urdf = args.urdf or args.urdf_file
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        robot = _urdf_robot(args)
    print(robot.summary())
    for w in caught:
        print(f"warning: {w.message}")
    return 0


def _native(args: argparse.Namespace) -> int:
    from mobman.backends.native import library

    if args.action == "build":
        for path in library.build_all(force=args.force):
            print(path)
        return 0
    try:
        tc = library.find_toolchain()
    except BuildError as exc:
        print(f"compiler: none ({exc})")
        print("library:  not built (no compiler to build it; mobman runs in Python)")
        return 0
    print(f"compiler: {tc.compiler} ({tc.version})")
    print(f"headers:  {', '.join(tc.include_dirs)}")
    for extension in library.EXTENSIONS:
        path = library.library_path(tc, extension)
        state = "built" if path.is_file() else "not built: run `mobman native build`"
        print(f"library:  {path} ({extension.source.name}; {state})")
    return 0


def _add_reproduce(sub: Any) -> None:
    rep = sub.add_parser("reproduce", help="run the seed's two cases and write logs, figures and animations")
    rep.add_argument("--out", required=True, help="output directory")
    rep.add_argument("--rate", type=float, default=1000.0, help="control rate [Hz]")
    rep.add_argument("--no-html", dest="html", action="store_false", help="skip the MeshCat HTML animations")
    rep.add_argument("--fps", type=float, default=30.0, help="animation frame rate [1/s]")
    rep.add_argument("--quiet", action="store_true", help="no progress bars")
    _add_interface_options(rep, plant_default=None, plant_help=_REPRODUCE_PLANT_HELP)
    rep.set_defaults(func=_reproduce)


_RUN_PLANT_HELP = (
    "full mode: exact = mobman's coupled dynamics (wheels never slip); mujoco = an independent MuJoCo model of "
    "the robot with wheel contacts (pip install 'mobman[mujoco]')"
)
_REPRODUCE_PLANT_HELP = (
    "run the cases in full mode (the seed's coordination) on this plant: exact = mobman's coupled dynamics, "
    "mujoco = an independent MuJoCo model with wheel contacts; not given: the seed's paper mode"
)


def _add_interface_options(p: argparse.ArgumentParser, *, plant_default: str | None, plant_help: str) -> None:
    """The plant, actuation and sensing flags of a full-mode run (:func:`_interface`); ``run`` defaults to the
    exact plant, ``reproduce`` to the seed's paper mode (no plant)."""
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
        from mobman.sim.mujoco import mujoco_module

        mujoco_module()  # a missing package is said now, not after the run's set-up
    sensing = SensingOptions(
        wheel_encoder_resolution_rad=args.wheel_encoder_resolution,
        arm_encoder_resolution=args.arm_encoder_resolution,
        odometry=args.odometry,
        localization_rate_hz=args.localization_rate,
        localization_noise_m=args.localization_noise,
        localization_noise_rad=args.localization_heading_noise,
    )
    actuation = ActuationOptions(mode=args.actuation, delay_periods=args.actuation_delay)
    return {"plant": plant, "actuation": actuation, "sensing": sensing}


def _add_robot_and_path(p: argparse.ArgumentParser, *, urdf: bool = False) -> None:
    """--robot, --path, --out, --duration and --rate, shared by run and the studies; with ``urdf``, --urdf and
    the loader's flags as well."""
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


def _add_obstacle_flags(run: argparse.ArgumentParser) -> None:
    """``--obstacles``, ``--no-avoidance`` and ``--clearance-margin`` of ``mobman run``."""
    run.add_argument("--obstacles", metavar="FILE", help=_OBSTACLES_HELP)
    run.add_argument(
        "--no-avoidance", action="store_true", help="with --obstacles: record and measure them only (default: avoid)"
    )
    run.add_argument(
        "--clearance-margin", type=float, metavar="M", default=None,
        help="with --obstacles: the clearance kept to obstacles [m]; the influence distances grow with it "
        "(default: 0.05)",
    )  # fmt: skip


_OBSTACLES_HELP = (
    "full mode: a JSON world of obstacles (docs/obstacles.md), checked at the start pose, kept clear of by the "
    "limited law's QP (unless --no-avoidance) and measured after the run"
)


def _add_run(sub: Any) -> None:
    from mobman.control.whole_body import COMPENSATIONS, COORDINATIONS
    from mobman.sim.full_loop import LIMIT_HANDLINGS

    run = sub.add_parser("run", help="one coordinated run of a robot on a path: log, figures, animation")
    _add_robot_and_path(run, urdf=True)
    run.add_argument(
        "--mode",
        choices=("paper", "full"),
        default="full",
        help="full: coupled model, one controller (default); paper: the seed's split",
    )
    run.add_argument(
        "--compensation",
        choices=COMPENSATIONS,
        default="full",
        help="coupling terms the full-mode torque law uses",
    )
    run.add_argument(
        "--coordination",
        choices=COORDINATIONS,
        default="arm_leads",
        help="full mode: arm_leads (the arm tracks the path, Pr follows the end effector; default) or seed "
        "(Pr moves with the end effector)",
    )
    run.add_argument(
        "--limits",
        choices=("none", "urdf"),
        default="none",
        help="full mode: urdf = the URDF's effort, velocity and position limits hold (actuators saturate, the "
        "law respects them); none = no limits (default)",
    )
    run.add_argument(
        "--limit-handling",
        choices=LIMIT_HANDLINGS,
        default="qp",
        help="with --limits urdf: qp = the limited law (default), clip = the unconstrained law, torques clipped",
    )
    _add_obstacle_flags(run)
    _add_interface_options(run, plant_default="exact", plant_help=_RUN_PLANT_HELP)
    run.add_argument("--speed", type=float, default=0.3, help="end-effector path speed [m/s]")
    run.add_argument("--seed", type=int, default=0, help="seed of the online path")
    run.add_argument("--no-html", dest="html", action="store_false", help="skip the MeshCat HTML animation")
    run.add_argument("--fps", type=float, default=30.0, help="animation frame rate [1/s]")
    run.add_argument("--quiet", action="store_true", help="no progress bar")
    run.set_defaults(func=_run)


def _add_studies(sub: Any) -> None:
    from mobman.control.whole_body import COORDINATIONS

    for name, help_text, func in (
        ("interaction", "the dynamic interaction study: four torque laws on one run", _interaction),
        ("faults", "the controller under sensor noise, saturation, payload, wrong radius", _faults),
    ):
        p = sub.add_parser(name, help=help_text)
        _add_robot_and_path(p)
        p.add_argument(
            "--coordination",
            choices=COORDINATIONS,
            default="seed",
            help="the law studied: seed (Pr moves with the end effector; default) or arm_leads",
        )
        p.set_defaults(func=func)
    stress = sub.add_parser(
        "stress", help="scenarios where the URDF limits bind: laws with and without limits, and the limited law"
    )
    stress.add_argument(
        "--robot",
        choices=("tiago", "paper", "panda-on-platform", "ur5-on-platform"),
        default="tiago",
        help="a robot mobman knows",
    )
    stress.add_argument("--out", required=True, help="output directory")
    stress.add_argument("--duration", type=float, default=10.0, help="simulated time per run [s]")
    stress.add_argument("--rate", type=float, default=1000.0, help="control rate [Hz]")
    stress.set_defaults(func=_stress)
    s2r = sub.add_parser(
        "sim-to-real",
        help="paper case i and the TIAGo circle on mobman's plant and on MuJoCo, through torques and velocities, "
        "with exact sensing and odometry: table and figure",
    )
    s2r.add_argument("--out", required=True, help="output directory")
    s2r.add_argument("--duration", type=float, default=10.0, help="simulated time per run [s]")
    s2r.add_argument("--quiet", action="store_true", help="no progress lines")
    s2r.set_defaults(func=_sim_to_real)
    avoid = sub.add_parser(
        "avoidance",
        help="TIAGo under its URDF limits on the circle with a cylinder on the platform's path, without and with "
        "obstacle avoidance: table, figure, logs and animations",
    )
    avoid.add_argument("--out", required=True, help="output directory")
    avoid.add_argument("--duration", type=float, default=10.0, help="simulated time per run [s]")
    avoid.add_argument("--no-html", dest="html", action="store_false", help="skip the HTML animations")
    avoid.add_argument("--quiet", action="store_true", help="no progress lines")
    avoid.set_defaults(func=_avoidance_study)


def _add_native_and_inspect(sub: Any) -> None:
    nat = sub.add_parser("native", help="build or inspect the compiled plant (C++ on Pinocchio's headers)")
    nat.add_argument("action", choices=("build", "status"), help="build: compile it if not cached; status: report")
    nat.add_argument("--force", action="store_true", help="rebuild even if a cached library exists")
    nat.set_defaults(func=_native)

    ins = sub.add_parser("inspect", help="print what mobman sees in a URDF")
    ins.add_argument("urdf_file", nargs="?", metavar="FILE", help="path to the URDF file (or --urdf FILE)")
    ins.add_argument("--urdf", metavar="FILE", help="path to the URDF file")
    _add_urdf_options(ins, aliases=("--wheels", "--arm", "--end-effector"))
    ins.set_defaults(func=_inspect)


def build_parser() -> argparse.ArgumentParser:
    """The ``mobman`` command line: one subcommand per job."""
    from mobman import __version__
    from mobman.studies.sweep import add_cli as add_sweep_cli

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
    return parser


def _show_warning(message: Any, category: Any, filename: str, lineno: int, file: Any = None, line: Any = None) -> None:
    """A warning as one line on stderr, "mobman: warning: ...", without the source line Python shows."""
    print(f"mobman: warning: {message}", file=sys.stderr if file is None else file)


def main(argv: Sequence[str] | None = None) -> int:
    import warnings

    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        with warnings.catch_warnings():
            warnings.showwarning = _show_warning
            return int(args.func(args))
    except MobmanError as exc:
        if args.debug:
            raise
        print(f"mobman: error: {exc.spelled(API_FLAGS)}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
