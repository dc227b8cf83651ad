"""Obstacles on the platform's way: the limited law without and with its clearances, on TIAGo.

The scenario ``"cylinder"``: TIAGo under its URDF limits (``limits="urdf"``) follows the 1 m circle at 0.3 m/s; a
cylinder (``examples/world_cylinder.json``: radius 0.10 m, height 0.40 m, at (-0.40, 0.59) m) stands on the
platform's nominal path, which reaches it near t = 7.5 s. Harder worlds (:data:`SCENARIOS`, each in
``examples/world_<name>.json``), with TIAGo's base-controller profile (v in [-0.2, 1.0] m/s, 1 m/s^2) held by the law:

* ``"gate"``: two posts 1.2 m high on the line along +Y, 0.74 m apart where the platform (0.51 m across, 0.05 m
  margin each side) passes at y = 1.8 m;
* ``"corridor"``: two walls 1 m high along the line from y = 0.9 to 3.0 m, 0.74 m apart;
* ``"curve_box"``: a 0.2 m box inside the circle where the platform's nominal path cuts it;
* ``"pocket"``: a U of walls 0.3 m high open towards the robot (0.74 m inside, 0.05 m walls), the hand's path
  running up inside it 0.05 m from its west arm and on over its back at y = 2.5 m: the platform's nominal way meets
  the end of the west arm; pushed away from it, the platform goes into the U, whose back stops it while the hand goes
  on; round the west arm the hand stays within reach;
* ``"dead_end"``: a U like it with the hand's path up its middle: the back stops the platform, and no platform motion
  can follow the hand round it (the platform would be 0.8 m beside the hand's path, beyond TIAGo's arm);
* ``"side_pocket"``: a U like it with its east arm under the hand's path: the platform's nominal way runs into the
  U, and round its east arm the hand stays within reach.

Three runs of the same law in each:

* ``no avoidance``: the world is recorded and measured only (``avoidance=False``);
* ``avoidance``: the clearance rows and the detour of Pr's target (:mod:`mobman.control.clearance`);
* ``planner``: the clearance rows, and Pr on the receding-horizon plan of :mod:`mobman.planning` instead of the
  detour (default :class:`mobman.planning.PlannerOptions`: 8 s ahead, 20 Hz, in its own thread).

Each row holds the minimum clearances (platform footprint, arm, self) measured on every logged sample with the
influence :data:`MEASURED_INFLUENCE_M`, the end-effector RMS error after :data:`SETTLE_S`, how far Pr left the
path it has without avoidance (the largest |Pr(t) - Pr_nominal(t)|), the samples beyond a URDF limit, and the
law's median time per control period, measured by calling it again at :data:`LATENCY_SAMPLES` states of the run
(this machine's; ``benchmarks/run.py`` is the controlled measurement). The planner's row also holds its solves'
median and 99th-percentile wall time during the run, the plans late or failed, and the run's speed in x real time.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from mobman.description.base_profile import tiago_base_profile
from mobman.description.limits import urdf_limits
from mobman.description.obstacles import World, load_world
from mobman.errors import InputError, MobmanError
from mobman.planning.ocp import PlannerOptions
from mobman.planning.planner import PlannerRecord
from mobman.sim.actuation import ActuationOptions
from mobman.sim.metrics import check_limits, clearance_check, markdown_table
from mobman.sim.results import SimulationResult
from mobman.sim.simulation import Simulation
from mobman.sim.verdict import run_verdict
from mobman.studies.scenarios import build_named, named_path, whole_body_setup

#: The transient left out of the end-effector error [s].
SETTLE_S = 2.0
#: The influence distance of the clearance measurement [m]: beyond the detour's reach on TIAGo, so the minima are
#: the real ones (a minimum equal to it means no pair came closer).
MEASURED_INFLUENCE_M = 1.0
#: States at which the law is timed again after each run.
LATENCY_SAMPLES = 300
#: The scenario's world, as ``examples/world_cylinder.json`` holds it.
CYLINDER_WORLD = '{"obstacles": [{"type": "cylinder", "center": [-0.40, 0.59], "radius": 0.10, "height": 0.40}]}'
CASES: tuple[str, ...] = ("no avoidance", "avoidance", "planner")


@dataclass(frozen=True)
class AvoidanceScenario:
    """A world and the run through it (module docstring).

    Attributes:
        world_json: the obstacles, as ``examples/world_<name>.json`` holds them.
        path: the named path (:func:`mobman.studies.scenarios.named_path`) at ``speed_m_s`` [m/s].
        duration_s: the runs' default duration [s].
        base_profile: whether the law keeps TIAGo's base-controller profile (its rows in the QP).
    """

    world_json: str
    path: str = "circle"
    speed_m_s: float = 0.3
    duration_s: float = 10.0
    base_profile: bool = False


#: The scenarios by name (module docstring).
SCENARIOS: dict[str, AvoidanceScenario] = {
    "cylinder": AvoidanceScenario(CYLINDER_WORLD),
    "gate": AvoidanceScenario(
        '{"obstacles": [{"type": "cylinder", "center": [0.10, 1.80], "radius": 0.08, "height": 1.2}, '
        '{"type": "cylinder", "center": [1.00, 1.80], "radius": 0.08, "height": 1.2}]}',
        "line", duration_s=12.0, base_profile=True,
    ),
    "corridor": AvoidanceScenario(
        '{"obstacles": [{"type": "box", "center": [0.13, 1.95], "size": [0.10, 2.10], "height": 1.0}, '
        '{"type": "box", "center": [0.97, 1.95], "size": [0.10, 2.10], "height": 1.0}]}',
        "line", duration_s=12.0, base_profile=True,
    ),
    "curve_box": AvoidanceScenario(
        '{"obstacles": [{"type": "box", "center": [-0.15, 0.62], "size": [0.20, 0.20], "height": 0.5}]}',
        "circle", duration_s=12.0, base_profile=True,
    ),
    "pocket": AvoidanceScenario(
        '{"obstacles": [{"type": "box", "center": [0.551, 1.85], "size": [0.05, 1.30], "height": 0.3}, '
        '{"type": "box", "center": [1.341, 1.85], "size": [0.05, 1.30], "height": 0.3}, '
        '{"type": "box", "center": [0.946, 2.475], "size": [0.84, 0.05], "height": 0.3}]}',
        "line", duration_s=14.0, base_profile=True,
    ),
    "dead_end": AvoidanceScenario(
        '{"obstacles": [{"type": "box", "center": [0.13, 1.85], "size": [0.10, 1.30], "height": 0.3}, '
        '{"type": "box", "center": [0.97, 1.85], "size": [0.10, 1.30], "height": 0.3}, '
        '{"type": "box", "center": [0.55, 2.45], "size": [0.94, 0.10], "height": 0.3}]}',
        "line", duration_s=14.0, base_profile=True,
    ),
    "side_pocket": AvoidanceScenario(
        '{"obstacles": [{"type": "box", "center": [-0.165, 1.85], "size": [0.05, 1.30], "height": 0.3}, '
        '{"type": "box", "center": [0.625, 1.85], "size": [0.05, 1.30], "height": 0.3}, '
        '{"type": "box", "center": [0.23, 2.475], "size": [0.84, 0.05], "height": 0.3}]}',
        "line", duration_s=14.0, base_profile=True,
    ),
}  # fmt: skip


def scenario(name: str) -> AvoidanceScenario:
    """The scenario ``name`` of :data:`SCENARIOS`, or :class:`InputError` naming the choices."""
    if name not in SCENARIOS:
        raise InputError(f"unknown avoidance scenario {name!r}; choose one of {list(SCENARIOS)}")
    return SCENARIOS[name]


@dataclass(frozen=True)
class AvoidanceRow:
    """One run of the scenario (lengths [m], times [s], latency [us])."""

    case: str
    platform_clearance_m: float
    platform_clearance_t_s: float | None
    arm_clearance_m: float
    self_clearance_m: float
    ee_rms_m: float
    pr_deviation_m: float
    limit_violations: int
    law_median_us: float
    completed: bool
    p0_speed_min_m_s: float = float("nan")
    p0_speed_max_m_s: float = float("nan")
    delivered: bool = False
    plan_median_ms: float = float("nan")
    plan_p99_ms: float = float("nan")
    plans: int = 0
    plans_late: int = 0
    plans_failed: int = 0
    real_time_factor: float = float("nan")

    def as_dict(self) -> dict[str, Any]:
        """The row's fields by name, as a dict (units as the attributes)."""
        return asdict(self)


def build_case(
    case: str,
    *,
    world: World | None = None,
    duration_s: float | None = None,
    progress: bool = False,
    scenario_name: str = "cylinder",
) -> Simulation:
    """The run of scenario ``scenario_name`` (:data:`SCENARIOS`) for ``case`` (one of :data:`CASES`), built.

    ``world``: instead of the scenario's; ``duration_s``: instead of its default [s].
    """
    chosen = scenario(scenario_name)
    if case not in CASES:
        raise InputError(f"unknown avoidance case {case!r}; choose one of {list(CASES)}")
    actuation = ActuationOptions(base_profile=tiago_base_profile()) if chosen.base_profile else None
    return build_named(
        "tiago", chosen.path, "full", speed_m_s=chosen.speed_m_s, limits="urdf", progress=progress,
        duration_s=chosen.duration_s if duration_s is None else duration_s,
        world=world or load_world(chosen.world_json), avoidance=case != "no avoidance", actuation=actuation,
        planner=PlannerOptions() if case == "planner" else None,
    )  # fmt: skip


def law_median_us(
    sim: Simulation, result: SimulationResult, n: int = LATENCY_SAMPLES, *, scenario_name: str = "cylinder"
) -> float:
    """The median wall time [us] of ``sim``'s law at ``n`` states of ``result`` spread over the run.

    Each state gets one untimed call first; the path is scenario ``scenario_name``'s.
    """
    chosen = scenario(scenario_name)
    path = named_path(chosen.path, whole_body_setup("tiago").start_point(), speed_m_s=chosen.speed_m_s)
    law = sim.controller
    times = []
    for i in np.linspace(0, len(result.t) - 1, min(n, len(result.t))).astype(int):
        args = (result["q"][i], result["nu"][i], path.sample(float(result.t[i])), result["coords"][i])
        law.compute(*args)
        start = time.perf_counter()
        law.compute(*args)
        times.append(time.perf_counter() - start)
    return 1e6 * float(np.median(times))


def avoidance_row(
    case: str,
    sim: Simulation,
    result: SimulationResult,
    nominal: SimulationResult,
    *,
    scenario_name: str = "cylinder",
    wall_s: float = float("nan"),
) -> AvoidanceRow:
    """The row of one run; ``nominal`` is the run without avoidance (Pr's path without the obstacle's effect).

    Also P0's forward speed range [m/s] (the base profile's v), whether the run delivered its task (its verdict), and
    with a planner its solves (from ``sim.planner``'s record) and the run's simulated time over ``wall_s`` [s].
    """
    world = result.world
    if world is None:
        raise MobmanError(f"the {case!r} run recorded no world")
    check = clearance_check(result, world, every=1, influence_m=MEASURED_INFLUENCE_M)
    late = result.t >= SETTLE_S
    ee = np.linalg.norm(result["ee"][late] - result["ee_des"][late], axis=1)
    n = min(len(result.t), len(nominal.t))
    return AvoidanceRow(
        case=case,
        platform_clearance_m=check.platform_m,
        platform_clearance_t_s=check.platform_t_s,
        arm_clearance_m=check.arm_m,
        self_clearance_m=check.self_m,
        ee_rms_m=float(np.sqrt(np.mean(ee**2))),
        pr_deviation_m=float(np.linalg.norm(result["pr"][:n] - nominal["pr"][:n], axis=1).max()),
        limit_violations=check_limits(result, urdf_limits(sim.robot)).total,
        law_median_us=law_median_us(sim, result, scenario_name=scenario_name),
        completed=result.completed,
        p0_speed_min_m_s=float(np.min(result["v_p0"])),
        p0_speed_max_m_s=float(np.max(result["v_p0"])),
        delivered=run_verdict(result).delivered,
        **_planner_fields(sim, float(result.t[-1]) if len(result.t) else 0.0, wall_s),
    )


def _planner_fields(sim: Simulation, simulated_s: float, wall_s: float) -> dict[str, Any]:
    """The planner's columns of a row (none without a planner)."""
    if sim.planner is None:
        return {}
    record = sim.planner.record
    ms = record.solve_ms()
    return {
        "plan_median_ms": float(np.median(ms)) if len(ms) else float("nan"),
        "plan_p99_ms": float(np.percentile(ms, 99)) if len(ms) else float("nan"),
        "plans": len(ms), "plans_late": int(sum(record.late)), "plans_failed": record.failures,
        "real_time_factor": simulated_s / wall_s if wall_s > 0 else float("nan"),
    }  # fmt: skip


def avoidance_study(
    *,
    duration_s: float | None = None,
    progress: bool = False,
    scenario_name: str = "cylinder",
    records: dict[str, PlannerRecord] | None = None,
    cases: Sequence[str] = CASES,
) -> tuple[list[AvoidanceRow], dict[str, SimulationResult]]:
    """The ``cases`` of scenario ``scenario_name`` (default :data:`CASES`; "no avoidance" first): rows, results.

    ``duration_s``: instead of the scenario's default [s]; ``records``: filled with the planner's record by case.
    """
    if not cases or cases[0] != "no avoidance":
        raise InputError(f"the cases start with 'no avoidance' (the nominal run), got {list(cases)}")
    chosen = scenario(scenario_name)
    results, sims, walls = {}, {}, {}
    for i, case in enumerate(cases):
        if progress:
            print(f"[{i + 1}/{len(cases)}] TIAGo {chosen.path} in the {scenario_name} world: {case}", flush=True)
        sims[case] = build_case(case, duration_s=duration_s, scenario_name=scenario_name)
        start = time.perf_counter()
        results[case] = sims[case].run()
        walls[case] = time.perf_counter() - start
        if records is not None and sims[case].planner is not None:
            records[case] = sims[case].planner.record
    nominal = results["no avoidance"]
    rows = [avoidance_row(c, sims[c], results[c], nominal, scenario_name=scenario_name, wall_s=walls[c])
            for c in cases]  # fmt: skip
    return rows, results


def avoidance_table(rows: Sequence[AvoidanceRow]) -> str:
    """A Markdown table of the rows (clearances and errors in mm)."""
    header = ("case", "platform clearance [mm]", "arm clearance [mm]", "self clearance [mm]", "EE RMS after 2 s [mm]",
              "Pr deviation [mm]", "limit violations", "P0 speed [m/s]", "task", "law median [us]")  # fmt: skip
    lines = []
    for r in rows:
        when = "" if r.platform_clearance_t_s is None else f" (t = {r.platform_clearance_t_s:.2f} s)"
        cells = (
            f"{1e3 * r.platform_clearance_m:.1f}{when}",
            f"{1e3 * r.arm_clearance_m:.1f}",
            f"{1e3 * r.self_clearance_m:.1f}",
            f"{1e3 * r.ee_rms_m:.3g}",
            f"{1e3 * r.pr_deviation_m:.0f}",
            str(r.limit_violations),
            f"{r.p0_speed_min_m_s:.2f} to {r.p0_speed_max_m_s:.2f}",
            "delivered" if r.delivered else "NOT delivered",
            f"{r.law_median_us:.0f}",
        )
        lines.append((r.case, *cells))
    table = markdown_table(header, lines)
    planned = [r for r in rows if r.plans]
    if not planned:
        return table
    plan_header = ("case", "plans", "solve median [ms]", "solve p99 [ms]", "late", "failed", "x real time")
    plan_lines = [(r.case, str(r.plans), f"{r.plan_median_ms:.1f}", f"{r.plan_p99_ms:.1f}", str(r.plans_late),
                   str(r.plans_failed), f"{r.real_time_factor:.2f}") for r in planned]  # fmt: skip
    return table + "\n\n" + markdown_table(plan_header, plan_lines)
