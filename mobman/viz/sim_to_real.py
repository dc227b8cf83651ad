"""The figure of :mod:`mobman.studies.sim_to_real`.

The same controllers on two plants, two interfaces and two sensings, per case (a row): the end-effector error as it is
and as the robot estimates it, the odometry's drift, and P0's forward speed (negative: backward motion).
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import numpy as np

from mobman.sim.results import SimulationResult
from mobman.sim.sensing import pose_error
from mobman.viz.figures import _save, _subplots

#: Colour per (plant, actuation); line style per sensing.
_COLOURS = {
    ("exact", "torque"): "tab:blue",
    ("exact", "velocity"): "tab:green",
    ("mujoco", "torque"): "tab:orange",
    ("mujoco", "velocity"): "tab:red",
}
_STYLES = {"exact": "-", "odometry": "--"}
#: Floor of the logarithmic error axes [mm]: errors below it are drawn on it.
ERROR_FLOOR_MM = 1e-6
_TITLES = (
    "end-effector error, true",
    "end-effector error, as the robot estimates it",
    "odometry drift (odometry runs)",
    "forward speed of P0 (< 0: backward)",
)


def plot_sim_to_real(results: Mapping[str, SimulationResult], path: Path) -> Path:
    """One row per case of the results keyed "case / plant / actuation / sensing".

    The results are as returned by :func:`mobman.studies.sim_to_real.sim_to_real_study`.
    """
    cases = list(dict.fromkeys(key.split(" / ")[0] for key in results))
    fig, axes = _subplots(len(cases), 4, figsize=(18, 4.2 * len(cases)), squeeze=False)
    for row, case in enumerate(cases):
        ax_true, ax_est, ax_drift, ax_v = axes[row]
        for key, res in results.items():
            name, plant, actuation, sensing = key.split(" / ")
            if name != case:
                continue
            style = {"color": _COLOURS[(plant, actuation)], "ls": _STYLES[sensing], "lw": 1.2}
            label = f"{plant}, {actuation}, {sensing} sensing"
            t = res.t
            true_mm = 1e3 * np.linalg.norm(res["ee"] - res["ee_des"], axis=1)
            est_mm = 1e3 * np.linalg.norm(res.log.get("ee_est", res["ee"]) - res["ee_des"], axis=1)
            ax_true.semilogy(t, np.maximum(true_mm, ERROR_FLOOR_MM), label=label, **style)
            ax_est.semilogy(t, np.maximum(est_mm, ERROR_FLOOR_MM), **style)
            if "pose_est" in res.log and sensing == "odometry":
                drift = pose_error(res["pose_est"], res["coords"][:, :3])[:, 0]
                ax_drift.plot(t, 1e3 * drift, **style)
            ax_v.plot(t, res["v_p0"], **style)
        if row == 0:
            for ax, title in zip(axes[row], _TITLES):
                ax.set_title(title)
        for ax, ylabel in zip(axes[row], ("error [mm]", "error [mm]", "|position error| [mm]", "v [m/s]")):
            ax.set_xlabel("t [s]")
            ax.set_ylabel(f"{case}\n{ylabel}" if ax is ax_true else ylabel)
            ax.grid(True, alpha=0.3)
        ax_v.axhline(0.0, color="k", lw=0.6)
    handles, labels = axes[0][0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=4, fontsize=8, frameon=False)
    fig.text(0.99, 0.005, f"errors below {ERROR_FLOOR_MM:g} mm are drawn at {ERROR_FLOOR_MM:g} mm", ha="right",
             fontsize=7)  # fmt: skip
    fig.subplots_adjust(bottom=0.06 + 0.08 / len(cases), hspace=0.3, wspace=0.28)
    return _save(fig, path)
