"""``mobman run``: one coordinated run of a named robot or of a URDF on a path, with obstacles or without.

What it reports: the log, figures, animation, tracking errors, the estimate, the limit check and the clearances.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from mobman.cli.common import (
    _URDF_OPTIONS,
    _add_interface_options,
    _add_robot_and_path,
    _check_positive,
    _ensure_dir,
    _interface,
    _keep_partial_log,
    _urdf_robot,
)
from mobman.errors import InputError, ModelError, RunInterrupted


def _backend_line(backend: str | None, law_backend: str | None = None) -> str:
    """Which code ran the full-mode plant and law, and why."""
    if backend == "mujoco":
        law = "compiled kernels" if law_backend == "native" else "Python"
        return f"MuJoCo plant; the law in {law}"
    if backend == "native":
        return "compiled kernels (built; `mobman native status` shows where)"
    return "Python (the compiled kernels are not built: `mobman native build` builds them)"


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
    from mobman.sim.simulation import build
    from mobman.studies.scenarios import named_spec, whole_body_setup

    _check_positive(args, "duration", "rate", "speed", "fps")
    if args.limits is None:  # full mode runs under the robot's own limits unless the law cannot take them
        unconstrained = args.compensation != "full" and args.actuation == "torque"
        args.limits = "urdf" if args.mode == "full" and not unconstrained else "none"
    for optional in ("tracking_tolerance", "radius"):
        if getattr(args, optional) is not None:
            _check_positive(args, optional)
    world = _load_obstacles(args)
    interface = _interface(args)
    avoidance = _avoidance(args, world, interface)
    if args.mode == "paper" and (interface["plant"] != "exact" or interface["actuation"].mode != "torque"
                                 or not interface["sensing"].exact):  # fmt: skip
        raise InputError("--plant, --actuation, --odometry and the sensing flags apply to --mode full")
    robot, stem = _run_robot(args)
    setup = whole_body_setup(robot)
    own_path = None
    if args.path_file is not None:
        from mobman.studies.path_files import load_path_file

        if args.radius is not None or args.center is not None:
            raise InputError("--radius and --center shape the circle; a --path-file gives its own path")
        from mobman.studies.hand_orientation import hand_rotation

        start = hand_rotation(setup.robot, setup.robot.neutral_coordinates(arm=setup.preferred.arm_q))
        own_path = load_path_file(args.path_file, setup.start_point(), speed_m_s=args.speed, start_rotation=start)
        args.path = Path(args.path_file).stem
    orientation = _orientation(args, own_path)
    spec = named_spec(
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
        **({} if args.tracking_tolerance is None else {"tracking_tolerance_m": args.tracking_tolerance}),
        radius_m=args.radius,
        center_m=args.center,
        path=own_path,
        orientation=orientation,
        tool_axis=args.tool_axis,
        planner=_planner(args),
    )  # every rule about which choices combine is checked here, before any work
    if args.html and args.urdf is not None:
        _check_meshes(spec.robot)
    if args.bag is not None:
        from mobman.ros2.bag import check_bag_path

        check_bag_path(args.bag)  # before the run: an existing file, a missing folder, rosbags not installed
    out = _ensure_dir(args.out)
    name = f"{stem}_{args.path}_{args.mode}" + ("" if args.plant == "exact" else f"_{args.plant}")
    if not args.overwrite and ((out / f"{name}.npz").exists() or (out / f"{name}.json").exists()):
        raise InputError(f"{out} holds a run named {name} already ({name}.npz): choose another --out, or give "
                         "--overwrite to replace it")  # fmt: skip
    print(f"running {stem} on the {args.path} path in {args.mode} mode for {args.duration:g} s ...", flush=True)
    with _keep_partial_log(out, name):
        sim = build(spec)
        res = sim.run()
    failed = _report_run(args, res, out, name)
    if sim.planner is not None:
        print(sim.planner.line())
    if args.bag is not None:
        from mobman.ros2.bag import write_bag

        bag = write_bag(res, args.bag)
        print(f"  bag: {bag.path} ({bag.message_count} messages on {len(bag.message_counts)} topics, rosbag2 MCAP)")
    if world is not None:
        from mobman.sim.metrics import clearance_check

        print(clearance_check(res, world).line())
    return STRICT_EXIT if args.strict and failed else 0


#: The exit code of ``mobman run --strict`` when the run lost its path or broke a URDF limit.
STRICT_EXIT = 3


def _planner(args: argparse.Namespace) -> Any:
    """``--planner``: the platform's receding-horizon planner with its defaults (mobman.planning), or None."""
    if not args.planner:
        return None
    from mobman.planning import PlannerOptions

    return PlannerOptions()


def _orientation(args: argparse.Namespace, own_path: Any) -> str:
    """The hand's orientation choice: ``--orientation``, or "path" for a path file that gives orientations."""
    from mobman.pose_paths import PosePath

    posed = isinstance(own_path, PosePath)
    choice = args.orientation or ("path" if posed else "free")
    if choice != "free" and args.mode != "full":
        raise InputError("--orientation applies to --mode full")
    if posed and choice != "path":
        raise InputError(f"{args.path_file} gives the hand's orientations: leave --orientation out (or give 'path')")
    if choice == "path" and not posed:
        raise InputError("--orientation path takes the orientations of a --path-file that gives them")
    return str(choice)


def _load_obstacles(args: argparse.Namespace) -> Any:
    """The world of ``--obstacles`` (None without it), read before any work."""
    if args.obstacles is None:
        return None
    from mobman.description.obstacles import load_world

    if args.mode != "full":
        raise InputError("--obstacles applies to --mode full")
    return load_world(Path(args.obstacles))


def _avoidance(args: argparse.Namespace, world: Any, interface: dict[str, Any]) -> dict[str, Any]:
    """``avoidance`` and ``clearance`` of :func:`mobman.studies.scenarios.run_named` from the avoidance flags.

    The flags are ``--no-avoidance`` and ``--clearance-margin``, checked before any work (an empty dict without
    ``--obstacles``).
    """
    if world is None:
        if args.no_avoidance or args.clearance_margin is not None:
            raise InputError("--no-avoidance and --clearance-margin apply with --obstacles")
        return {}
    if args.no_avoidance:
        if args.clearance_margin is not None:
            raise InputError("--clearance-margin applies to the avoiding law; drop it or --no-avoidance")
        return {"avoidance": False}
    from mobman.control.clearance import ClearanceOptions
    from mobman.sim.spec import check_avoidance

    check_avoidance(args.limits == "urdf", args.limit_handling)
    default = ClearanceOptions()
    margin = default.margin_m if args.clearance_margin is None else args.clearance_margin
    reach = max(0.0, margin - default.margin_m)  # the influence distances keep their reach beyond the margin
    options = ClearanceOptions(
        margin_m=margin, influence_m=default.influence_m + reach, arm_influence_m=default.arm_influence_m + reach
    )
    return {"avoidance": True, "clearance": options}


def _report_run(args: argparse.Namespace, res: Any, out: Path, name: str) -> bool:
    """Save the run's log, figures and animation, and print where they are and how the run went.

    True when a full-mode run did not deliver its task (its verdict: the end effector beyond ``--tracking-tolerance``,
    a URDF limit broken or a row softened). Interrupted after the log is saved, it says that the log is whole.
    """
    saved = res.save(out, name)
    try:
        return _report_saved(args, res, out, name, saved)
    except KeyboardInterrupt:  # after the run: its log is whole, what came after it is not
        end = float(res.t[-1]) if len(res) else 0.0
        raise RunInterrupted(f"interrupted while writing the run's outputs; its log is whole in {saved.npz}, the "
                             "figures and animation not written yet are missing", time_s=end) from None  # fmt: skip


def _report_saved(args: argparse.Namespace, res: Any, out: Path, name: str, saved: Any) -> bool:
    """:func:`_report_run` after the log is saved: the figures, the animation and the lines."""
    from mobman.studies.interaction import errors_after
    from mobman.viz.animation import export_run_html
    from mobman.viz.figures import plot_run_paths, plot_run_tracking

    if args.mode == "full":
        print(f"  backend: {_backend_line(res.info.backends.plant, res.info.backends.law)}")
    print(f"  log: {saved.npz}, {saved.json}")
    figures = [plot_run_paths(res, out / f"{name}_paths.png"), plot_run_tracking(res, out / f"{name}_tracking.png")]
    if args.mode == "full":
        from mobman.viz.run_limits import plot_run_estimate, plot_run_limits, plot_run_orientation

        figures.append(plot_run_limits(res, out / f"{name}_limits.png"))
        if res.info.orientation is not None:
            figures.append(plot_run_orientation(res, out / f"{name}_orientation.png"))
        if "slip" in res.log or ("ee_est" in res.log and res.info.sensing.describe() != "exact"):
            figures.append(plot_run_estimate(res, out / f"{name}_estimate.png"))
    for path in figures:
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
    if args.mode != "full":
        return False
    _print_estimate(res, settle)
    from mobman.sim.verdict import DELIVERED, limits_enforced

    # the velocity interface always keeps the URDF's rates and positions (its drives have the URDF's efforts)
    _print_limit_check(res, enforced=limits_enforced(res))
    from mobman.sim.metrics import path_shortfall

    shortfall = path_shortfall(res, settle)
    if shortfall is not None:
        print(f"after {settle:g} s {shortfall.line()}")
    profile = res.info.actuation.base_profile if res.info is not None and res.info.actuation else None
    if profile is not None and "base_limited" in res.log:
        changed = int(res["base_limited"].sum())
        stopped = res.log.get("base_stopped")
        stops = "" if stopped is None or not stopped.any() else (
            f"; it stopped the base, its commands older than {profile.cmd_vel_timeout_s:g} s, in "
            f"{int(stopped.sum())} samples"
        )  # fmt: skip
        print(f"base controller ({profile.source}): its limiter changed {changed} of {len(res)} logged commands"
              f"{stops}")  # fmt: skip
    verdict = res.info.outcome.verdict  # in the run's record
    if verdict is not None:
        print(f"verdict: {verdict}")
    return verdict is not None and not verdict.startswith(DELIVERED)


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


def _print_limit_check(res: Any, *, enforced: bool) -> bool:
    """Print the run against the robot's URDF limits, whether or not they were enforced; True when one was broken.

    A user learns when a run asks more than the robot's motors have.
    """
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
    return c.total > 0


_RUN_PLANT_HELP = (
    "full mode: exact = mobman's coupled dynamics (wheels never slip); mujoco = an independent MuJoCo model of "
    "the robot with wheel contacts (pip install 'mobman[mujoco]')"
)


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
    from mobman.sim.choices import LIMIT_HANDLINGS
    from mobman.studies.hand_orientation import ORIENTATIONS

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
        default=None,
        help="full mode: urdf = the URDF's effort, velocity and position limits hold (actuators saturate, the "
        "law respects them; the default); none = no limits, for studies of the unconstrained law (the default with "
        "a --compensation other than full, which the limited law does not take)",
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
    run.add_argument(
        "--overwrite", action="store_true",
        help="replace a run of the same name in --out (without it, such a run is refused before any work)",
    )  # fmt: skip
    run.add_argument(
        "--bag", metavar="FILE.mcap", default=None,
        help="also write the run as a ROS 2 bag (rosbag2 in MCAP: /joint_states, /odom, /tf, /cmd_vel, the arm's "
        "command, the end effector's path and target), for Foxglove or ros2 bag play; a new file",
    )  # fmt: skip
    run.add_argument(
        "--tracking-tolerance", type=float, metavar="M", default=None,
        help="the end effector's distance from its path after the transient beyond which the run says it lost the "
        "path [m] (default: 0.05)",
    )  # fmt: skip
    run.add_argument(
        "--path-file", metavar="FILE", default=None,
        help="your own path instead of --path: waypoints as CSV (header t,x,y[,z] or x,y[,z]) or JSON (waypoints, "
        "times_s or speed_m_s, frame), offsets from the end effector's start unless the JSON's frame is 'world' "
        "[m, s]; without times at --speed",
    )  # fmt: skip
    run.add_argument(
        "--orientation", choices=ORIENTATIONS, default=None,
        help="full mode: the hand's orientation: free (the default; the end effector is a point), level (a tool axis "
        "held pointing up, as a cup carried level; the rotation about it free), fixed (the start orientation made "
        "level, held), path (the orientations of a --path-file; the default with one)",
    )  # fmt: skip
    run.add_argument(
        "--tool-axis", type=float, nargs=3, metavar=("X", "Y", "Z"), default=None,
        help="with --orientation level or fixed: the tool axis in the end-effector frame (default: the frame's axis "
        "closest to up at the start)",
    )  # fmt: skip
    run.add_argument(
        "--planner", action="store_true",
        help="the platform's receding-horizon planner (8 s ahead at 20 Hz, IPOPT; needs mobman[planner]): Pr follows "
        "its plan instead of the detour, the limited law's rows kept (docs/planner.md)",
    )  # fmt: skip
    run.add_argument("--radius", type=float, metavar="R", default=None,
                     help="the circle's radius [m] (default 1; --path circle)")  # fmt: skip
    run.add_argument("--center", type=float, nargs=2, metavar=("X", "Y"), default=None,
                     help="the circle's centre in the world frame [m]; it passes through the end effector's start "
                     "(--path circle)")  # fmt: skip
    run.add_argument(
        "--strict", action="store_true",
        help="exit with code 3 when the end effector lost its path (--tracking-tolerance) or a URDF limit was broken",
    )  # fmt: skip
    run.set_defaults(func=_run)
