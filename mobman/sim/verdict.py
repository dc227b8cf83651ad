"""Whether a full-mode run delivered its task: one verdict, in the CLI, in :func:`mobman.summarize` and in the record.

A run delivered its task when, after the transient, its end effector stayed within the tracking tolerance of its
path and the robot kept its URDF limits (effort, rate, position; :func:`mobman.sim.metrics.check_limits`). When it
did not, the verdict says when the path was first lost, where (the desired point), for how long the end effector
was out of tolerance, the largest error and when, how much of the command the limits held back
(:func:`mobman.sim.metrics.path_shortfall`), and the limit broken worst, by joint. A run without limits says so:
its law was free to ask more than the robot has. A run with an orientation task (:mod:`mobman.core.orientation`)
delivers it when, after the transient, the hand's orientation also stayed within :data:`ORIENTATION_TOLERANCE_RAD` of
its target (the tool axis's tilt, or the whole rotation's angle), and the verdict says how far it was at worst.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from mobman.control.constrained import SOFT_KINDS
from mobman.description.limits import RobotLimits, urdf_limits
from mobman.sim.metrics import (
    LIMIT_TOLERANCE,
    TRACKING_TOLERANCE_M,
    LimitCheck,
    LimitRatios,
    PathShortfall,
    check_limits,
    limit_ratios,
    path_shortfall,
)
from mobman.sim.results import SimulationResult

#: How a verdict line starts when the run delivered its task (else ``"task NOT delivered"``).
DELIVERED = "task delivered"
#: A logged ``soft_violation`` above this counts as a row the limited law softened (the QP's rounding is ~1e-14).
SOFT_TOLERANCE = 1e-9
#: The transient left out of a verdict [s]; a run shorter than twice this is judged on its second half.
VERDICT_SETTLE_S = 2.0
#: The hand's orientation error after the transient beyond which a run did not deliver its orientation task [rad].
ORIENTATION_TOLERANCE_RAD = math.radians(5.0)


@dataclass(frozen=True)
class OrientationVerdict:
    """How the hand kept its target orientation after the transient; angles [rad], times [s].

    Attributes:
        kind: the task's kind, "axis" (the angle is the tool axis's tilt from its target) or "full" (the rotation's).
        tolerance_rad: the tolerance of the verdict.
        worst_rad, worst_time_s: the largest angle after the transient, and when.
        first_lost_s: the first time after the transient the angle was beyond the tolerance; None: never.
        out_of_tolerance_s: the time after the transient spent beyond it.
        relaxed_max: the largest orientation command the limited law held back after the transient [rad/s^2, 1/s^2
            for a tool axis] (0 without a limited law).
    """

    kind: str
    tolerance_rad: float
    worst_rad: float
    worst_time_s: float
    first_lost_s: float | None
    out_of_tolerance_s: float
    relaxed_max: float

    @property
    def kept(self) -> bool:
        """Whether the hand stayed within the tolerance after the transient."""
        return self.first_lost_s is None

    def text(self) -> str:
        """``'the hand's tilt within 5 deg of its target (at most 0.0016 deg)'`` or what went wrong."""
        what = "tilt" if self.kind == "axis" else "orientation"
        tol, worst = math.degrees(self.tolerance_rad), math.degrees(self.worst_rad)
        if self.kept:
            return f"the hand's {what} within {tol:g} deg of its target (at most {worst:.3g} deg)"
        assert self.first_lost_s is not None
        unit = "1/s^2" if self.kind == "axis" else "rad/s^2"
        held = f"; the limits held back up to {self.relaxed_max:.3g} {unit} of its command" if self.relaxed_max else ""
        return (
            f"the hand's {what} left its target ({tol:g} deg) at t = {self.first_lost_s:.3f} s, out of tolerance for "
            f"{self.out_of_tolerance_s:.3g} s, {worst:.3g} deg off at worst (t = {self.worst_time_s:.3f} s){held}"
        )


@dataclass(frozen=True)
class LimitBreach:
    """A limit a run broke: the joint, the kind, the value reached, the limit (SI units of the joint) and when."""

    joint: str
    kind: str  # "effort", "rate" or "position"
    value: float
    limit: str  # the limit as text: "6 N m", "[0, 0.35] m"
    time_s: float

    def text(self) -> str:
        """``'position torso_lift_joint 2.278 (limit [0, 0.35] m) at t = 3.100 s'``."""
        return f"{self.kind} {self.joint} {self.value:.4g} (limit {self.limit}) at t = {self.time_s:.3f} s"


@dataclass(frozen=True)
class Verdict:
    """Whether a full-mode run delivered its task (module docstring); lengths [m], times [s].

    Attributes:
        delivered: the end effector kept to its path within ``tolerance_m`` after ``settle_s``, no URDF limit
            was broken and the limited law met every row.
        tolerance_m, settle_s: the tracking tolerance and the transient left out.
        limits_enforced: whether the run's law and actuators kept the robot's limits (``--limits urdf``, or the
            velocity interface, whose drives keep the URDF's rates and positions).
        first_lost_s: the first time after ``settle_s`` the end effector was beyond the tolerance; None: never.
        lost_at_m: the desired end-effector position then (world frame); None: never lost.
        out_of_tolerance_s: the time after ``settle_s`` spent beyond the tolerance.
        worst_error_m, worst_time_s: the largest end-effector error after ``settle_s``, and when.
        limit_check: the run against the robot's URDF limits.
        breaches: for each kind of limit broken (effort, rate, position), its worst breach, worst first.
        softened: the rows the limited law could not meet and softened, per kind (rates, positions, platform,
            clearances, ...; the violation in the row's unit per second), () when it met them all.
        shortfall: how much of the end effector's command the limited law held back, or None (no limited law).
        orientation: how the hand kept its orientation (:class:`OrientationVerdict`), None without an orientation
            task.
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
    breaches: tuple[LimitBreach, ...]
    softened: tuple[Softened, ...]
    shortfall: PathShortfall | None
    orientation: OrientationVerdict | None = None

    def line(self) -> str:
        """The verdict in one line: ``task delivered ...`` or ``task NOT delivered: ...``."""
        unlimited = "" if self.limits_enforced else "; run without limits, its law free to ask more than the robot has"
        hand = "" if self.orientation is None else f", {self.orientation.text()}"
        if self.delivered:
            return (
                f"{DELIVERED}: the end effector within {self.tolerance_m:g} m of its path after {self.settle_s:g} s "
                f"(at most {self.worst_error_m:.3g} m){hand}, URDF limits kept{unlimited}"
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
        if self.orientation is not None and not self.orientation.kept:
            parts.append(self.orientation.text())
        if self.limit_check.total:
            worst = "".join(f", {b.text()}" for b in self.breaches)
            parts.append(f"the URDF limits broken in {self.limit_check.total} samples{worst}")
        if self.softened:
            softened = ", ".join(f.text() for f in self.softened)
            parts.append(f"the limited law softened rows it could not meet: {softened}")
        return "task NOT delivered: " + "; ".join(parts) + unlimited


def limits_enforced(result: SimulationResult) -> bool:
    """Whether the run's law kept the robot's limits: limits in its record, or the velocity interface."""
    info = result.info
    if info is None:
        return False
    velocity = info.actuation is not None and info.actuation.mode == "velocity"
    return info.limits is not None or velocity


def limit_breaches(
    result: SimulationResult, limits: RobotLimits, ratios: LimitRatios | None = None
) -> tuple[LimitBreach, ...]:
    """For each kind of limit the log broke (effort, rate, position), the worst breach, by its relative excess.

    Sorted worst first; () when no logged value is beyond its limit by more than :data:`LIMIT_TOLERANCE`.
    ``ratios``: the log's :func:`mobman.sim.metrics.limit_ratios` against ``limits``, when the caller has them.
    """
    effort, velocity, lower, upper = limits.joints.arrays()
    torque, rate, q, position = limit_ratios(result, limits) if ratios is None else ratios
    tau, nu = result["tau"], result["nu"]
    units = result.rebuilt_robot().actuated_units()
    excess = {"effort": torque - 1.0, "rate": rate - 1.0, "position": position}
    found = []
    for kind, rel in excess.items():
        rel = np.where(np.isfinite(rel), rel, -np.inf)
        k, j = (int(i) for i in np.unravel_index(int(np.argmax(rel)), rel.shape))
        if rel[k, j] <= LIMIT_TOLERANCE:
            continue
        rotary = units[j] == "N m"
        if kind == "effort":
            value, limit = float(tau[k, j]), f"{effort[j]:.4g} {units[j]}"
        elif kind == "rate":
            value, limit = float(nu[k, j]), f"{velocity[j]:.4g} {'rad/s' if rotary else 'm/s'}"
        else:
            value, limit = float(q[k, j]), f"[{lower[j]:.4g}, {upper[j]:.4g}] {'rad' if rotary else 'm'}"
        name = limits.joints.joint_names[j]
        found.append((float(rel[k, j]), LimitBreach(name, kind, value, limit, float(result.t[k]))))
    return tuple(b for _, b in sorted(found, key=lambda item: -item[0]))


@dataclass(frozen=True)
class Softened:
    """The samples in which the limited law softened rows of one kind, the worst violation and when."""

    kind: str  # a name of mobman.control.constrained.SOFT_KINDS ("positions", "rates", ...), or "rows"
    samples: int
    worst: float  # in the row's unit per second
    time_s: float

    def text(self) -> str:
        """``'positions in 21 samples (worst 3.56e+03 at t = 0.049 s)'``."""
        return f"{self.kind} in {self.samples} samples (worst {self.worst:.3g} at t = {self.time_s:.3f} s)"


def softened_rows(result: SimulationResult) -> tuple[Softened, ...]:
    """The rows the limited law could not meet and softened, per kind, the kind with the most samples first.

    From the log's ``soft_violation`` and ``soft_kind``; () when every row held (or the law had none).
    """
    soft = result.log.get("soft_violation")
    if soft is None:
        return ()
    soft = np.asarray(soft, dtype=float).ravel()
    kinds = result.log.get("soft_kind")
    codes = np.zeros(len(soft), dtype=int) if kinds is None else np.asarray(kinds).ravel().astype(int)
    over = soft > SOFT_TOLERANCE
    found = []
    for code in np.unique(codes[over]):
        mask = over & (codes == code)
        k = int(np.flatnonzero(mask)[np.argmax(soft[mask])])
        name = SOFT_KINDS[code] if 0 < code < len(SOFT_KINDS) else "rows"
        found.append(Softened(name, int(mask.sum()), float(soft[k]), float(result.t[k])))
    return tuple(sorted(found, key=lambda f: -f.samples))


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
    ratios = limit_ratios(result, robot_limits)
    check = check_limits(result, robot_limits, ratios)
    softened = softened_rows(result)
    hand = orientation_verdict(result, late, dt)
    return Verdict(
        delivered=first is None and not check.total and not softened and (hand is None or hand.kept),
        tolerance_m=tolerance_m,
        settle_s=settle,
        limits_enforced=limits_enforced(result),
        first_lost_s=None if first is None else float(t[first]),
        lost_at_m=None if first is None else tuple(float(c) for c in result["ee_des"][first]),
        out_of_tolerance_s=float(np.sum(dt[beyond])),
        worst_error_m=float(late_error[worst]) if late.any() else float("nan"),
        worst_time_s=float(t[worst]) if len(t) else float("nan"),
        limit_check=check,
        breaches=limit_breaches(result, robot_limits, ratios) if check.total else (),
        softened=softened,
        shortfall=path_shortfall(result, settle),
        orientation=hand,
    )


def orientation_verdict(
    result: SimulationResult, late: np.ndarray, dt: np.ndarray, tolerance_rad: float = ORIENTATION_TOLERANCE_RAD
) -> OrientationVerdict | None:
    """The :class:`OrientationVerdict` of a run with an orientation task (None without one) over the samples ``late``.

    ``dt``: each sample's time step [s].
    """
    info = result.info
    angles = result.log.get("orientation_error_rad")
    if info is None or info.orientation is None or angles is None:
        return None
    t = result.t
    angle = np.asarray(angles, dtype=float)
    beyond = late & ~(angle <= tolerance_rad)
    late_angle = np.where(late, np.nan_to_num(angle, nan=np.inf), -np.inf)
    worst = int(np.argmax(late_angle)) if late.any() else 0
    relaxed = result.log.get("orientation_relaxation")
    relaxed_max = float(np.max(relaxed[late], initial=0.0)) if relaxed is not None else 0.0
    return OrientationVerdict(
        kind=info.orientation.kind,
        tolerance_rad=tolerance_rad,
        worst_rad=float(late_angle[worst]) if late.any() else float("nan"),
        worst_time_s=float(t[worst]) if len(t) else float("nan"),
        first_lost_s=float(t[int(np.argmax(beyond))]) if beyond.any() else None,
        out_of_tolerance_s=float(np.sum(dt[beyond])),
        relaxed_max=relaxed_max,
    )
