"""The study commands: ``mobman interaction``, ``faults``, ``stress``, ``sim-to-real``, ``interfaces``, ``avoidance``.

Each runs its study and writes its table (Markdown and JSON) and figures.
"""

from __future__ import annotations

import argparse
import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from mobman.cli.common import _add_robot_and_path, _check_positive, _ensure_dir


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
    robot = next(iter(shown.values())).rebuilt_robot().name if shown else args.robot
    title = f"{robot}, stress scenario '{scenario}', URDF limits"
    print(f"  figure: {plot_coordination(shown, out / f'coordination_{args.robot}.png', title=title)}")
    return 0


def _sim_to_real(args: argparse.Namespace) -> int:
    from mobman.sim.mujoco.options import mujoco_module
    from mobman.studies.sim_to_real import sim_to_real_study, sim_to_real_table
    from mobman.viz.sim_to_real import plot_sim_to_real

    _check_positive(args, "duration")
    mujoco_module()  # a missing package is said before the first run
    out = _ensure_dir(args.out)
    rows, results = sim_to_real_study(duration_s=args.duration, progress=not args.quiet)
    _write_study(out, "sim_to_real", sim_to_real_table(rows), rows)
    print(f"  figure: {plot_sim_to_real(results, out / 'sim_to_real.png')}")
    return 0


def _interfaces(args: argparse.Namespace) -> int:
    from mobman.sim.mujoco.options import mujoco_module
    from mobman.studies.interfaces import interface_study, interface_table, latency_study, latency_table

    _check_positive(args, "duration")
    mujoco_module()  # a missing package is said before the first run
    out = _ensure_dir(args.out)
    if args.latency:
        delays = latency_study(duration_s=args.duration, progress=not args.quiet)
        _write_study(out, "latency", latency_table(delays), delays)
        return 0
    rows = interface_study(duration_s=args.duration, progress=not args.quiet)
    _write_study(out, "interfaces", interface_table(rows), rows)
    return 0


def _avoidance_study(args: argparse.Namespace) -> int:
    from mobman.studies.avoidance import avoidance_study, avoidance_table, scenario
    from mobman.viz.animation import export_run_html
    from mobman.viz.avoidance import plot_avoidance
    from mobman.viz.planner import plot_plans

    if args.duration is not None:
        _check_positive(args, "duration")
    chosen = scenario(args.scenario)
    out = _ensure_dir(args.out)
    records: dict[str, Any] = {}
    rows, results = avoidance_study(
        duration_s=args.duration, progress=not args.quiet, scenario_name=args.scenario, records=records
    )
    name = "avoidance" if args.scenario == "cylinder" else f"avoidance_{args.scenario}"
    _write_study(out, name, avoidance_table(rows), rows)
    for case, res in results.items():
        stem = f"tiago_{chosen.path}_{args.scenario}_" + case.replace(" ", "_")
        res.save(out, stem)
        if args.html:
            print(f"  animation: {export_run_html(res, out / f'{stem}.html')}")
    print(f"  figure: {plot_avoidance(results, out / f'{name}.png')}")
    for case, record in records.items():
        print(f"  figure: {plot_plans(results[case], record, out / f'{name}_plans.png')}")
    return 0


def _add_studies(sub: Any) -> None:
    from mobman.control.whole_body import COORDINATIONS
    from mobman.studies.avoidance import SCENARIOS as AVOIDANCE_SCENARIOS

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
    ifaces = sub.add_parser(
        "interfaces",
        help="TIAGo on MuJoCo under its URDF limits and its base controller's profile, through torques (1 kHz) and "
        "through velocities (100 Hz, 20 ms of delay; model-based drives, and TIAGo's drives with odometry and "
        "localization fixes), on the circle, the online path, the figure-eight and the wiggle: table",
    )
    ifaces.add_argument("--out", required=True, help="output directory")
    ifaces.add_argument("--duration", type=float, default=8.0, help="simulated time per run [s]")
    ifaces.add_argument("--quiet", action="store_true", help="no progress lines")
    ifaces.add_argument(
        "--latency", action="store_true",
        help="instead: the velocity interface on TIAGo's drives with 0, 10, 20 and 30 ms on the command path",
    )  # fmt: skip
    ifaces.set_defaults(func=_interfaces)
    avoid = sub.add_parser(
        "avoidance",
        help="TIAGo under its URDF limits on the circle with a cylinder on the platform's path (or a harder world, "
        "--scenario), without obstacle avoidance, with its detour and with the planner: table, figures, logs and "
        "animations",
    )
    avoid.add_argument("--out", required=True, help="output directory")
    avoid.add_argument(
        "--scenario",
        choices=tuple(AVOIDANCE_SCENARIOS),
        default="cylinder",
        help="the world (docs/obstacles.md): cylinder (default), gate, corridor, curve_box, pocket, dead_end, "
        "side_pocket",
    )
    avoid.add_argument(
        "--duration", type=float, default=None, help="simulated time per run [s] (default: the scenario's, 10 to 14)"
    )
    avoid.add_argument("--no-html", dest="html", action="store_false", help="skip the HTML animations")
    avoid.add_argument("--quiet", action="store_true", help="no progress lines")
    avoid.set_defaults(func=_avoidance_study)
