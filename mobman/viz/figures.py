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

from mobman import se2
from mobman._types import FloatArray
from mobman.errors import MobmanError
from mobman.sim.results import SimulationResult
from mobman.viz.geometry import platform_footprint_m

_COLOURS = ("tab:blue", "tab:orange", "tab:green", "tab:red")


def _label(res: SimulationResult) -> str:
    return str(res.metadata.get("title", res.metadata.get("case", "run")))


def _platform_outline(res: SimulationResult) -> FloatArray | None:
    """The platform outline in its frame, (K, 2) closed polygon [m]: the run's metadata (the paper robot's
    chassis), else the footprint of the robot's visual geometry when the result carries its robot."""
    poly = res.metadata.get("platform_outline_m")
    if poly is not None:
        return np.asarray(poly, dtype=float)
    if res.robot is None:
        return None
    try:
        x0, x1, y0, y1 = platform_footprint_m(res.robot)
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


def plot_reference_point_paths(results: Sequence[SimulationResult], path: Path, outline_every_s: float = 1.0) -> Path:
    """Seed Fig. 3: desired and actual paths of Pr, with the platform drawn along the way."""
    fig, axes = _subplots(1, len(results), figsize=(6.2 * len(results), 5.6), squeeze=False)
    for ax, res, col in zip(axes[0], results, _COLOURS):
        t = res.t
        outline = _platform_outline(res)
        ax.plot(res["y_des"][:, 0], res["y_des"][:, 1], "k--", lw=1.2, label="desired Pr (end effector)")
        ax.plot(res["pr"][:, 0], res["pr"][:, 1], color=col, lw=2.0, alpha=0.8, label="actual Pr")
        ax.plot(res["pc"][:, 0], res["pc"][:, 1], color="0.45", lw=1.0, label="Pc")
        for tk in np.arange(0.0, t[-1] + 1e-9, outline_every_s):
            k = int(np.searchsorted(t, tk))
            poly = _outline_world(res, min(k, len(t) - 1), outline)
            if poly is not None:
                ax.plot(poly[:, 0], poly[:, 1], color="0.6", lw=0.8)
        ax.plot(*res["pr"][0], "o", color=col)
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_xlabel("X [m]")
        ax.set_ylabel("Y [m]")
        ax.set_title(_label(res), fontsize=10)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8, loc="best")
    fig.suptitle("Desired and actual path of the reference point Pr (platform outlines every 1 s)")
    return _save(fig, path)


def _finish(ax: Any, xlabel: str, ylabel: str, title: str) -> None:
    """Axis labels, title, grid and legend of a one-axes figure."""
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)


def plot_p0_velocity(results: Sequence[SimulationResult], path: Path) -> Path:
    """Seed Fig. 4: forward velocity of P0, all cases on one plot."""
    fig, ax = _subplots(figsize=(7.5, 4.2))
    for res, col in zip(results, _COLOURS):
        ax.plot(res.t, res["v_p0"], color=col, label=_label(res))
    ax.axhline(0.0, color="k", lw=0.8)
    _finish(
        ax, "t [s]", "forward velocity of P0 [m/s]", "Linear velocity of P0 (negative: the platform moves backward)"
    )
    return _save(fig, path)


def plot_pc_trajectories(results: Sequence[SimulationResult], path: Path) -> Path:
    """Seed Fig. 5: trajectory of Pc, all cases on one plot."""
    fig, ax = _subplots(figsize=(6.5, 6.0))
    for res, col in zip(results, _COLOURS):
        ax.plot(res["pc"][:, 0], res["pc"][:, 1], color=col, label=f"Pc, {_label(res)}")
        ax.plot(res["p0"][:, 0], res["p0"][:, 1], color=col, ls=":", lw=1.0, label="P0")
        ax.plot(*res["pc"][0], "ko", ms=4)
    ax.set_aspect("equal", adjustable="datalim")
    _finish(ax, "X [m]", "Y [m]", "Trajectory of Pc (dotted: P0)")
    return _save(fig, path)


def plot_manipulability(results: Sequence[SimulationResult], path: Path) -> Path:
    """Seed Fig. 6: manipulability over time, all cases on one plot."""
    fig, ax = _subplots(figsize=(7.5, 4.2))
    for res, col in zip(results, _COLOURS):
        ax.plot(res.t, res["manipulability"], color=col, label=_label(res))
    w_max = results[0].metadata.get("max_manipulability")
    if w_max is not None:
        ax.axhline(w_max, color="k", ls="--", lw=0.8, label="maximum l1 l2")
    _finish(ax, "t [s]", "manipulability w [m^2]", "Manipulability of the arm")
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
        (axes[2, 0], [(arm[:, 0], "theta_1"), (arm[:, 1], "theta_2")], "arm joints [rad]"),
        (axes[2, 1], [(result["tau"][:, 0], "tau_r"), (result["tau"][:, 1], "tau_l")], "wheel torques [N m]"),
    ]
    for ax, curves, ylabel in panels:
        for (y, name), col in zip(curves, _COLOURS):
            ax.plot(t, y, color=col, label=name)
        ax.set_ylabel(ylabel)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
    for ax in axes[-1]:
        ax.set_xlabel("t [s]")
    fig.suptitle(f"State variables, {_label(result)}")
    return _save(fig, path)


def paper_figures(results: Sequence[SimulationResult], directory: str | Path) -> list[Path]:
    """All of the seed's figures for its cases, as PNG files in ``directory``."""
    out = Path(directory)
    paths = [
        plot_reference_point_paths(results, out / "fig3_reference_point_paths.png"),
        plot_p0_velocity(results, out / "fig4_p0_velocity.png"),
        plot_pc_trajectories(results, out / "fig5_pc_trajectories.png"),
        plot_manipulability(results, out / "fig6_manipulability.png"),
    ]
    for number, res in zip((7, 8), results):
        paths.append(
            plot_state_variables(res, out / f"fig{number}_state_variables_{res.metadata.get('case', number)}.png")
        )
    return paths


def plot_run_paths(result: SimulationResult, path: Path, outline_every_s: float = 1.0) -> Path:
    """Top view of one run: the end effector's desired and actual path, Pr, Pc, platform outlines."""
    fig, ax = _subplots(figsize=(7.0, 6.2))
    ax.plot(result["ee_des"][:, 0], result["ee_des"][:, 1], "k--", lw=1.2, label="desired end-effector path")
    ax.plot(result["ee"][:, 0], result["ee"][:, 1], color="tab:red", lw=1.6, alpha=0.8, label="end effector")
    ax.plot(result["pr"][:, 0], result["pr"][:, 1], color="tab:blue", lw=1.4, label="Pr")
    ax.plot(result["pc"][:, 0], result["pc"][:, 1], color="0.45", lw=1.0, label="Pc")
    t = result.t
    outline = _platform_outline(result)
    for tk in np.arange(0.0, t[-1] + 1e-9, outline_every_s):
        poly = _outline_world(result, min(int(np.searchsorted(t, tk)), len(t) - 1), outline)
        if poly is not None:
            ax.plot(poly[:, 0], poly[:, 1], color="0.65", lw=0.7)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("X [m]")
    ax.set_ylabel("Y [m]")
    ax.set_title(_label(result), fontsize=10)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    return _save(fig, path)


def plot_run_tracking(result: SimulationResult, path: Path) -> Path:
    """Tracking errors (log scale), manipulability and P0's forward velocity of one run."""
    t = result.t
    ee_err = np.linalg.norm(result["ee"] - result["ee_des"], axis=1)
    pr_err = np.linalg.norm(result["pr"] - result["ee"][:, :2], axis=1)
    fig, axes = _subplots(3, 1, figsize=(8.0, 8.0), sharex=True)
    axes[0].semilogy(t, np.maximum(ee_err, 1e-12), color="tab:red", label="|end effector - path|")
    axes[0].semilogy(t, np.maximum(pr_err, 1e-12), color="tab:blue", label="|Pr - end effector (x, y)|")
    axes[0].set_ylabel("error [m]")
    w_max = result.metadata.get("max_manipulability")
    axes[1].plot(t, result["manipulability"] / (w_max or 1.0), color="tab:green")
    axes[1].set_ylabel("w / w_max" if w_max else "w")
    axes[2].plot(t, result["v_p0"], color="tab:purple")
    axes[2].axhline(0.0, color="k", lw=0.8)
    axes[2].set_ylabel("v_P0 [m/s]")
    axes[2].set_xlabel("t [s]")
    for ax in axes:
        ax.grid(True, alpha=0.3)
    axes[0].legend(fontsize=8)
    fig.suptitle(_label(result), fontsize=10)
    return _save(fig, path)


def plot_coordination(runs: Mapping[str, SimulationResult], path: Path) -> Path:
    """How the work divides between arm and platform, one line per run: the arm's joint motion (largest
    change of an arm joint from its start), the platform's lag (distance of Pr from the end effector's
    (x, y)) and the manipulability over its preferred value, against time."""
    fig, axes = _subplots(3, 1, figsize=(7.5, 7.5), sharex=True)
    for (label, res), col in zip(runs.items(), _COLOURS * 3):
        arm = res["arm_q"]
        axes[0].plot(res.t, np.abs(arm - arm[0]).max(axis=1), color=col, label=label)
        axes[1].plot(res.t, 1e3 * np.linalg.norm(res["pr"] - res["ee"][:, :2], axis=1), color=col, label=label)
        axes[2].plot(res.t, res["manipulability"] / res.metadata["max_manipulability"], color=col, label=label)
    axes[0].set_ylabel("arm joint motion [rad or m]")
    axes[1].set_ylabel("Pr to end effector [mm]")
    axes[2].set_ylabel("w / w at the preferred posture")
    axes[2].yaxis.get_major_formatter().set_useOffset(False)
    axes[2].set_xlabel("t [s]")
    for ax in axes:
        ax.grid(True, alpha=0.3)
    axes[0].legend(fontsize=8)
    fig.suptitle("Division of labour: the arm's motion, the platform's lag, the arm's dexterity")
    return _save(fig, path)
