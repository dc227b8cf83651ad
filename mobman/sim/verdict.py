"""Whether a full-mode run delivered its task: one verdict, in the CLI, in :func:`mobman.summarize` and in the record.

A run delivered its task when, after the transient, its end effector stayed within the tracking tolerance of its
path and the robot kept its URDF limits (effort, rate, position; :func:`mobman.sim.metrics.check_limits`). When it
did not, the verdict says when the path was first lost, where (the desired point), for how long the end effector
was out of tolerance, the largest error and when, how much of the command the limits held back
(:func:`mobman.sim.metrics.path_shortfall`), and the limit broken worst, by joint. A run without limits says so:
its law was free to ask more than the robot has.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mobman.description.limits import RobotLimits, urdf_limits
from mobman.sim.metrics import (
    LIMIT_TOLERANCE,
    TRACKING_TOLERANCE_M,
    LimitCheck,
    PathShortfall,
    check_limits,
    path_shortfall,
)
from mobman.sim.results import SimulationResult

#: How a verdict line starts when the run delivered its task (else ``"task NOT delivered"``).
DELIVERED = "task delivered"
#: The transient left out of a verdict [s]; a run shorter than twice this is judged on its second half.
VERDICT_SETTLE_S = 2.0


@dataclass(frozen=True)
class LimitBreach:
    """The limit a run broke worst: the joint, the kind, the value reached and the limit (SI units of the joint)."""

    joint: str
    kind: str  # "effort", "rate" or "position"
    value: float
    limit: str  # the limit as text: "6 N m", "[0, 0.35] m"
    time_s: float

    def text(self) -> str:
        """``'torso_lift_joint position 2.278 (limit [0, 0.35] m) at t = 3.100 s'``."""
        return f"{self.joint} {self.kind} {self.value:.4g} (limit {self.limit}) at t = {self.time_s:.3f} s"


@dataclass(frozen=True)
class Verdict:
    """Whether a full-mode run delivered its task (module docstring); lengths [m], times [s].

    Attributes:
        delivered: the end effector kept to its path within ``tolerance_m`` after ``settle_s`` and no URDF limit
            was broken.
        tolerance_m, settle_s: the tracking tolerance and the transient left out.
        limits_enforced: whether the run's law and actuators kept the robot's limits (``--limits urdf``, or the
            velocity interface, whose drives keep the URDF's rates and positions).
        first_lost_s: the first time after ``settle_s`` the end effector was beyond the tolerance; None: never.
        lost_at_m: the desired end-effector position then (world frame); None: never lost.
        out_of_tolerance_s: the time after ``settle_s`` spent beyond the tolerance.
        worst_error_m, worst_time_s: the largest end-effector error after ``settle_s``, and when.
        limit_check: the run against the robot's URDF limits.
        breach: the limit broken worst (by its relative excess), or None.
        shortfall: how much of the end effector's command the limited law held back, or None (no limited law).
    """

    delivered: bool
    tolerance_m: float
    settle_s: float
    limits_enforced: bool
    first_lost_s: float | None
    lost_at_m: tuple[float, ...] | None
    out_of_tolerance_s: float
    worst_error_m: float
    worst_time_s: float
    limit_check: LimitCheck
    breach: LimitBreach | None
    shortfall: PathShortfall | None

    def line(self) -> str:
        """The verdict in one line: ``task delivered ...`` or ``task NOT delivered: ...``."""
        unlimited = "" if self.limits_enforced else "; run without limits, its law free to ask more than the robot has"
        if self.delivered:
            return (
                f"{DELIVERED}: the end effector within {self.tolerance_m:g} m of its path after {self.settle_s:g} s "
                f"(at most {self.worst_error_m:.3g} m), URDF limits kept{unlimited}"
            )
        parts = []
        if self.first_lost_s is not None:
            where = ", ".join(f"{c:.3f}" for c in self.lost_at_m or ())
            left = "was off" if self.first_lost_s <= self.settle_s else "left"  # never on it after the transient
            parts.append(
                f"the end effector {left} its path ({self.tolerance_m:g} m) at t = {self.first_lost_s:.3f} s near "
                f"({where}) m, out of tolerance for {self.out_of_tolerance_s:.3g} s, {self.worst_error_m:.3g} m off "
                f"at worst (t = {self.worst_time_s:.3f} s)"
            )
            if self.shortfall is not None and self.shortfall.share > 0.0:
                parts.append(f"the limits relaxed its command by up to {self.shortfall.largest:.3g} "
                             f"{self.shortfall.unit}")  # fmt: skip
        if self.limit_check.total:
            worst = "" if self.breach is None else f", worst {self.breach.text()}"
            parts.append(f"the URDF limits broken in {self.limit_check.total} samples{worst}")
        return "task NOT delivered: " + "; ".join(parts) + unlimited


def limits_enforced(result: SimulationResult) -> bool:
    """Whether the run's law kept the robot's limits: limits in its record, or the velocity interface."""
    info = result.info
    if info is None:
        return False
    velocity = info.actuation is not None and info.actuation.mode == "velocity"
    return info.limits is not None or velocity


def worst_breach(result: SimulationResult, limits: RobotLimits) -> LimitBreach | None:
    """The logged value beyond its limit by the largest relative excess (effort, rate, position), or None."""
    robot = result.rebuilt_robot()
    effort, velocity, lower, upper = limits.joints.arrays()
    tau, nu, q = np.abs(result["tau"]), np.abs(result["nu"]), result["coords"][:, robot.nu_v_indices]
    span = np.where(np.isfinite(upper - lower), upper - lower, 1.0)
    units = robot.actuated_units()
    excess = {
        "effort": tau / effort - 1.0,
        "rate": nu / velocity - 1.0,
        "position": np.maximum(q - upper, lower - q) / span,
    }
    best: tuple[float, str, int, int] | None = None
    for kind, rel in excess.items():
        rel = np.where(np.isfinite(rel), rel, -np.inf)
        k, j = (int(i) for i in np.unravel_index(int(np.argmax(rel)), rel.shape))
        if rel[k, j] > LIMIT_TOLERANCE and (best is None or rel[k, j] > best[0]):
            best = (float(rel[k, j]), kind, k, j)
    if best is None:
        return None
    _, kind, k, j = best
    name = limits.joints.joint_names[j]
    unit = units[j]
    rate_unit = "rad/s" if unit == "N m" else "m/s"
    pos_unit = "rad" if unit == "N m" else "m"
    if kind == "effort":
        value, limit = float(result["tau"][k, j]), f"{effort[j]:.4g} {unit}"
    elif kind == "rate":
        value, limit = float(result["nu"][k, j]), f"{velocity[j]:.4g} {rate_unit}"
    else:
        value, limit = float(q[k, j]), f"[{lower[j]:.4g}, {upper[j]:.4g}] {pos_unit}"
    return LimitBreach(name, kind, value, limit, float(result.t[k]))


def run_verdict(
    result: SimulationResult, tolerance_m: float = TRACKING_TOLERANCE_M, settle_s: float = VERDICT_SETTLE_S
) -> Verdict:
    """The :class:`Verdict` of a full-mode run from its log.

    A run shorter than ``2 settle_s`` [s] is judged on its second half; ``tolerance_m`` [m] is the tracking tolerance.
    """
    t = result.t
    settle = min(settle_s, 0.5 * float(t[-1])) if len(t) else settle_s
    late = t >= settle
    error = np.linalg.norm(result["ee"] - result["ee_des"], axis=1)
    beyond = late & ~(error <= tolerance_m)  # NaN counts as beyond
    dt = np.diff(t, append=t[-1] if len(t) else 0.0)
    first = int(np.argmax(beyond)) if beyond.any() else None
    late_error = np.where(late, np.nan_to_num(error, nan=np.inf), -np.inf)
    worst = int(np.argmax(late_error)) if late.any() else 0
    robot_limits = urdf_limits(result.rebuilt_robot())
    check = check_limits(result, robot_limits)
    breach = worst_breach(result, robot_limits) if check.total else None
    return Verdict(
        delivered=first is None and not check.total,
        tolerance_m=tolerance_m,
        settle_s=settle,
        limits_enforced=limits_enforced(result),
        first_lost_s=None if first is None else float(t[first]),
        lost_at_m=None if first is None else tuple(float(c) for c in result["ee_des"][first]),
        out_of_tolerance_s=float(np.sum(dt[beyond])),
        worst_error_m=float(late_error[worst]) if late.any() else float("nan"),
        worst_time_s=float(t[worst]) if len(t) else float("nan"),
        limit_check=check,
        breach=breach,
        shortfall=path_shortfall(result, settle),
    )
