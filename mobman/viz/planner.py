"""The planner's figure: the planned and the driven platform paths, with the footprint and the obstacles."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.patches import Circle

from mobman.core.distances.parts import robot_footprint
from mobman.errors import MobmanError
from mobman.planning.planner import PlannerRecord
from mobman.sim.results import SimulationResult
from mobman.viz.figures import _draw_obstacles, _save, _subplots

#: How many plans the figure draws, spread over the run.
INSTANTS = 6


def plot_plans(result: SimulationResult, record: PlannerRecord, path: Path, instants: int = INSTANTS) -> Path:
    """Top view of a planned run beside the planner's solve times over the run.

    The top view holds the wheel axle's driven path, the plans made at ``instants`` times (P0's planned path over the
    horizon, dashed, from the footprint where the plan was asked for), the end effector's path and the obstacles.
    """
    if result.robot is None:
        raise MobmanError("plot_plans needs a run with its robot")
    made = [(t, plan) for t, plan in zip(record.requested_s, record.plans) if plan is not None]
    if not made:
        raise MobmanError("plot_plans needs a run whose planner made a plan")
    fig, (top, side) = _subplots(1, 2, figsize=(15.0, 5.6), gridspec_kw={"width_ratios": [1.15, 1.0], "wspace": 0.55})
    _draw_obstacles(top, result)
    top.plot(result["ee_des"][:, 0], result["ee_des"][:, 1], "k--", lw=1.0, label="desired end-effector path")
    top.plot(result["p0"][:, 0], result["p0"][:, 1], color="tab:green", lw=2.0, label="wheel axle, driven")
    radius = robot_footprint(result.robot).radius_m
    chosen = np.unique(np.linspace(0, len(made) - 1, instants).astype(int))
    colours = [f"C{k % 10}" for k in range(len(chosen))]
    for colour, k in zip(colours, chosen):
        t0, plan = made[k]
        xy = plan.platform_positions()
        top.plot(xy[:, 0], xy[:, 1], ls="--", marker=".", ms=3, color=colour, lw=1.4, zorder=3,
                 label=f"plan at t = {t0:.1f} s")  # fmt: skip
        i = min(int(np.searchsorted(result.t, t0)), len(result.t) - 1)
        top.add_patch(Circle(tuple(result["p0"][i]), radius, fill=False, color=colour, lw=0.9))
    top.set_aspect("equal")
    top.set_xlabel("x [m]")
    top.set_ylabel("y [m]")
    top.grid(True, alpha=0.3)
    top.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0)
    top.set_title("planned (dashed, over the horizon) and driven platform paths")
    ms = record.solve_ms()
    side.plot(record.requested_s, ms, ".", ms=3, color="tab:blue", label="solve (wall time)")
    late = np.asarray(record.late, dtype=bool)
    if late.any():
        side.plot(np.asarray(record.requested_s)[late], ms[late], "x", color="tab:red", label="late")
    if np.isfinite(record.period_s):
        side.axhline(1e3 * record.period_s, color="tab:red", lw=1.0, ls=":", label="planner period")
    side.set_xlabel("t [s] (when the plan was asked for)")
    side.set_ylabel("solve time [ms]")
    side.grid(True, alpha=0.3)
    side.legend(fontsize=8)
    side.set_title(f"{len(ms)} plans: median {np.median(ms):.1f} ms, p99 {np.percentile(ms, 99):.1f} ms")
    return _save(fig, path)
