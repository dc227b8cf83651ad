"""mobman ros2 sim and mobman ros2 control: a simulated TIAGo and mobman's controller on ROS 2 topics.

Start the two in separate terminals (or on machines of one network and ROS domain):

    mobman ros2 sim --duration 20
    mobman ros2 control --path circle --speed 0.3 --duration 15

The topics, joint order, QoS, domain and timeouts are those of --config (default: TIAGo's,
urdf/tiago_ros2.yaml); docs/ros2.md says how a ROS 2 robot sees them.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
from pathlib import Path
from typing import Any

from mobman.cli.common import INTERRUPTED_EXIT, _check_positive, _ensure_dir
from mobman.errors import InputError
from mobman.sim.choices import PlantKind


def _config(args: argparse.Namespace) -> Any:
    from mobman.ros2.config import load_ros2_config, tiago_ros2_config

    config = tiago_ros2_config() if args.config is None else load_ros2_config(args.config)
    return config if args.domain is None else dataclasses.replace(config, domain_id=args.domain)


def _velocity_spec(args: argparse.Namespace, *, rate_hz: float, command_period: int, plant: PlantKind) -> Any:
    from mobman.studies.ros2 import tiago_velocity_spec

    return tiago_velocity_spec(getattr(args, "path", "circle"), speed_m_s=getattr(args, "speed", 0.3),
                               seed=getattr(args, "seed", 0), duration_s=args.duration, rate_hz=rate_hz,
                               command_period=command_period, plant=plant,
                               orientation=getattr(args, "orientation", "free"), **_planned(args))  # fmt: skip


def _planned(args: argparse.Namespace) -> dict[str, Any]:
    """``mobman ros2 control``'s ``--obstacles`` and ``--planner``, as :func:`tiago_velocity_spec` takes them."""
    out: dict[str, Any] = {}
    if getattr(args, "obstacles", None) is not None:
        from mobman.description.obstacles import load_world

        out["world"] = load_world(args.obstacles)
    if getattr(args, "planner", False):
        from mobman.planning import PlannerOptions

        out["planner"] = PlannerOptions()
    return out


def _sim(args: argparse.Namespace) -> int:
    from mobman.ros2.nodes import run_sim

    _check_positive(args, "duration", "rate")
    config = _config(args)
    period = round(1000.0 / args.rate)  # physics at 1 kHz, a state every period
    if period < 1 or abs(period * args.rate - 1000.0) > 1e-6 * args.rate:
        raise InputError(f"--rate {args.rate:g}: the simulated robot publishes its state every whole number of its "
                         "1 ms periods: give a rate that divides 1000 Hz (e.g. 100, 200, 500)")  # fmt: skip
    spec = _velocity_spec(args, rate_hz=1000.0, command_period=period, plant=args.plant)
    report = run_sim(spec, config, duration_s=args.duration, log=lambda text: print(f"mobman ros2 sim: {text}",
                                                                                     flush=True))  # fmt: skip
    print(f"mobman ros2 sim: {report.line()}", flush=True)
    if args.out is not None:
        out = _ensure_dir(args.out)
        summary = {
            "duration_s": report.duration_s, "commands": report.commands, "stops": report.stops,
            "ee_rms_m": report.ee_rms_m, "settle_s": report.settle_s, "latency_us": report.latency_us,
            "overruns": report.overruns, "interrupted": report.interrupted, "slowest_at_s": report.slowest_at_s,
        }  # fmt: skip
        (out / "ros2_sim.json").write_text(json.dumps(summary, indent=2) + "\n")
        print(f"  report: {out / 'ros2_sim.json'}")
    return INTERRUPTED_EXIT if report.interrupted else 0


def _control(args: argparse.Namespace) -> int:
    from mobman.ros2.nodes import run_controller

    _check_positive(args, "duration", "rate", "speed")
    config = _config(args)
    spec = _velocity_spec(args, rate_hz=args.rate, command_period=1, plant="mujoco")  # the law knows TIAGo's drives
    if args.bag is not None:
        from mobman.ros2.bag import check_bag_path

        check_bag_path(args.bag)
    from mobman.studies.hand_orientation import oriented_path
    from mobman.studies.scenarios import named_path

    def path_from(start_m: Any, start_rotation: Any) -> Any:  # the path from where the hand is, and as it is turned
        path = named_path(args.path, start_m, speed_m_s=args.speed, seed=args.seed)
        return oriented_path(path, args.orientation, spec.law.orientation, start_rotation)

    result = run_controller(spec, config, targets_from_topic=args.targets_from_topic, path_from=path_from,
                            log=lambda text: print(f"mobman ros2 control: {text}", flush=True))  # fmt: skip
    from mobman.studies.interaction import errors_after

    settle = min(2.0, 0.5 * args.duration)
    ee_rms, ee_max, _ = errors_after(result, settle)
    print(f"mobman ros2 control: {len(result)} commands; measured end-effector RMS error after {settle:g} s "
          f"{ee_rms:.3e} m (max {ee_max:.3e} m)", flush=True)  # fmt: skip
    if result.world is not None:  # the clearances as the controller measured them
        from mobman.sim.metrics import clearance_check

        print(f"mobman ros2 control: {clearance_check(result, result.world).line()}", flush=True)
    if args.out is not None:
        saved = result.save(_ensure_dir(args.out), "ros2_control")
        print(f"  log: {saved.npz}, {saved.json}")
    if args.bag is not None:
        from mobman.ros2.bag import write_bag

        bag = write_bag(result, args.bag)
        print(f"  bag: {bag.path} ({bag.message_count} messages on {len(bag.message_counts)} topics)")
    return 0


def _common(parser: argparse.ArgumentParser, duration: float) -> None:
    parser.add_argument(
        "--config",
        metavar="FILE",
        default=None,
        help="the robot's ROS 2 interface, YAML (default: TIAGo's, urdf/tiago_ros2.yaml)",
    )
    parser.add_argument(
        "--domain", type=int, default=None, help="the DDS domain, ROS_DOMAIN_ID (default: the config's)"
    )
    parser.add_argument("--duration", type=float, default=duration, help=f"how long [s] (default {duration:g})")
    parser.add_argument(
        "--rate", type=float, default=100.0, help="the law's rate, and the robot's state rate [Hz] (default 100)"
    )
    parser.add_argument("--out", type=Path, default=None, help="a folder for the run's report and log")


def _add_ros2(sub: Any) -> None:
    from mobman.studies.scenarios import PATH_NAMES

    ros2 = sub.add_parser("ros2", help="mobman's controller and a simulated TIAGo on ROS 2 topics (no ROS install)",
                          description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)  # fmt: skip
    nodes = ros2.add_subparsers(dest="node", required=True, metavar="{sim,control}")
    sim = nodes.add_parser("sim", help="a simulated TIAGo (MuJoCo, its drives and base controller) on the topics")
    _common(sim, 30.0)
    sim.add_argument("--plant", choices=("mujoco", "exact"), default="mujoco", help="the plant (default mujoco)")
    sim.set_defaults(func=_sim)
    control = nodes.add_parser("control", help="mobman's velocity law, commanding a robot over the topics")
    _common(control, 20.0)
    control.add_argument(
        "--path",
        default="circle",
        choices=PATH_NAMES,
        help="the end effector's path, from where the hand is (default circle)",
    )
    control.add_argument("--speed", type=float, default=0.3, help="its speed [m/s] (default 0.3)")
    control.add_argument("--seed", type=int, default=0, help="seed of the online path")
    control.add_argument(
        "--targets-from-topic",
        action="store_true",
        help="track the targets of the config's ee_target topic (geometry_msgs/PoseStamped)",
    )
    control.add_argument("--orientation", choices=("free", "level", "fixed"), default="free",
                         help="the hand's orientation: free (default), level (a tool axis held up) or fixed (the "
                         "level start orientation held); with --targets-from-topic, the poses' "
                         "orientations")  # fmt: skip
    control.add_argument("--obstacles", metavar="FILE", default=None,
                         help="a JSON world of obstacles the law keeps clear of (docs/obstacles.md)")  # fmt: skip
    control.add_argument(
        "--planner", action="store_true",
        help="the platform's receding-horizon planner (docs/planner.md; needs mobman[planner]); over the topics the "
        "hand's future is extrapolated at constant velocity",
    )  # fmt: skip
    control.add_argument("--bag", metavar="FILE.mcap", default=None, help="also write the controller's run as a bag")
    control.set_defaults(func=_control)
