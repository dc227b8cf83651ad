"""Command-line interface: ``mobman reproduce``, ``run``, ``interaction``, ``faults``, ``stress``, ``sweep``,
``inspect``, ``native``.

Errors are printed as one line and the exit code is 2 (bad input or a failed
run); ``--debug`` shows the traceback instead.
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

from mobman.errors import MobmanError, SimulationError


def _reproduce(args: argparse.Namespace) -> int:
    from mobman.sim.metrics import summarize
    from mobman.studies.scenarios import PAPER_CASES, run_paper_case
    from mobman.viz.animation import export_run_html
    from mobman.viz.figures import paper_figures

    _check_positive(args, "rate", "fps")
    out = _ensure_dir(args.out)
    started = time.perf_counter()
    results, summaries = [], []
    for case in PAPER_CASES:
        print(f"running {case.title} ...", flush=True)
        with _keep_partial_log(out, case.name):
            res = run_paper_case(case, control_rate_hz=args.rate, progress=not args.quiet)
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


def _backend_line(backend: str | None) -> str:
    """Which code ran the full-mode plant and law, and why."""
    if backend == "native":
        return "compiled kernels (built; `mobman native status` shows where)"
    return "Python (the compiled kernels are not built: `mobman native build` builds them, about 2 min)"


def _run(args: argparse.Namespace) -> int:
    from mobman.studies.interaction import errors_after
    from mobman.studies.scenarios import run_named
    from mobman.viz.animation import export_run_html
    from mobman.viz.figures import plot_run_paths, plot_run_tracking

    _check_positive(args, "duration", "rate", "speed", "fps")
    out = _ensure_dir(args.out)
    name = f"{args.robot}_{args.path}_{args.mode}"
    print(f"running {args.robot} on the {args.path} path in {args.mode} mode for {args.duration:g} s ...", flush=True)
    with _keep_partial_log(out, name):
        res = run_named(
            args.robot,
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
        )
    saved = res.save(out, name)
    if args.mode == "full":
        print(f"  backend: {_backend_line(res.metadata.get('backend'))}")
    print(f"  log: {saved.npz}, {saved.json}")
    for path in (plot_run_paths(res, out / f"{name}_paths.png"), plot_run_tracking(res, out / f"{name}_tracking.png")):
        print(f"  figure: {path}")
    if args.html:
        print(f"  animation: {export_run_html(res, out / f'{name}.html', fps=args.fps)}")
    settle = min(2.0, 0.5 * args.duration)  # the transient; shorter runs are judged on their second half
    ee_rms, ee_max, pr_rms = errors_after(res, settle)
    w = res["manipulability"] / res.metadata["max_manipulability"]
    print(
        f"end effector RMS error after {settle:g} s: {ee_rms:.3e} m (max {ee_max:.3e} m); Pr RMS error {pr_rms:.3e} m; "
        f"manipulability after {settle:g} s >= {100 * w[res.t >= settle].min():.2f} % of the preferred configuration's"
    )
    if args.mode == "full":
        _print_limit_check(res, enforced=args.limits == "urdf")
    return 0


def _print_limit_check(res: Any, *, enforced: bool) -> None:
    """The run against the robot's URDF limits, whether or not they were enforced (a user learns when a run
    asks more than the robot's motors have)."""
    from mobman.description.limits import urdf_limits
    from mobman.sim.metrics import check_limits

    c = check_limits(res, urdf_limits(res.robot))
    limited = res.log.get("limited")
    share = f"; the law was limited in {100 * limited.mean():.1f} % of the samples" if limited is not None else ""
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

    out = _ensure_dir(args.out)
    rows = interaction_study(
        args.robot, args.path, duration_s=args.duration, control_rate_hz=args.rate, coordination=args.coordination
    )
    _write_study(out, f"interaction_{args.robot}_{args.path}", interaction_table(rows), rows)
    return 0


def _faults(args: argparse.Namespace) -> int:
    from mobman.studies.robustness import fault_study, fault_table

    out = _ensure_dir(args.out)
    rows = fault_study(
        args.robot, args.path, duration_s=args.duration, control_rate_hz=args.rate, coordination=args.coordination
    )
    _write_study(out, f"faults_{args.robot}_{args.path}", fault_table(rows), rows)
    return 0


def _stress(args: argparse.Namespace) -> int:
    from mobman.studies.stress import stress_study, stress_table
    from mobman.viz.figures import plot_coordination

    out = _ensure_dir(args.out)
    rows, runs = stress_study(args.robot, duration_s=args.duration, control_rate_hz=args.rate)
    _write_study(out, f"stress_{args.robot}", stress_table(rows), rows)
    scenario = next(iter(dict.fromkeys(s for s, _ in runs)))
    shown = {law: res for (s, law), res in runs.items() if s == scenario and law.endswith("limited")}
    print(f"  figure: {plot_coordination(shown, out / f'coordination_{args.robot}.png')}")
    return 0


def _inspect(args: argparse.Namespace) -> int:
    import warnings

    from mobman.description.loader import load_urdf

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        robot = load_urdf(
            args.urdf,
            wheel_joints=tuple(args.wheels) if args.wheels else None,
            arm_joints=tuple(args.arm) if args.arm else None,
            end_effector_frame=args.end_effector,
            package_dirs=tuple(args.package_dir or ()),
        )
    print(robot.summary())
    for w in caught:
        print(f"warning: {w.message}")
    return 0


def _native(args: argparse.Namespace) -> int:
    from mobman.backends.native import library

    if args.action == "build":
        print(library.build(force=args.force))
        return 0
    tc = library.find_toolchain()
    path = library.library_path(tc)
    print(f"compiler: {tc.compiler} ({tc.version})")
    print(f"headers:  {', '.join(tc.include_dirs)}")
    print(f"library:  {path} ({'built' if path.is_file() else 'not built: run `mobman native build`'})")
    return 0


def _add_reproduce(sub: Any) -> None:
    rep = sub.add_parser("reproduce", help="run the seed's two cases and write logs, figures and animations")
    rep.add_argument("--out", required=True, help="output directory")
    rep.add_argument("--rate", type=float, default=1000.0, help="control rate [Hz] (default 1000)")
    rep.add_argument("--no-html", dest="html", action="store_false", help="skip the MeshCat HTML animations")
    rep.add_argument("--fps", type=float, default=30.0, help="animation frame rate [1/s] (default 30)")
    rep.add_argument("--quiet", action="store_true", help="no progress bars")
    rep.set_defaults(func=_reproduce)


def _add_robot_and_path(p: argparse.ArgumentParser) -> None:
    """--robot, --path, --out, --duration and --rate, shared by run and the studies."""
    from mobman.description.robots import ROBOT_NAMES
    from mobman.studies.scenarios import PATH_NAMES

    p.add_argument("--robot", choices=ROBOT_NAMES, default="paper")
    p.add_argument("--path", choices=PATH_NAMES, default="circle")
    p.add_argument("--out", required=True, help="output directory")
    p.add_argument("--duration", type=float, default=10.0, help="simulated time [s] (default 10)")
    p.add_argument("--rate", type=float, default=1000.0, help="control rate [Hz] (default 1000)")


def _add_run(sub: Any) -> None:
    from mobman.control.whole_body import COMPENSATIONS, COORDINATIONS
    from mobman.sim.full_loop import LIMIT_HANDLINGS

    run = sub.add_parser("run", help="one coordinated run of a robot on a path: log, figures, animation")
    _add_robot_and_path(run)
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
        help="coupling terms the full-mode torque law uses (default full)",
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
    run.add_argument("--speed", type=float, default=0.3, help="end-effector path speed [m/s] (default 0.3)")
    run.add_argument("--seed", type=int, default=0, help="seed of the online path (default 0)")
    run.add_argument("--no-html", dest="html", action="store_false", help="skip the MeshCat HTML animation")
    run.add_argument("--fps", type=float, default=30.0, help="animation frame rate [1/s] (default 30)")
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
    stress.add_argument("--robot", choices=("tiago", "paper", "panda-on-platform", "ur5-on-platform"), default="tiago")
    stress.add_argument("--out", required=True, help="output directory")
    stress.add_argument("--duration", type=float, default=10.0, help="simulated time per run [s] (default 10)")
    stress.add_argument("--rate", type=float, default=1000.0, help="control rate [Hz] (default 1000)")
    stress.set_defaults(func=_stress)


def _add_native_and_inspect(sub: Any) -> None:
    nat = sub.add_parser("native", help="build or inspect the compiled plant (C++ on Pinocchio's headers)")
    nat.add_argument("action", choices=("build", "status"), help="build: compile it if not cached; status: report")
    nat.add_argument("--force", action="store_true", help="rebuild even if a cached library exists")
    nat.set_defaults(func=_native)

    ins = sub.add_parser("inspect", help="print what mobman sees in a URDF")
    ins.add_argument("urdf", help="path to the URDF file")
    ins.add_argument("--wheels", nargs=2, metavar=("RIGHT", "LEFT"), help="driving wheel joints")
    ins.add_argument("--arm", nargs="+", help="arm joints to control")
    ins.add_argument("--end-effector", help="end-effector frame")
    ins.add_argument("--package-dir", action="append", help="directory holding package:// paths")
    ins.set_defaults(func=_inspect)


def build_parser() -> argparse.ArgumentParser:
    """The ``mobman`` command line: one subcommand per job."""
    from mobman import __version__
    from mobman.studies.sweep import add_cli as add_sweep_cli

    parser = argparse.ArgumentParser(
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


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args))
    except MobmanError as exc:
        if args.debug:
            raise
        print(f"mobman: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
