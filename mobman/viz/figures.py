"""Figures of the seed's cases (its Figs. 3-8), drawn with matplotlib from result logs.

Every function takes results (and an output directory) and returns the paths
it wrote; nothing here simulates. Figures are drawn on matplotlib's
object-oriented ``Figure`` (no pyplot state, no backend switch), so they work
headless and leave a notebook's inline plotting alone.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure
from matplotlib.patches import Circle, Polygon
from matplotlib.ticker import ScalarFormatter
from numpy.typing import NDArray

from mobman import se2
from mobman._types import FloatArray
from mobman.control.gains import Gains, error_response
from mobman.core.distances.floor import obstacle_floor_shape
from mobman.core.distances.parts import robot_footprint
from mobman.core.model import FORCE_UNIT
from mobman.description.obstacles import CylinderObstacle
from mobman.errors import MobmanError
from mobman.sim.results import SimulationResult
from mobman.viz.geometry import platform_footprint_m

_COLOURS = ("tab:blue", "tab:orange", "tab:green", "tab:red")
#: Smallest span of a manipulability axis in percent [%]: a flat 100 % line reads as flat, not as a plunge.
MIN_PERCENT_SPAN = 2.0
#: Line styles of the path plots, drawn bottom to top: a wide translucent band under a thin dashed line
#: on top, so that two paths that coincide are both seen.
_BAND = {"lw": 4.5, "alpha": 0.45, "zorder": 2, "solid_capstyle": "butt"}
_ON_TOP = {"color": "k", "ls": "--", "lw": 1.1, "zorder": 4}


def _label(res: SimulationResult) -> str:
    """The run's title, else its case name, else "run" (its record's :class:`mobman.sim.record.RunLabel`)."""
    label = res.info.label if res.info is not None else None
    if label is not None and label.title is not None:
        return label.title
    return label.case if label is not None and label.case is not None else "run"


def _case(res: SimulationResult, default: object) -> str:
    """The run's case name (file names), else ``default``."""
    case = res.info.label.case if res.info is not None else None
    return str(case if case is not None else default)


def _reference_manipulability(res: SimulationResult) -> float | None:
    """The run's reference w (:attr:`mobman.sim.record.RunInfo.max_manipulability`), None without a record."""
    return res.info.max_manipulability if res.info is not None else None


def _short_label(res: SimulationResult) -> str:
    """The part of the title before a colon ("case i"), for legends."""
    return _label(res).split(":")[0]


def _manipulability_pct(res: SimulationResult) -> FloatArray:
    """w over the run's reference w [%].

    The reference is :attr:`mobman.sim.record.RunInfo.max_manipulability` (the maximum for the planar arm, the
    preferred posture's for a spatial arm), else the run's largest w.
    """
    w = res["manipulability"]
    w_ref = _reference_manipulability(res) or float(np.max(w))
    return np.asarray(100.0 * w / w_ref, dtype=float)


def _percent_axis(ax: Any, curves: Sequence[FloatArray], min_span: float = MIN_PERCENT_SPAN) -> None:
    """A y axis in percent that includes 100 % and spans at least ``min_span`` [%].

    Its tick labels are plain (no offset, no scientific notation).
    """
    values = np.concatenate([np.asarray(c, dtype=float).ravel() for c in curves] + [np.array([100.0])])
    lo, hi = float(np.nanmin(values)), float(np.nanmax(values))
    pad = max(0.0, min_span - (hi - lo)) / 2.0 + 0.05 * max(hi - lo, min_span)
    ax.set_ylim(lo - pad, hi + pad)
    formatter = ScalarFormatter(useOffset=False)
    formatter.set_scientific(False)
    ax.yaxis.set_major_formatter(formatter)


def _arm_prismatic(res: SimulationResult) -> NDArray[np.bool_] | None:
    """Which arm joints are prismatic (bool, (n_arm,)), from the result's robot; None without a robot."""
    if res.robot is None:
        return None
    return np.array([u == FORCE_UNIT for u in res.robot.actuated_units()[2:]], dtype=bool)


def _platform_outline(res: SimulationResult) -> FloatArray | None:
    """The platform outline in its frame, (K, 2) closed polygon [m].

    From the run's label (:attr:`mobman.sim.record.RunLabel.platform_outline_m`, the paper robot's chassis), else the
    footprint the clearances use, from the platform's collision geometry (:func:`mobman.core.distances.parts.
    robot_footprint`: TIAGo's round base as a circle), else the rectangle around its visual geometry.
    """
    poly = res.info.label.platform_outline_m if res.info is not None else None
    if poly is not None:
        return np.asarray(poly, dtype=float)
    if not res.has_robot:
        return None
    robot = res.rebuilt_robot()
    try:
        return robot_footprint(robot).outline_m()
    except MobmanError:  # no collision geometry on the platform: its visual geometry's rectangle
        pass
    try:
        x0, x1, y0, y1 = platform_footprint_m(robot)
    except MobmanError:  # no loadable visual geometry: no outline
        return None
    return np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1], [x0, y0]])


def _outline_world(res: SimulationResult, k: int, poly: FloatArray | None) -> FloatArray | None:
    """``poly`` (platform frame) placed at the platform pose of sample ``k``."""
    if poly is None:
        return None
    x, y, phi = res["coords"][k, :3]
    return se2.platform_to_world(x, y, phi, poly)


def _subplots(*args: Any, **kwargs: Any) -> tuple[Figure, Any]:
    fig = Figure(figsize=kwargs.pop("figsize", None))
    return fig, fig.subplots(*args, **kwargs)


def _save(fig: Figure, path: Path) -> Path:
    try:
        fig.savefig(path, dpi=120, bbox_inches="tight")
    except OSError as exc:
        raise MobmanError(f"cannot write figure {path}: {exc.strerror or exc}") from None
    return path


def _draw_outlines(ax: Any, res: SimulationResult, every_s: float, colour: str = "0.6") -> None:
    """The platform outline every ``every_s`` [s] (from t = 0), under the paths, with one legend entry."""
    t, outline = res.t, _platform_outline(res)
    label = f"platform outline, every {every_s:g} s"
    for tk in np.arange(0.0, t[-1] + 1e-9, every_s):
        poly = _outline_world(res, min(int(np.searchsorted(t, tk)), len(t) - 1), outline)
        if poly is not None:
            ax.plot(poly[:, 0], poly[:, 1], color=colour, lw=0.8, zorder=1, label=label)
            label = "_nolegend_"


#: Face colour of the obstacles in the top views.
OBSTACLE_COLOUR = "0.55"


def _draw_obstacles(ax: Any, res: SimulationResult) -> int:
    """The obstacles of the run's world as filled floor shapes; returns how many were drawn.

    The world is :attr:`mobman.sim.results.SimulationResult.world`; the shapes share one legend entry "obstacle".
    """
    world = res.world
    if world is None:
        return 0
    label = "obstacle"
    for o in world.obstacles:
        style: dict[str, Any] = {"facecolor": OBSTACLE_COLOUR, "edgecolor": "k", "alpha": 0.7, "lw": 0.8, "zorder": 1.5}
        if isinstance(o, CylinderObstacle):
            patch: Any = Circle(o.center_m, o.radius_m, label=label, **style)
        else:
            patch = Polygon(obstacle_floor_shape(o)[0], label=label, **style)  # the box's corners in W
        ax.add_patch(patch)
        label = "_nolegend_"
    return len(world.obstacles)


def plot_reference_point_paths(results: Sequence[SimulationResult], path: Path, outline_every_s: float = 1.0) -> Path:
    """Seed Fig. 3: desired and actual paths of Pr, with the platform drawn along the way.

    The actual Pr is a wide translucent band and the desired Pr a thin dashed line on top of it, so both
    show where Pr has converged onto its path.
    """
    fig, axes = _subplots(1, len(results), figsize=(6.2 * len(results), 5.6), squeeze=False)
    for ax, res, col in zip(axes[0], results, _COLOURS):
        _draw_outlines(ax, res, outline_every_s)
        ax.plot(res["pc"][:, 0], res["pc"][:, 1], color="0.35", lw=1.0, zorder=2, label="Pc")
        ax.plot(res["pr"][:, 0], res["pr"][:, 1], color=col, **_BAND, label="actual Pr")
        ax.plot(res["y_des"][:, 0], res["y_des"][:, 1], **_ON_TOP, label="desired Pr (end-effector path)")
        ax.plot(*res["pr"][0], "o", color=col, mec="k", ms=7, zorder=5, label="Pr at t = 0")
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_xlabel("X [m]")
        ax.set_ylabel("Y [m]")
        ax.set_title(_label(res), fontsize=10)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.11), ncol=3)  # below: covers nothing
    fig.suptitle(f"Desired and actual path of the reference point Pr (platform outlines every {outline_every_s:g} s)")
    return _save(fig, path)


def _finish(ax: Any, xlabel: str, ylabel: str, title: str, legend_loc: str = "best") -> None:
    """Axis labels, title, grid and legend of a one-axes figure."""
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8, loc=legend_loc)


def plot_p0_velocity(results: Sequence[SimulationResult], path: Path) -> Path:
    """Seed Fig. 4: forward velocity of P0, all cases on one plot."""
    fig, ax = _subplots(figsize=(7.5, 4.2))
    for res, col in zip(results, _COLOURS):
        ax.plot(res.t, res["v_p0"], color=col, label=_label(res))
    ax.axhline(0.0, color="k", lw=0.8)
    _finish(
        ax,
        "t [s]",
        "forward velocity of P0 [m/s]",
        "Linear velocity of P0 (negative: the platform moves backward)",
        legend_loc="lower right",  # the paths settle at their speed, above: the corner stays free
    )
    return _save(fig, path)


def plot_pc_trajectories(results: Sequence[SimulationResult], path: Path) -> Path:
    """Seed Fig. 5: trajectory of Pc (solid) and P0 (dotted), all cases on one plot.

    The legend sits outside the axes, so it covers no trajectory.
    """
    fig, ax = _subplots(figsize=(8.6, 6.0))
    start_label = "start of Pc (t = 0)"
    for res, col in zip(results, _COLOURS):
        name = _short_label(res)
        ax.plot(res["pc"][:, 0], res["pc"][:, 1], color=col, lw=1.6, label=f"Pc, {name}")
        ax.plot(res["p0"][:, 0], res["p0"][:, 1], color=col, ls=":", lw=1.2, label=f"P0, {name}")
        ax.plot(*res["pc"][0], "ko", ms=4, zorder=5, label=start_label)
        start_label = "_nolegend_"
    ax.set_aspect("equal", adjustable="datalim")
    _finish(ax, "X [m]", "Y [m]", "Trajectory of Pc (solid) and P0 (dotted)")
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0.0)  # outside: covers nothing
    _start_inset(ax, results)
    return _save(fig, path)


#: The first seconds of Fig. 5's runs drawn enlarged in its inset [s]: the platform's first moves, a backward one
#: among them (case i's 0.1 m), are centimetres on an axis of metres.
START_INSET_S = 1.2


def _start_inset(ax: Any, results: Sequence[SimulationResult]) -> None:
    """An inset of the first :data:`START_INSET_S` of each run's Pc and P0, with the zoomed box marked."""
    early = [res.t <= START_INSET_S for res in results]
    points = np.vstack([np.vstack([res["pc"][k], res["p0"][k]]) for res, k in zip(results, early)])
    lo, hi = points.min(axis=0), points.max(axis=0)
    pad = 0.1 * float(max(hi - lo)) + 1e-3
    inset = ax.inset_axes([0.6, 0.56, 0.36, 0.4])  # upper right: the seed's paths leave it free
    for res, k, col in zip(results, early, _COLOURS):
        inset.plot(res["pc"][k, 0], res["pc"][k, 1], color=col, lw=1.4)
        inset.plot(res["p0"][k, 0], res["p0"][k, 1], color=col, ls=":", lw=1.2)
        inset.plot(*res["pc"][0], "ko", ms=3)
    inset.set_xlim(lo[0] - pad, hi[0] + pad)
    inset.set_ylim(lo[1] - pad, hi[1] + pad)
    inset.set_aspect("equal", adjustable="box")  # the box takes the limits' shape; the limits stay as set
    inset.set_title(f"first {START_INSET_S:g} s, enlarged", fontsize=7)
    inset.tick_params(labelsize=6)
    ax.indicate_inset_zoom(inset, edgecolor="0.4")


def plot_manipulability(results: Sequence[SimulationResult], path: Path) -> Path:
    """Seed Fig. 6: manipulability over time as a share of its maximum, all cases on one plot.

    The axis follows the data (it includes 100 % and spans at least :data:`MIN_PERCENT_SPAN`, so the few per cent the
    cases dip fill it instead of a sliver of a 0-100 % axis), and each case's lowest value is marked and written on
    the plot with how far below the maximum it is.
    """
    fig, ax = _subplots(figsize=(7.5, 4.2))
    w_max = _reference_manipulability(results[0]) if results else None
    ref = f"maximum l1 l2 = {w_max:.4g} m^2" if w_max is not None else "largest w of the run"
    ax.axhline(100.0, color="k", ls="--", lw=0.8, label=f"100 % = {ref}")
    pcts = []
    for k, (res, col) in enumerate(zip(results, _COLOURS)):
        pct = _manipulability_pct(res)
        pcts.append(pct)
        ax.plot(res.t, pct, color=col, label=_label(res))
        i = int(np.argmin(pct))
        ax.plot(res.t[i], pct[i], "v", color=col, mec="k", ms=6, zorder=5)
        note = f"{_short_label(res)}: min {pct[i]:.2f} % at t = {res.t[i]:.2f} s"
        ax.annotate(
            f"{note}, {100.0 - pct[i]:.2f} % below the maximum",
            xy=(res.t[i], pct[i]),
            xytext=(0.3, 0.62 - 0.12 * k),
            textcoords="axes fraction",
            fontsize=8,
            color=col,
            arrowprops={"arrowstyle": "->", "color": col, "lw": 0.8},
        )
    _percent_axis(ax, pcts)
    _finish(
        ax,
        "t [s]",
        "manipulability w / w_max [%]",
        "Manipulability of the arm (triangles: lowest value)",
        "lower right",
    )
    return _save(fig, path)


def plot_state_variables(result: SimulationResult, path: Path) -> Path:
    """Seed Figs. 7 and 8: the state variables of one case over time."""
    t = result.t
    qp, nu, arm = result["q_paper"], result["nu"], result["arm_q"]
    fig, axes = _subplots(3, 2, figsize=(11, 8.5), sharex=True)
    panels = [
        (axes[0, 0], [(qp[:, 0], "xc"), (qp[:, 1], "yc")], "position of Pc [m]"),
        (axes[0, 1], [(qp[:, 2], "phi")], "heading phi [rad]"),
        (axes[1, 0], [(qp[:, 3], "theta_r"), (qp[:, 4], "theta_l")], "wheel angles [rad]"),
        (axes[1, 1], [(nu[:, 0], "theta_r_dot"), (nu[:, 1], "theta_l_dot")], "wheel rates [rad/s]"),
        (axes[2, 0], [(arm[:, 0], "theta_1")], "arm joint theta_1 [rad]"),
        (axes[2, 1], [(result["tau"][:, 0], "tau_r"), (result["tau"][:, 1], "tau_l")], "wheel torques [N m]"),
    ]
    for ax, curves, ylabel in panels:
        for (y, name), col in zip(curves, _COLOURS):
            ax.plot(t, y, color=col, label=name)
        ax.set_ylabel(ylabel)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
    # theta_2 on its own scale (right): 1.57 rad from theta_1, one axis would flatten both
    right = axes[2, 0].twinx()
    right.plot(t, arm[:, 1], color=_COLOURS[1], label="theta_2 (right axis)")
    right.set_ylabel("arm joint theta_2 [rad]")
    lines = axes[2, 0].get_lines() + right.get_lines()
    axes[2, 0].legend(lines, [line.get_label() for line in lines], fontsize=8)
    for ax in axes[-1]:
        ax.set_xlabel("t [s]")
    fig.suptitle(f"State variables, {_label(result)}")
    return _save(fig, path)


#: Errors below this are drawn at it on the log-scale error plots [m] (an exact zero has no logarithm).
ERROR_FLOOR_M = 1e-12
#: The time at which the Pr error of the seed's cases is read and marked [s] (the README's e(5 s)).
ERROR_READ_AT_S = 5.0


def plot_pr_error(results: Sequence[SimulationResult], path: Path) -> Path:
    """Pr's error |y_des - y| over time (log scale), each case with eq. (23)'s closed form and e(5 s) marked.

    The closed form starts from e(0) = 0 and e'(0) = the path's speed (Pr at rest, its target moving), with the run's
    gains (:func:`mobman.control.gains.error_response`); a run whose law is exact lies on it.
    """
    fig, ax = _subplots(figsize=(7.5, 4.5))
    for n, (res, col) in enumerate(zip(results, _COLOURS)):
        t = res.t
        err = np.linalg.norm(res["y_des"] - res["y"], axis=1)
        ax.semilogy(t, np.maximum(err, ERROR_FLOOR_M), color=col, lw=1.6, label=f"{_label(res)}: run")
        info = res.info
        speed = info.label.path_speed_m_s if info is not None else None
        gains = info.gains if info is not None else None
        kp, kd = (gains.kp, gains.kd) if isinstance(gains, Gains) else (None, None)
        if speed is not None and isinstance(kp, (int, float)) and isinstance(kd, (int, float)):
            closed = error_response(kp, kd, 0.0, float(speed), t)
            ax.semilogy(t, np.maximum(np.abs(closed), ERROR_FLOOR_M), color="k", ls=":", lw=1.0,
                        label=f"eq. (23), e'(0) = {speed:g} m/s")  # fmt: skip
        if t[-1] >= ERROR_READ_AT_S:
            k = int(np.searchsorted(t, ERROR_READ_AT_S))
            ax.plot(t[k], err[k], "o", color=col, mec="k", zorder=5)
            ax.annotate(f"e({ERROR_READ_AT_S:g} s) = {err[k]:.3g} m", xy=(t[k], err[k]), xytext=(10, 8 + 14 * n),
                        textcoords="offset points", fontsize=8, color=col)  # fmt: skip
    ax.axvline(ERROR_READ_AT_S, color="0.5", ls="--", lw=0.8)
    _finish(ax, "t [s]", f"|y_des - y| of Pr [m] (floor {ERROR_FLOOR_M:g})", "Error of the reference point Pr")
    return _save(fig, path)


def paper_figures(results: Sequence[SimulationResult], directory: str | Path) -> list[Path]:
    """All of the seed's figures for its cases, as PNG files in ``directory``, and Pr's error over time."""
    out = Path(directory)
    paths = [
        plot_reference_point_paths(results, out / "fig3_reference_point_paths.png"),
        plot_p0_velocity(results, out / "fig4_p0_velocity.png"),
        plot_pc_trajectories(results, out / "fig5_pc_trajectories.png"),
        plot_manipulability(results, out / "fig6_manipulability.png"),
    ]
    for number, res in zip((7, 8), results):
        paths.append(plot_state_variables(res, out / f"fig{number}_state_variables_{_case(res, number)}.png"))
    paths.append(plot_pr_error(results, out / "pr_error.png"))
    return paths


def plot_run_paths(result: SimulationResult, path: Path, outline_every_s: float = 1.0) -> Path:
    """Top view of one run: the end effector's desired and actual path, Pr, Pc, platform outlines, obstacles.

    The obstacles are those of the run's world (grey floor shapes, "obstacle" in the legend).

    Drawn bottom to top: outlines, Pc, Pr as a wide translucent band, the end effector, and its desired
    path as a thin dashed line, so that lines that coincide all stay visible.
    """
    fig, ax = _subplots(figsize=(9.0, 6.2))
    _draw_outlines(ax, result, outline_every_s, colour="0.65")
    _draw_obstacles(ax, result)
    ax.plot(result["pc"][:, 0], result["pc"][:, 1], color="0.35", lw=1.0, zorder=2, label="Pc")
    ax.plot(result["pr"][:, 0], result["pr"][:, 1], color="tab:blue", **_BAND, label="Pr")
    ax.plot(result["ee"][:, 0], result["ee"][:, 1], color="tab:red", lw=1.8, zorder=3, label="end effector")
    ax.plot(result["ee_des"][:, 0], result["ee_des"][:, 1], **_ON_TOP, label="desired end-effector path")
    ax.plot(*result["ee"][0, :2], "o", color="tab:red", mec="k", ms=6, zorder=5, label="end effector at t = 0")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("X [m]")
    ax.set_ylabel("Y [m]")
    ax.set_title(_label(result), fontsize=10)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0.0)  # outside: covers nothing
    return _save(fig, path)


def plot_run_tracking(result: SimulationResult, path: Path) -> Path:
    """Tracking errors (log scale), manipulability [%] and P0's forward velocity of one run."""
    t = result.t
    ee_err = np.linalg.norm(result["ee"] - result["ee_des"], axis=1)
    pr_err = np.linalg.norm(result["pr"] - result["ee"][:, :2], axis=1)
    fig, axes = _subplots(3, 1, figsize=(8.0, 8.0), sharex=True)
    axes[0].semilogy(t, np.maximum(ee_err, ERROR_FLOOR_M), color="tab:red", label="|end effector - path|")
    axes[0].semilogy(t, np.maximum(pr_err, ERROR_FLOOR_M), color="tab:blue", label="|Pr - end effector (x, y)|")
    axes[0].set_ylabel(f"error [m] (floor {ERROR_FLOOR_M:g})")
    if _reference_manipulability(result):
        pct = _manipulability_pct(result)
        axes[1].axhline(100.0, color="k", ls="--", lw=0.8, label="100 %: w at the preferred posture")
        axes[1].plot(t, pct, color="tab:green", label="w / w_pref")
        _percent_axis(axes[1], [pct])
        axes[1].set_ylabel("w / w_pref [%]")
        axes[1].legend(fontsize=8, loc="lower right")
    else:
        axes[1].plot(t, result["manipulability"], color="tab:green")
        axes[1].set_ylabel("manipulability w")
    axes[2].plot(t, result["v_p0"], color="tab:purple")
    axes[2].axhline(0.0, color="k", lw=0.8)
    axes[2].set_ylabel("v_P0 [m/s] (< 0: backward)")
    axes[2].set_xlabel("t [s]")
    for ax in axes:
        ax.grid(True, alpha=0.3)
    axes[0].legend(fontsize=8)
    fig.suptitle(_label(result), fontsize=10)
    return _save(fig, path)


def _prismatic_names(res: SimulationResult) -> list[str]:
    """The names of the result's prismatic arm joints (none without the robot)."""
    prismatic = _arm_prismatic(res)
    if res.robot is None or prismatic is None:
        return []
    return [name for name, p in zip(res.robot.arm_joint_names, prismatic) if p]


def _joint_motion(res: SimulationResult) -> tuple[FloatArray, FloatArray | None]:
    """The largest change of a revolute arm joint from its start [rad] and of a prismatic one [m], per sample.

    The prismatic one is None without one; without the robot every arm joint counts as revolute.
    """
    moved = np.abs(res["arm_q"] - res["arm_q"][0])
    prismatic = _arm_prismatic(res)
    if prismatic is None or not prismatic.any():
        return moved.max(axis=1), None
    return moved[:, ~prismatic].max(axis=1, initial=0.0), moved[:, prismatic].max(axis=1)


def plot_coordination(runs: Mapping[str, SimulationResult], path: Path, title: str | None = None) -> Path:
    """How the work divides between arm and platform, one line per run, against time; ``title`` names the scenario.

    The panels show the arm's joint motion (largest change of a revolute arm joint from its start [rad]; a prismatic
    joint such as TIAGo's torso in its own panel [mm]), the platform's lag (distance of Pr from the end effector's
    (x, y)) and the manipulability over its preferred value [%].
    """
    motions = {label: _joint_motion(res) for label, res in runs.items()}
    prismatic = any(m[1] is not None for m in motions.values())
    n = 4 if prismatic else 3
    fig, axes = _subplots(n, 1, figsize=(7.5, 2.5 * n), sharex=True)
    pcts = []
    for (label, res), col in zip(runs.items(), _COLOURS * 3):
        revolute, linear = motions[label]
        axes[0].plot(res.t, revolute, color=col, label=label)
        if linear is not None:
            axes[1].plot(res.t, 1e3 * linear, color=col, label=label)
        axes[n - 2].plot(res.t, 1e3 * np.linalg.norm(res["pr"] - res["ee"][:, :2], axis=1), color=col, label=label)
        pcts.append(_manipulability_pct(res))
        axes[n - 1].plot(res.t, pcts[-1], color=col, label=label)
    axes[0].set_ylabel("revolute arm joint\nmotion [rad]")
    if prismatic:
        names = {n for res in runs.values() for n in _prismatic_names(res)}
        axes[1].set_ylabel(f"{', '.join(sorted(names))}\n(prismatic) motion [mm]")
    axes[n - 2].set_ylabel("Pr to end\neffector [mm]")
    axes[n - 1].axhline(100.0, color="k", ls="--", lw=0.8, label="100 %: preferred posture")
    _percent_axis(axes[n - 1], pcts)
    axes[n - 1].set_ylabel("w / w at the\npreferred posture [%]")
    axes[n - 1].set_xlabel("t [s]")
    for ax in axes:
        ax.grid(True, alpha=0.3)
    axes[0].legend(fontsize=8)
    axes[n - 1].legend(fontsize=8, loc="lower right")
    what = "Division of labour: the arm's motion, the platform's lag, the arm's dexterity"
    fig.suptitle(what if title is None else f"{title}\n{what}", fontsize=10)
    return _save(fig, path)
