"""The figure of the obstacle study (:mod:`mobman.studies.avoidance`): where the platform went, and its clearance."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import numpy as np
from matplotlib.patches import Circle

from mobman.core.distances.floor import footprint_clearance
from mobman.core.distances.parts import robot_footprint
from mobman.errors import MobmanError
from mobman.sim.results import SimulationResult
from mobman.viz.figures import _draw_obstacles, _save, _subplots

#: Line colours of the runs, by case.
_COLOURS = {"no avoidance": "0.45", "avoidance": "tab:blue", "planner": "tab:green"}


def platform_clearance_m(result: SimulationResult) -> np.ndarray:
    """The footprint's smallest signed distance to the run's obstacles at every logged sample [m] (closed form)."""
    world = result.world
    if result.robot is None or world is None:
        raise MobmanError("platform_clearance_m needs a run with its robot and a world")
    footprint = robot_footprint(result.robot)
    obstacles = world.obstacles
    poses = result["coords"][:, :3]
    return np.array([min(footprint_clearance(footprint, pose, o) for o in obstacles) for pose in poses])


def plot_avoidance(results: Mapping[str, SimulationResult], path: Path, margin_m: float = 0.05) -> Path:
    """Top view of the runs beside the footprint's clearance to the obstacle over time.

    The top view shows the end effector's path, each run's wheel-axle path and the footprint every second with
    avoidance; the clearance panel shows the margin ``margin_m`` [m].
    """
    fig, (top, side) = _subplots(1, 2, figsize=(13.0, 5.6), gridspec_kw={"width_ratios": [1.15, 1.0]})
    first = next(iter(results.values()))
    _draw_obstacles(top, first)
    top.plot(first["ee_des"][:, 0], first["ee_des"][:, 1], "k--", lw=1.0, label="desired end-effector path")
    for case, res in results.items():
        colour = _COLOURS.get(case, None)
        top.plot(res["p0"][:, 0], res["p0"][:, 1], color=colour, lw=2.0, label=f"wheel axle, {case}")
        if case == "avoidance" and res.robot is not None:
            radius = robot_footprint(res.robot).radius_m
            label = "footprint every 1 s, avoidance"
            for k in np.searchsorted(res.t, np.arange(0.0, res.t[-1] + 1e-9, 1.0)):
                k = min(int(k), len(res.t) - 1)
                top.add_patch(Circle(tuple(res["p0"][k]), radius, fill=False, color=colour, lw=0.7, alpha=0.6,
                                     label=label))  # fmt: skip
                label = "_nolegend_"
            top.plot(res["ee"][:, 0], res["ee"][:, 1], color="tab:red", lw=1.2, label="end effector, avoidance")
        t = res.t
        side.plot(t, platform_clearance_m(res), color=colour, lw=1.8, label=case)
    side.axhline(margin_m, color="tab:red", lw=1.0, ls=":", label=f"margin {margin_m:g} m")
    side.axhline(0.0, color="k", lw=0.8)
    side.set_xlabel("t [s]")
    side.set_ylabel("footprint clearance to the cylinder [m]")
    side.grid(True, alpha=0.3)
    side.legend(fontsize=8, loc="lower left")
    top.set_aspect("equal", adjustable="datalim")
    top.set_xlabel("X [m]")
    top.set_ylabel("Y [m]")
    top.set_title("TIAGo, circle at 0.3 m/s, URDF limits: a cylinder on the platform's path", fontsize=10)
    top.grid(True, alpha=0.3)
    top.legend(fontsize=8, loc="upper left", bbox_to_anchor=(0.0, -0.12), ncol=2, borderaxespad=0.0)
    return _save(fig, path)
