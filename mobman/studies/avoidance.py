"""Obstacles on the platform's way: the limited law without and with its clearances, on TIAGo.

The scenario: TIAGo under its URDF limits (``limits="urdf"``) follows the 1 m circle at 0.3 m/s; a cylinder
(``examples/world_cylinder.json``: radius 0.10 m, height 0.40 m, at (-0.40, 0.59) m) stands on the platform's
nominal path, which reaches it near t = 7.5 s. Two runs of the same law:

* ``no avoidance``: the world is recorded and measured only (``avoidance=False``);
* ``avoidance``: the clearance rows and the detour of Pr's target (:mod:`mobman.control.clearance`).

Each row holds the minimum clearances (platform footprint, arm, self) measured on every logged sample with the
influence :data:`MEASURED_INFLUENCE_M`, the end-effector RMS error after :data:`SETTLE_S`, how far Pr left the
path it has without avoidance (the largest |Pr(t) - Pr_nominal(t)|), the samples beyond a URDF limit, and the
law's median time per control period, measured by calling it again at :data:`LATENCY_SAMPLES` states of the run
(this machine's; ``benchmarks/run.py`` is the controlled measurement).
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from mobman.description.limits import urdf_limits
from mobman.description.obstacles import World, load_world
from mobman.errors import MobmanError
from mobman.sim.metrics import check_limits, clearance_check, markdown_table
from mobman.sim.results import SimulationResult
from mobman.sim.simulation import Simulation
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
CASES: tuple[str, ...] = ("no avoidance", "avoidance")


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

    def as_dict(self) -> dict[str, Any]:
        """The row's fields by name, as a dict (units as the attributes)."""
        return asdict(self)


def build_case(
    case: str, *, world: World | None = None, duration_s: float = 10.0, progress: bool = False
) -> Simulation:
    """The scenario's run for ``case`` (one of :data:`CASES`), built."""
    avoidance = {"no avoidance": False, "avoidance": True}[case]
    return build_named(
        "tiago", "circle", "full", speed_m_s=0.3, limits="urdf", duration_s=duration_s, progress=progress,
        world=world or load_world(CYLINDER_WORLD), avoidance=avoidance,
    )  # fmt: skip


def law_median_us(sim: Simulation, result: SimulationResult, n: int = LATENCY_SAMPLES) -> float:
    """The median wall time [us] of ``sim``'s law at ``n`` states of ``result`` spread over the run.

    Each state gets one untimed call first.
    """
    path = named_path("circle", whole_body_setup("tiago").start_point(), speed_m_s=0.3)
    law = sim.controller
    times = []
    for i in np.linspace(0, len(result.t) - 1, min(n, len(result.t))).astype(int):
        args = (result["q"][i], result["nu"][i], path.sample(float(result.t[i])), result["coords"][i])
        law.compute(*args)
        start = time.perf_counter()
        law.compute(*args)
        times.append(time.perf_counter() - start)
    return 1e6 * float(np.median(times))


def avoidance_row(case: str, sim: Simulation, result: SimulationResult, nominal: SimulationResult) -> AvoidanceRow:
    """The row of one run; ``nominal`` is the run without avoidance (Pr's path without the obstacle's effect)."""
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
        law_median_us=law_median_us(sim, result),
        completed=result.completed,
    )


def avoidance_study(
    *, duration_s: float = 10.0, progress: bool = False
) -> tuple[list[AvoidanceRow], dict[str, SimulationResult]]:
    """Both cases, in :data:`CASES` order; the rows and the results by case."""
    results, sims = {}, {}
    for i, case in enumerate(CASES):
        if progress:
            print(f"[{i + 1}/{len(CASES)}] TIAGo circle with a cylinder: {case}", flush=True)
        sims[case] = build_case(case, duration_s=duration_s)
        results[case] = sims[case].run()
    nominal = results["no avoidance"]
    return [avoidance_row(c, sims[c], results[c], nominal) for c in CASES], results


def avoidance_table(rows: Sequence[AvoidanceRow]) -> str:
    """A Markdown table of the rows (clearances and errors in mm)."""
    header = ("case", "platform clearance [mm]", "arm clearance [mm]", "self clearance [mm]", "EE RMS after 2 s [mm]",
              "Pr deviation [mm]", "limit violations", "law median [us]")  # fmt: skip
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
            f"{r.law_median_us:.0f}",
        )
        lines.append((r.case, *cells))
    return markdown_table(header, lines)
