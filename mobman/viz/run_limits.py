"""Figures of what a full-mode run asked of the robot and what it believed.

Efforts and rates against their limits, positions against their ranges, the estimated against the true error with
the drift and the slip, and the hand's orientation against its target.

:func:`plot_run_limits`, :func:`plot_run_estimate` and :func:`plot_run_orientation` draw from the log (and the robot,
rebuilt for a loaded result); ``mobman run`` writes them beside the paths and tracking figures.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from mobman._types import FloatArray
from mobman.description.limits import urdf_limits
from mobman.errors import InputError
from mobman.sim.metrics import limit_ratios
from mobman.sim.results import SimulationResult
from mobman.sim.sensing import pose_error
from mobman.sim.verdict import ORIENTATION_TOLERANCE_RAD, limits_enforced
from mobman.viz import figures  # its helpers: one style for every run figure
from mobman.viz.figures import ERROR_FLOOR_M, _label, _subplots

#: The smallest orientation error a figure draws [deg] (log scale; the runs settle to ~1e-3 deg).
ANGLE_FLOOR_DEG = 1e-6


def _worst(ratio: FloatArray, names: tuple[str, ...]) -> tuple[FloatArray, str]:
    """Per sample the largest ratio over the joints, and the joint that reaches the largest over the run."""
    finite = np.where(np.isfinite(ratio), ratio, 0.0)
    column = int(np.argmax(finite.max(axis=0))) if finite.size else 0
    return finite.max(axis=1), names[column] if names else ""


def plot_run_limits(result: SimulationResult, path: Path) -> Path:
    """Efforts and rates over their URDF limits (1 = at the limit), and each joint's position headroom.

    Top: max over the joints of |tau| / effort limit; middle: max of |nu| / velocity limit; both with the joint that
    comes closest overall. Bottom: min over the joints of the distance to the nearer position limit as a share of the
    joint's range (0 = at the limit, < 0 beyond it). The title says whether the run's law kept the limits.
    """
    limits = urdf_limits(result.rebuilt_robot())
    _, _, lower, upper = limits.joints.arrays()
    names = tuple(limits.joints.joint_names)
    t = result.t
    fig, axes = _subplots(3, 1, figsize=(8.0, 8.0), sharex=True)
    ratios = limit_ratios(result, limits)
    torque, torque_joint = _worst(ratios.torque, names)
    rate, rate_joint = _worst(ratios.rate, names)
    span = upper - lower
    headroom = -ratios.position_excess  # the distance to the nearer limit, as a share of the range
    for ax, values, joint, what in ((axes[0], torque, torque_joint, "|tau| / effort limit"),
                                    (axes[1], rate, rate_joint, "|nu| / velocity limit")):  # fmt: skip
        ax.plot(t, values, color="tab:red", label=f"largest over the joints (closest overall: {joint})")
        ax.axhline(1.0, color="k", ls="--", lw=0.8, label="the limit")
        ax.set_ylabel(what)
        ax.set_ylim(0.0, max(1.1, float(np.max(values, initial=0.0)) * 1.05))
        ax.legend(fontsize=8, loc="lower right")
    bounded = np.isfinite(span)
    if bounded.any():
        room = headroom[:, bounded]
        joint = np.array(names)[bounded][int(np.argmin(room.min(axis=0)))]
        axes[2].plot(
            t, room.min(axis=1), color="tab:blue", label=f"smallest over the joints (closest overall: {joint})"
        )
        axes[2].axhline(0.0, color="k", ls="--", lw=0.8, label="at a limit")
        axes[2].legend(fontsize=8, loc="upper right")
    axes[2].set_ylabel("position headroom / range")
    axes[2].set_xlabel("t [s]")
    for ax in axes:
        ax.grid(True, alpha=0.3)
    how = "kept by the law" if limits_enforced(result) else "not enforced"
    fig.suptitle(f"{_label(result)}\nagainst the URDF limits ({how})", fontsize=10)
    return figures._save(fig, path)


def plot_run_estimate(result: SimulationResult, path: Path) -> Path:
    """What the robot believed against the truth: end-effector errors, the pose estimate's drift, the wheels' slip.

    Top: |ee - path| (true) and |ee_est - path| (as the robot estimates it) [m], log scale. Middle: the pose estimate's
    position [m] and heading [rad] errors. Bottom (a plant with contacts): the slip speed at P0 [m/s].
    """
    t = result.t
    slip = result.log.get("slip")
    fig, axes = _subplots(3 if slip is not None else 2, 1, figsize=(8.0, 8.0 if slip is not None else 6.0), sharex=True)
    true = np.linalg.norm(result["ee"] - result["ee_des"], axis=1)
    axes[0].semilogy(t, np.maximum(true, ERROR_FLOOR_M), color="tab:red", label="true |end effector - path|")
    if "ee_est" in result.log:
        est = np.linalg.norm(result["ee_est"] - result["ee_des"], axis=1)
        axes[0].semilogy(t, np.maximum(est, ERROR_FLOOR_M), color="tab:orange", ls="--",
                         label="as the robot estimates it")  # fmt: skip
    axes[0].set_ylabel(f"error [m] (floor {ERROR_FLOOR_M:g})")
    axes[0].legend(fontsize=8)
    if "pose_est" in result.log:
        drift = pose_error(result["pose_est"], result["coords"][:, :3])
        axes[1].plot(t, drift[:, 0], color="tab:blue", label="position [m]")
        axes[1].plot(t, drift[:, 1], color="tab:green", label="heading [rad]")
        axes[1].legend(fontsize=8)
    axes[1].set_ylabel("pose estimate's error")
    if slip is not None:
        axes[2].plot(t, np.hypot(slip[:, 0], slip[:, 1]), color="tab:purple")
        axes[2].set_ylabel("wheel slip at P0 [m/s]")
    axes[-1].set_xlabel("t [s]")
    for ax in axes:
        ax.grid(True, alpha=0.3)
    fig.suptitle(f"{_label(result)}\nestimate against truth", fontsize=10)
    return figures._save(fig, path)


def plot_run_orientation(result: SimulationResult, path: Path) -> Path:
    """The hand's orientation against its target, for a run with an orientation task.

    Top: the task's angle (the tool axis's tilt, or the rotation's angle from the target) [deg], log scale, with the
    verdict's tolerance. Bottom: the end effector's position error [m], log scale, for the same times; with a limited
    law, the orientation command it held back (``orientation_relaxation``) on a second axis.
    """
    info = result.info
    if info is None or info.orientation is None or "orientation_error_rad" not in result.log:
        raise InputError("the run has no orientation task: it logged no orientation error to draw")
    t = result.t
    fig, axes = _subplots(2, 1, figsize=(8.0, 6.0), sharex=True)
    angle = np.degrees(result["orientation_error_rad"])
    what = "tool axis's tilt" if info.orientation.kind == "axis" else "rotation's angle from the target"
    axes[0].semilogy(t, np.maximum(angle, ANGLE_FLOOR_DEG), color="tab:blue", label=f"the {what}")
    axes[0].axhline(
        math.degrees(ORIENTATION_TOLERANCE_RAD), color="k", ls="--", lw=0.8, label="the verdict's tolerance"
    )
    axes[0].set_ylabel(f"orientation error [deg] (floor {ANGLE_FLOOR_DEG:g})")
    axes[0].legend(fontsize=8)
    error = np.linalg.norm(result["ee"] - result["ee_des"], axis=1)
    axes[1].semilogy(t, np.maximum(error, ERROR_FLOOR_M), color="tab:red", label="|end effector - path|")
    axes[1].set_ylabel(f"position error [m] (floor {ERROR_FLOOR_M:g})")
    axes[1].legend(fontsize=8, loc="upper right")
    held = result.log.get("orientation_relaxation")
    if held is not None and np.any(held > 0.0):
        twin = axes[1].twinx()
        unit = "1/s^2" if info.orientation.kind == "axis" else "rad/s^2"
        twin.plot(t, held, color="tab:gray", lw=0.8, label="orientation command held back by the limits")
        twin.set_ylabel(f"held back [{unit}]")
        twin.legend(fontsize=8, loc="lower right")
    axes[-1].set_xlabel("t [s]")
    for ax in axes:
        ax.grid(True, alpha=0.3)
    fig.suptitle(f"{_label(result)}\nthe hand's orientation ({info.orientation.kind} task)", fontsize=10)
    return figures._save(fig, path)
